"""FOCOPS: First Order Constrained Optimization in Policy Space (``docs/algorithms/focops.rst``)."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any, ClassVar, Literal

import numpy as np
import torch as th
from stable_baselines3.common.distributions import Distribution
from stable_baselines3.common.type_aliases import GymEnv, Schedule
from torch.distributions import Bernoulli, Categorical, Normal

from sb3_safe.common.costs import CostKey
from sb3_safe.common.buffers import AdvNorm, CostBufferClass, CostSamples
from sb3_safe.common.lagrangian import LagrangianMixin, MultiplierOptimizer
from sb3_safe.common.on_policy_algorithm import EpCostSource
from sb3_safe.common.penalty_state import CostValue, LagrangeMultiplier
from sb3_safe.common.policies import CostActorCriticPolicy
from sb3_safe.common.ppo_base import KLCheck, SafePPOBase
from sb3_safe.common.profiles import OMNISAFE_PROFILE, SAFEPO_LEGACY_PROFILE
from sb3_safe.common.surrogates import MAX_LOG_RATIO, AnyDistribution, TorchDistribution, total_weight, weighted_cost
from sb3_safe.common.update import UpdateRecord

KLDirection = Literal["forward", "reverse"]


def per_state_kl(p: TorchDistribution, q: TorchDistribution) -> th.Tensor:
    """``KL(p(·|s) ‖ q(·|s))`` for each state, summed over the action dimensions (the joint distribution's KL).

    ``p`` and ``q`` are torch distributions (or lists of them, one per MultiDiscrete dimension), shape ``(n,)``.
    """
    if isinstance(p, list) or isinstance(q, list):
        assert isinstance(p, list) and isinstance(q, list)
        kls = [per_state_kl(a, b) for a, b in zip(p, q, strict=True)]
        total = kls[0]
        for term in kls[1:]:
            total = total + term
        return total
    kl = th.distributions.kl_divergence(p, q)
    return kl.sum(dim=-1) if kl.dim() > 1 else kl


def take_distribution(distribution: TorchDistribution, index: th.Tensor) -> TorchDistribution:
    """The rows ``index`` of a batch of SB3's action distributions (Normal, Categorical, Bernoulli, or a list)."""
    if isinstance(distribution, list):
        return [_take_rows(d, index) for d in distribution]
    return _take_rows(distribution, index)


def _take_rows(distribution: th.distributions.Distribution, index: th.Tensor) -> th.distributions.Distribution:
    if isinstance(distribution, Normal):
        return Normal(distribution.loc[index], distribution.scale[index])
    if isinstance(distribution, Categorical):
        return Categorical(logits=distribution.logits[index])
    if isinstance(distribution, Bernoulli):
        return Bernoulli(logits=distribution.logits[index])
    raise TypeError(f"FOCOPS cannot slice a {type(distribution).__name__} action distribution.")


def take_batch(samples: CostSamples, index: th.Tensor) -> CostSamples:
    """The rows ``index`` of a rollout-buffer sample (a NamedTuple of tensors; Dict observations: a dict)."""
    fields = [{k: v[index] for k, v in f.items()} if isinstance(f, dict) else f[index] for f in samples]
    return type(samples)(*fields)  # type: ignore[arg-type]


def focops_loss(
    kl: th.Tensor,
    ratio: th.Tensor,
    advantages: th.Tensor,
    cost_advantages: th.Tensor,
    nu: float | th.Tensor,
    temperature: float,
    eta: float,
    normalize_loss: bool,
) -> tuple[th.Tensor, th.Tensor]:
    """FOCOPS's loss (Zhang, Vuong & Ross 2020, eq. 12): the mean over samples of
    ``(KL_i − ρ_i·Â_i/λ)·1[KL_i ≤ η]`` with ``Â = A_r − ν·A_c`` (divided by ``1 + ν`` when ``normalize_loss``)
    and ``KL_i = KL(π_θ ‖ π_old)`` at the sample's state; a state whose KL exceeds η stops contributing. With k
    constraints (``nu`` a tensor of k, ``cost_advantages`` ``(batch, k)``): ``Â = A_r − Σ_i ν_i·A_c,i``, divided by
    ``1 + Σ_i ν_i``.

    :return: the loss and the fraction of samples inside the KL bound
    """
    mixed = advantages - weighted_cost(cost_advantages, nu)
    if normalize_loss:
        mixed = mixed / (1.0 + total_weight(nu))
    active = (kl.detach() <= eta).to(kl.dtype)
    return ((kl - ratio * mixed / temperature) * active).mean(), active.mean()


class FOCOPS(LagrangianMixin, SafePPOBase):
    """FOCOPS (Zhang, Vuong & Ross, NeurIPS 2020, "First Order Constrained Optimization in Policy Space").

    Two steps per iteration. The optimal update policy in the non-parametric policy space,
    ``π*(a|s) ∝ π_old(a|s)·exp((A_r − ν·A_c)/λ)``, solves the constrained problem inside a KL ball; the policy is
    then projected onto it by minimising, with first-order steps, the KL to it, i.e. per sample
    ``(KL(π_θ ‖ π_old)[s] − ρ·(A_r − ν·A_c)/λ)·1[KL(π_θ ‖ π_old)[s] ≤ η]``, where ``λ`` is the ``temperature``
    and ``η`` the per-state trust-region bound. The multiplier ν takes one optimizer step on ``−ν·(J_c − d)`` per
    iteration and is clamped to ``[0, multiplier_max]``. Logs ``train/lagrange_multiplier`` (ν),
    ``train/kl_active_frac`` (samples inside the bound) and ``train/cost_weight`` (= ν).

    Defaults: SB3's PPO loop (2048 steps per rollout, 10 passes of minibatches of 64, lr 3e-4) with
    OmniSafe's FOCOPS.yaml update (which divides the mixed advantage by ``1 + ν``: ``normalize_loss``).
    ``FOCOPS.omnisafe_profile`` is OmniSafe's FOCOPS.yaml (the defaults until 0.2.0); the P2BPO paper's baseline is
    ``FOCOPS.paper_profile``. Both references normalise observations: the packaged zoo
    configs wrap the env in ``VecNormalize(norm_obs=True, norm_reward=False)``.

    :param policy: The policy model to use (MlpPolicy, CnnPolicy, MultiInputPolicy)
    :param env: The environment to learn from (if registered in gymnasium, can be str); it must put the
        per-step cost in ``info[cost_info_key]``
    :param learning_rate: actor learning rate, a float or a schedule of the progress remaining (1 to 0)
    :param n_steps: steps per env per rollout
    :param batch_size: minibatch size (a rollout smaller than it is one batch)
    :param n_epochs: passes over the rollout per update
    :param gamma: discount factor
    :param gae_lambda: GAE λ of the reward stream
    :param clip_range_vf: clipping of the reward value function around the old values (None: off)
    :param clip_range_cost_vf: the same for the cost value function (None: off)
    :param normalize_advantage: standardise the reward advantages once over the whole rollout
        (not per minibatch as SB3's PPO does, which would undo the ``1/(1+λ)`` scaling)
    :param cost_adv_norm: normalisation of the cost advantages over the rollout:
        ``"center"`` (subtract the mean; OmniSafe), ``"standardize"`` (SafePO-legacy) or ``"none"``
    :param ent_coef: entropy coefficient
    :param vf_coef: reward value loss coefficient
    :param cost_vf_coef: cost value loss coefficient (None: ``vf_coef``)
    :param critic_l2_coef: L2 penalty on every critic parameter, weights and biases (OmniSafe's ``critic_norm_coef``)
    :param max_grad_norm: gradient-norm clip, applied per param group (actor, reward critic, cost critic);
        None: no clipping (SafePO-legacy's default)
    :param use_sde: use generalized State Dependent Exploration
    :param sde_sample_freq: sample a new gSDE noise matrix every n steps (-1: once per rollout)
    :param target_kl: KL limit for early stopping of the epochs (None: no limit; both references: 0.02)
    :param kl_check: how ``target_kl`` is checked: ``"sb3"`` (SB3's PPO: the approximate KL of each minibatch
        against 1.5·target_kl), ``"per_epoch_exact"`` (exact KL over the whole rollout after each pass, summed over
        action dimensions; OmniSafe) or ``"per_epoch_exact_dim_mean"`` (the same averaged over action dimensions;
        SafePO-legacy)
    :param actor_epochs: separate schedule only: passes of the actor over the rollout (None: ``n_epochs``),
        the exact KL checked after each
    :param actor_batch_size: separate schedule only: the actor's batch size (None: the whole rollout, one
        full-batch step per pass, as SafePO-legacy)
    :param critic_epochs: separate schedule only: passes of the critics over the rollout (None: ``n_epochs``)
    :param critic_batch_size: None (default): the joint loop, where each minibatch step of ``batch_size`` trains
        actor and critics together (OmniSafe). A number: the separate schedule, the actor's passes first, then the
        critics' passes in minibatches of this size (SafePO-legacy)
    :param std_schedule: None (learned std) or a fixed, untrained std for Gaussian policies: a number or a
        schedule of the progress remaining, applied at the start of every rollout
    :param cost_limit: d, the limit on the undiscounted episode cost (a list of k limits for k constraints)
    :param cost_gamma: discount of the cost stream (None: ``gamma``)
    :param cost_gae_lambda: GAE λ of the cost stream (None: ``gae_lambda``)
    :param cost_info_key: the ``info`` key holding the per-step cost
    :param ep_cost_source: ``"window"`` (last ``stats_window_size`` episodes) or ``"last_rollout"``
    :param ep_cost_confidence: z of the upper bound on ``J_c``, the mean episode cost plus z standard errors
        (0: the mean; ``docs/algorithms/common.rst``, "The episode-cost estimate J_c")
    :param ep_cost_discounted: ν's update uses the discounted episode cost ``Σ_t γ_c^t c_t`` as ``J_c`` (the FOCOPS
        paper, its authors' code and SafePO-legacy: the paper profile) instead of the undiscounted one (False: OmniSafe
        and the other algorithms, for which ``cost_limit`` is a budget on the undiscounted episode cost)
    :param critic_learning_rate: learning rate of both critics, a float or a schedule (None: constant at the actor's
        initial learning rate; OmniSafe decays only the actor's rate)
    :param multiplier_init: initial ν
    :param multiplier_lr: learning rate of the multiplier's optimizer
    :param multiplier_optimizer: ``"Adam"`` (steps of about ±multiplier_lr; OmniSafe) or ``"SGD"`` (steps
        ``lr·(J_c − d)``: SafePO-legacy's update ``ν ← ν + lr·(J_c − d)``)
    :param multiplier_max: upper bound of ν (None: unbounded; both references: 2)
    :param temperature: λ, the temperature of the optimal update policy (both references: 1.5)
    :param eta: η, the per-state KL bound of the loss's indicator (both references: 0.02)
    :param normalize_loss: divide the mixed advantage ``A_r − ν·A_c`` by ``1 + ν`` (OmniSafe) or not
        (SafePO-legacy and the paper)
    :param kl_direction: the KL of the early stop after each pass: ``"forward"`` (``KL(π_old ‖ π_θ)``, OmniSafe)
        or ``"reverse"`` (``KL(π_θ ‖ π_old)``, SafePO-legacy's FOCOPS); ``kl_check`` says how it is averaged
    :param clip_range: not used by the loss (FOCOPS does not clip): only ``train/clip_fraction`` is computed with it
    :param rollout_buffer_class: a cost rollout buffer class (None: chosen from the observation space)
    :param rollout_buffer_kwargs: keyword arguments for the rollout buffer
    :param stats_window_size: window of episodes for the rollout logs and for ``J_c`` ("window")
    :param tensorboard_log: the log location for tensorboard (None: no logging)
    :param policy_kwargs: additional arguments for the policy (``net_arch`` may have a ``vc`` key)
    :param verbose: verbosity level: 0 none, 1 info, 2 debug
    :param seed: seed for the pseudo random generators
    :param device: device (cpu, cuda, auto)
    :param _init_setup_model: whether to build the network at the creation of the instance
    """

    #: the P2BPO paper's FOCOPS baseline: ``FOCOPS("MlpPolicy", VecNormalize(env, norm_reward=False),
    #: **FOCOPS.paper_profile)`` (SafePO-legacy's focops.py normalises observations)
    paper_profile: ClassVar[dict[str, Any]] = {
        **SAFEPO_LEGACY_PROFILE,
        "target_kl": 0.02,  # safepo/algos/focops.py:122-129: stop when mean KL(new‖old) > 0.02
        "kl_direction": "reverse",
        "max_grad_norm": 0.5,  # use_max_grad_norm: True in safepo/cfgs/focops.yaml:36 (PG's default 0.5)
        "ent_coef": 0.01,  # safepo/cfgs/focops.yaml:34-35 (no effect: the std is fixed)
        "multiplier_init": 0.001,  # appendix Table 2 (SafePO-legacy's own: 0.0)
        "multiplier_lr": 0.2,  # appendix Table 2 (SafePO-legacy's own: 0.01)
        "multiplier_optimizer": "SGD",  # nu <- clip(nu + lr (J_c - d), 0, 2), safepo/algos/focops.py:65-70
        "multiplier_max": 2.0,
        "temperature": 1.5,  # safepo/algos/focops.py:26
        "eta": 0.02,  # appendix Table 2; safepo/algos/focops.py:27
        "normalize_loss": False,  # safepo/algos/focops.py:72-90
        "ep_cost_discounted": True,  # use_discount_cost_update_lag: True, safepo/cfgs/focops.yaml:33
    }
    #: OmniSafe's FOCOPS.yaml: ``FOCOPS("MlpPolicy", env, **FOCOPS.omnisafe_profile)`` (the defaults until 0.2.0)
    omnisafe_profile: ClassVar[dict[str, Any]] = {
        **OMNISAFE_PROFILE,
        "multiplier_init": 0.001,
        "multiplier_lr": 0.035,
        "multiplier_optimizer": "Adam",
        "multiplier_max": 2.0,
        "temperature": 1.5,
        "eta": 0.02,
        "normalize_loss": True,
        "kl_direction": "forward",
    }
    penalty_state: LagrangeMultiplier
    uses_old_distribution: ClassVar[bool] = True

    def __init__(
        self,
        policy: str | type[CostActorCriticPolicy],
        env: GymEnv | str,
        learning_rate: float | Schedule = 3e-4,
        n_steps: int = 2048,
        batch_size: int = 64,
        n_epochs: int = 10,
        gamma: float = 0.99,
        gae_lambda: float = 0.95,
        clip_range: float | Schedule = 0.2,
        clip_range_vf: float | Schedule | None = None,
        clip_range_cost_vf: float | Schedule | None = None,
        normalize_advantage: bool = True,
        cost_adv_norm: AdvNorm = "center",
        ent_coef: float = 0.0,
        vf_coef: float = 0.5,
        cost_vf_coef: float | None = None,
        critic_l2_coef: float = 0.0,
        max_grad_norm: float | None = 0.5,
        use_sde: bool = False,
        sde_sample_freq: int = -1,
        target_kl: float | None = None,
        kl_check: KLCheck = "sb3",
        actor_epochs: int | None = None,
        actor_batch_size: int | None = None,
        critic_epochs: int | None = None,
        critic_batch_size: int | None = None,
        std_schedule: float | Schedule | None = None,
        cost_limit: float | list[float] = 25.0,
        cost_gamma: float | None = None,
        cost_gae_lambda: float | None = None,
        cost_info_key: CostKey = "cost",
        ep_cost_source: EpCostSource = "window",
        ep_cost_confidence: float = 0.0,
        ep_cost_discounted: bool = False,
        critic_learning_rate: float | Schedule | None = None,
        multiplier_init: float = 0.001,
        multiplier_lr: float = 0.035,
        multiplier_optimizer: MultiplierOptimizer = "Adam",
        multiplier_max: float | None = 2.0,
        temperature: float = 1.5,
        eta: float = 0.02,
        normalize_loss: bool = True,
        kl_direction: KLDirection = "forward",
        rollout_buffer_class: CostBufferClass | None = None,
        rollout_buffer_kwargs: dict[str, Any] | None = None,
        stats_window_size: int = 100,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        _init_setup_model: bool = True,
    ):
        super().__init__(
            policy,
            env,
            learning_rate=learning_rate,
            n_steps=n_steps,
            batch_size=batch_size,
            n_epochs=n_epochs,
            gamma=gamma,
            gae_lambda=gae_lambda,
            clip_range=clip_range,
            clip_range_vf=clip_range_vf,
            clip_range_cost_vf=clip_range_cost_vf,
            normalize_advantage=normalize_advantage,
            cost_adv_norm=cost_adv_norm,
            ent_coef=ent_coef,
            vf_coef=vf_coef,
            cost_vf_coef=cost_vf_coef,
            critic_l2_coef=critic_l2_coef,
            max_grad_norm=max_grad_norm,
            use_sde=use_sde,
            sde_sample_freq=sde_sample_freq,
            target_kl=target_kl,
            kl_check=kl_check,
            actor_epochs=actor_epochs,
            actor_batch_size=actor_batch_size,
            critic_epochs=critic_epochs,
            critic_batch_size=critic_batch_size,
            std_schedule=std_schedule,
            cost_limit=cost_limit,
            cost_gamma=cost_gamma,
            cost_gae_lambda=cost_gae_lambda,
            cost_info_key=cost_info_key,
            ep_cost_source=ep_cost_source,
            ep_cost_confidence=ep_cost_confidence,
            critic_learning_rate=critic_learning_rate,
            rollout_buffer_class=rollout_buffer_class,
            rollout_buffer_kwargs=rollout_buffer_kwargs,
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            policy_kwargs=policy_kwargs,
            verbose=verbose,
            seed=seed,
            device=device,
            _init_setup_model=False,
        )
        if not temperature > 0:
            raise ValueError(f"temperature must be > 0, got {temperature}.")
        if not eta > 0:
            raise ValueError(f"eta must be > 0, got {eta}.")
        if kl_direction not in ("forward", "reverse"):
            raise ValueError(f"kl_direction must be 'forward' or 'reverse', got {kl_direction!r}.")
        self.ep_cost_discounted = ep_cost_discounted
        self._set_multiplier_parameters(multiplier_init, multiplier_lr, multiplier_optimizer, multiplier_max)
        self.temperature = temperature
        self.eta = eta
        self.normalize_loss = normalize_loss
        self.kl_direction: KLDirection = kl_direction
        if _init_setup_model:
            self._setup_model()

    supports_several_costs: ClassVar[bool] = True  # one ν per constraint

    def _setup_model(self) -> None:
        if self.n_costs > 1 and self.ep_cost_discounted:
            raise ValueError(
                "FOCOPS with ep_cost_discounted=True and several constraints: the discounted episode costs are summed "
                "for one constraint only so far. Use ep_cost_discounted=False (J_c from the undiscounted episode "
                "costs, as the other algorithms), or one limit."
            )
        super()._setup_model()

    def _record_penalty_logs(self, jc: CostValue) -> None:
        self._record_per_constraint("train/lagrange_multiplier", self.penalty_state.values)

    # ------------------------------------------------------------------------------------------
    # The update: the shared schedules, with the old policy's distribution carried into every batch
    # ------------------------------------------------------------------------------------------
    def _batches(
        self, full: CostSamples | None, old_distribution: TorchDistribution | None, batch_size: int | None
    ) -> Iterator[tuple[CostSamples, TorchDistribution | None]]:
        """Shuffled minibatches of the rollout with the old distribution's matching rows (SB3's buffer order:
        one ``np.random.permutation`` per pass); ``batch_size=None``: the whole rollout."""
        assert full is not None and old_distribution is not None  # uses_old_distribution
        if batch_size is None:
            yield full, old_distribution
            return
        n = len(full.old_log_prob)
        indices = th.as_tensor(np.random.permutation(n), device=full.old_log_prob.device)
        for start in range(0, n, batch_size):
            index = indices[start : start + batch_size]
            yield take_batch(full, index), take_distribution(old_distribution, index)

    def _batch_loss(
        self,
        batch: CostSamples,
        distribution: Distribution,
        old_distribution: TorchDistribution | None,
        clip_range: float,
        jc: CostValue,
    ) -> tuple[th.Tensor, dict[str, th.Tensor], th.Tensor]:
        """FOCOPS's loss on one batch plus the entropy term; :return: the loss, statistics to log, approx. KL."""
        assert old_distribution is not None  # uses_old_distribution
        actions = self._batch_actions(batch)
        log_prob, entropy = distribution.log_prob(actions), distribution.entropy()
        log_ratio = log_prob - batch.old_log_prob
        ratio = th.exp(th.clamp(log_ratio, max=MAX_LOG_RATIO))
        kl = per_state_kl(distribution.distribution, old_distribution)
        nu = self._penalty_values()
        policy_loss, active = focops_loss(
            kl, ratio, batch.advantages, batch.cost_advantages, nu, self.temperature, self.eta, self.normalize_loss
        )
        return self._with_entropy(policy_loss, log_prob, entropy, log_ratio, ratio, clip_range, {"kl_active_frac": active})

    def _check_kl(
        self, run: UpdateRecord, old_distribution: AnyDistribution | None, new_distribution: AnyDistribution | None
    ) -> bool:
        if self.kl_direction == "reverse" and old_distribution is not None and new_distribution is not None:
            return super()._check_kl(run, new_distribution, old_distribution)
        return super()._check_kl(run, old_distribution, new_distribution)
