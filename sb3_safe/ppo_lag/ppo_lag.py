"""PPO-Lagrangian: PPO with a Lagrange multiplier trained by gradient ascent (``docs/algorithms/ppo_lag.rst``)."""

from __future__ import annotations

from typing import Any, ClassVar, Literal

import torch as th
from stable_baselines3.common.type_aliases import GymEnv, Schedule

from sb3_safe.common.costs import CostKey
from sb3_safe.common.buffers import AdvNorm, CostBufferClass
from sb3_safe.common.lagrangian import LagrangianMixin, MultiplierOptimizer
from sb3_safe.common.on_policy_algorithm import EpCostSource
from sb3_safe.common.penalty_state import CostValue, LagrangeMultiplier
from sb3_safe.common.policies import CostActorCriticPolicy
from sb3_safe.common.ppo_base import KLCheck, SafePPOBase
from sb3_safe.common.profiles import OMNISAFE_PROFILE, SAFEPO_LEGACY_PROFILE
from sb3_safe.common.surrogates import clipped_surrogate, cost_surrogate, total_weight, weighted_cost


class PPOLag(LagrangianMixin, SafePPOBase):
    """PPO-Lagrangian (Ray, Achiam & Amodei 2019, "Benchmarking Safe Exploration in Deep RL").

    Solves ``max J_r s.t. J_c <= d`` at the saddle point of ``J_r − λ(J_c − d)``. Once per iteration the
    multiplier takes one optimizer step on ``−λ·(J_c − d)`` and is clamped to ``[0, multiplier_max]``; the actor
    then runs PPO on ``A = (A_r − λ·A_c)/(1 + λ)`` (``loss_form="mixed"``, OmniSafe) or minimises
    ``(−S_R + λ·mean(ρ·A_c))/(1 + λ)`` (``"separate"``, SafePO-legacy). Logs ``train/lagrange_multiplier``.

    Defaults: SB3's PPO loop (2048 steps per rollout, 10 passes of minibatches of 64, lr 3e-4) with OmniSafe's
    multiplier (lr 0.035, init 0.001, Adam). ``PPOLag.omnisafe_profile`` is OmniSafe's PPOLag.yaml (the defaults
    until 0.2.0), ``PPOLag.paper_profile`` the P2BPO paper's baseline (``docs/algorithms/profiles.rst``).

    :param policy: The policy model to use (MlpPolicy, CnnPolicy, MultiInputPolicy)
    :param env: The environment to learn from (if registered in gymnasium, can be str); it must put the
        per-step cost in ``info[cost_info_key]``
    :param learning_rate: actor learning rate, a float or a schedule of the progress remaining (1 to 0)
    :param n_steps: steps per env per rollout
    :param batch_size: minibatch size (a rollout smaller than it is one batch)
    :param n_epochs: passes over the rollout per update
    :param gamma: discount factor
    :param gae_lambda: GAE λ of the reward stream
    :param clip_range: PPO clipping parameter (float or schedule)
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
    :param target_kl: KL limit for early stopping of the epochs (None: no limit, as SB3's PPO)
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
    :param critic_learning_rate: learning rate of both critics, a float or a schedule (None: constant at the actor's
        initial learning rate; OmniSafe decays only the actor's rate)
    :param multiplier_init: initial λ
    :param multiplier_lr: learning rate of the multiplier's optimizer
    :param multiplier_optimizer: ``"Adam"`` (steps of about ±multiplier_lr) or ``"SGD"`` (steps ``lr·(J_c − d)``)
    :param multiplier_max: upper bound of λ (None: unbounded)
    :param loss_form: ``"mixed"`` (PPO on the mixed advantage; OmniSafe, SafePO) or ``"separate"``
        (SafePO-legacy: ``(−S_R + λ·mean(ρ·A_c))/(1 + λ)`` with an unclipped cost surrogate)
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

    #: the P2BPO paper's PPO-Lag baseline: ``PPOLag("MlpPolicy", env, **PPOLag.paper_profile)``
    paper_profile: ClassVar[dict[str, Any]] = {
        **SAFEPO_LEGACY_PROFILE,
        "multiplier_init": 0.001,  # appendix Table 2 (SafePO-legacy's own multiplier lr is 0.035)
        "multiplier_lr": 0.2,
        "loss_form": "separate",
    }
    #: OmniSafe's PPOLag.yaml: ``PPOLag("MlpPolicy", env, **PPOLag.omnisafe_profile)``
    omnisafe_profile: ClassVar[dict[str, Any]] = {
        **OMNISAFE_PROFILE,
        "multiplier_init": 0.001,
        "multiplier_lr": 0.035,
        "multiplier_optimizer": "Adam",
        "multiplier_max": None,
        "loss_form": "mixed",
    }
    penalty_state: LagrangeMultiplier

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
        critic_learning_rate: float | Schedule | None = None,
        multiplier_init: float = 0.001,
        multiplier_lr: float = 0.035,
        multiplier_optimizer: MultiplierOptimizer = "Adam",
        multiplier_max: float | None = None,
        loss_form: Literal["mixed", "separate"] = "mixed",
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
        if loss_form not in ("mixed", "separate"):
            raise ValueError(f"loss_form must be 'mixed' or 'separate', got {loss_form!r}.")
        self._set_multiplier_parameters(multiplier_init, multiplier_lr, multiplier_optimizer, multiplier_max)
        self.loss_form = loss_form
        if _init_setup_model:
            self._setup_model()

    supports_several_costs: ClassVar[bool] = True  # one λ per constraint

    def _actor_loss(
        self, ratio: th.Tensor, log_ratio: th.Tensor, adv: th.Tensor, cost_adv: th.Tensor, clip_range: float, jc: CostValue
    ) -> tuple[th.Tensor, dict[str, th.Tensor]]:
        if self.loss_form == "mixed":
            return super()._actor_loss(ratio, log_ratio, adv, cost_adv, clip_range, jc)
        lam = self._penalty_values()
        reward_loss = -clipped_surrogate(ratio, adv, clip_range)  # first: the graph's order fixes the gradients' sums
        return (reward_loss + weighted_cost(cost_surrogate(ratio, cost_adv, clip_range), lam)) / (1.0 + total_weight(lam)), {}

    def _record_penalty_logs(self, jc: CostValue) -> None:
        self._record_per_constraint("train/lagrange_multiplier", self.penalty_state.values)
