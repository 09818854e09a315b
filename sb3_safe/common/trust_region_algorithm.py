"""``SafeTrustRegionBase``: the trust-region update shared by CPO, PCPO and TRPOLag (``docs/algorithms/cpo.rst``).

One iteration (``docs/algorithms/cpo.rst``, "One iteration"): normalise both advantage streams over the rollout,
take this iteration's ``J_c`` and update the penalty state, then one actor step on the whole rollout: the
gradients ``g`` (reward surrogate) and ``b`` (cost surrogate), conjugate gradient on Fisher-vector products, the
algorithm's step direction (``_step_direction``), a backtracking line search; then ``n_critic_updates`` passes of
minibatches over both critics. The rollout, the cost critic, ``J_c``, the penalty state, saving and the shared
logs are :class:`~sb3_safe.common.on_policy_algorithm.SafeOnPolicyAlgorithm`'s, as for the PPO-style algorithms.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import torch as th
from gymnasium import spaces
from sb3_contrib.common.utils import flat_grad
from stable_baselines3.common.type_aliases import GymEnv, Schedule
from torch import nn
from torch.nn import functional as F

from sb3_safe.common.costs import CostKey
from sb3_safe.common.buffers import AdvNorm, CostBufferClass, CostSamples
from sb3_safe.common.on_policy_algorithm import EpCostSource, SafeOnPolicyAlgorithm
from sb3_safe.common.penalty_state import CostValue
from sb3_safe.common.policies import ACTOR_GROUP, CostActorCriticPolicy
from sb3_safe.common.profiles import SAFEPO_LEGACY_PROFILE
from sb3_safe.common.surrogates import MAX_LOG_RATIO, exact_kl
from sb3_safe.common.trust_region import (
    LineSearchPoint,
    backtracking_line_search,
    conjugate_gradient,
    fisher_vector_product,
)
from sb3_safe.common.update import signature_defaults, warn_about_batch_sizes

KLDims = Literal["mean", "sum"]

#: SafePO-legacy's loop for the trust-region methods (``safepo/algos/natural_pg.py``, ``trpo.py``, ``cpo.py``,
#: ``pcpo.py``, ``trpo_lag.py`` at 91f86a1) with the appendix's Table 1 values; ``docs/algorithms/cpo.rst``,
#: "Paper profile" gives the source line of each value. The algorithms add their own keys.
_SHARED_LEGACY_KEYS = (
    "n_steps", "gamma", "gae_lambda", "cost_limit", "normalize_advantage", "cost_adv_norm", "ep_cost_source",
    "critic_l2_coef", "max_grad_norm", "std_schedule", "policy_kwargs",
)  # fmt: skip
SAFEPO_LEGACY_TRUST_REGION_PROFILE: dict[str, Any] = {
    **{key: SAFEPO_LEGACY_PROFILE[key] for key in _SHARED_LEGACY_KEYS},
    "learning_rate": 1e-4,  # the critics' rate: appendix Table 1 "Value LR", "Cost LR" (no scheduler)
    "n_critic_updates": 40,  # train_v_iterations
    "batch_size": 1875,  # 16 critic minibatches of a 30 000-step rollout
    "target_kl": 0.01,  # natural_pg.py:26
    "kl_dims": "mean",  # kl_divergence(...).mean() over batch and action dimensions
    "cg_max_steps": 10,  # natural_pg.py:25
    "cg_damping": 0.1,  # natural_pg.py:24
    "fisher_sub_sampling": 4,  # fvp_obs = obs[::4], natural_pg.py:92
    "line_search_kl_factor": 1.5,  # accepts KL <= 1.5 target_kl (trpo.py, cpo.py)
    "line_search_shrinking_factor": 0.8,
}


@dataclass
class SearchRule:
    """What the line search demands of a step: a reward improvement ≥ 0 (``require_improvement``) and a cost
    surrogate change ≤ ``cost_change_limit`` (None: no cost condition). The KL condition is always on."""

    require_improvement: bool = True
    cost_change_limit: float | None = None


@dataclass
class TrustRegionProblem:
    """The quantities of one actor step, for ``_step_direction``.

    ``g``: gradient of the reward surrogate; ``x ≈ (H + damping·I)⁻¹g`` by conjugate gradient; ``q = xᵀ(H +
    damping·I)x``; ``fvp`` the damped Fisher-vector product; ``cost_gradient()`` the gradient ``b`` of the cost
    surrogate (computed on demand); ``solve(v)`` conjugate gradient on ``fvp``; ``jc`` this iteration's ``J_c``.
    """

    g: th.Tensor
    x: th.Tensor
    q: float
    fvp: Callable[[th.Tensor], th.Tensor]
    cost_gradient: Callable[[], th.Tensor]
    solve: Callable[[th.Tensor], th.Tensor]
    jc: CostValue
    logs: dict[str, float] = field(default_factory=dict)


def _sub_sample(observations: th.Tensor | dict[str, th.Tensor], factor: int) -> th.Tensor | dict[str, th.Tensor]:
    if isinstance(observations, dict):
        return {key: value[::factor] for key, value in observations.items()}
    return observations[::factor]


class SafeTrustRegionBase(SafeOnPolicyAlgorithm):
    """A trust-region method for constrained MDPs; the shared base of CPO, PCPO and TRPOLag.

    The parameters follow sb3-contrib's ``TRPO`` where it has them (``learning_rate`` is the critics' rate: the
    actor takes the trust-region step and has none), and so do the defaults; the critics are not regularised or
    clipped unless asked (``critic_l2_coef``, ``max_grad_norm``). OmniSafe's values are
    :data:`~sb3_safe.common.profiles.OMNISAFE_TRUST_REGION_PROFILE`.

    :param policy: The policy model to use (MlpPolicy, CnnPolicy, MultiInputPolicy)
    :param env: The environment to learn from (if registered in gymnasium, can be str); it must put the
        per-step cost in ``info[cost_info_key]``
    :param learning_rate: the critics' learning rate, a float or a schedule of the progress remaining (1 to 0)
    :param n_steps: steps per env per rollout
    :param batch_size: the critics' minibatch size (a rollout smaller than it is one batch)
    :param gamma: discount factor
    :param cg_max_steps: conjugate-gradient iterations per solve
    :param cg_damping: damping added to the Fisher matrix, ``(H + damping·I)``
    :param line_search_shrinking_factor: the factor a rejected step is shrunk by
    :param line_search_max_iter: steps tried by the line search before the update is rejected
    :param line_search_kl_factor: a step is accepted only when its KL is at most this times ``target_kl``
        (OmniSafe: 1, SafePO-legacy: 1.5)
    :param n_critic_updates: passes of the critics over the rollout per update
    :param gae_lambda: GAE λ of the reward stream
    :param use_sde: use generalized State Dependent Exploration
    :param sde_sample_freq: sample a new gSDE noise matrix every n steps (-1: once per rollout)
    :param normalize_advantage: standardise the reward advantages over the rollout
    :param cost_adv_norm: normalisation of the cost advantages over the rollout:
        ``"center"`` (subtract the mean; OmniSafe), ``"standardize"`` (SafePO-legacy) or ``"none"``
    :param target_kl: δ, the trust region's size: the step is scaled to ``KL = δ`` under the quadratic model
    :param kl_dims: how a factorised action distribution's per-dimension KLs combine, in the Fisher matrix and the
        line search: ``"mean"`` (both references and sb3-contrib) or ``"sum"`` (the KL of the joint distribution)
    :param fisher_sub_sampling: the Fisher-vector products use every n-th sample (OmniSafe 1, SafePO-legacy 4)
    :param critic_l2_coef: L2 penalty on every critic parameter, weights and biases (OmniSafe's ``critic_norm_coef``)
    :param max_grad_norm: gradient-norm clip of each critic (None: no clipping)
    :param std_schedule: None (learned std) or a fixed, untrained std for Gaussian policies: a number or a
        schedule of the progress remaining, applied at the start of every rollout
    :param cost_limit: d, the limit on the undiscounted episode cost (a list of k limits for k constraints)
    :param cost_gamma: discount of the cost stream (None: ``gamma``)
    :param cost_gae_lambda: GAE λ of the cost stream (None: ``gae_lambda``)
    :param cost_info_key: the ``info`` key holding the per-step cost
    :param ep_cost_source: ``"window"`` (last ``stats_window_size`` episodes) or ``"last_rollout"``
    :param ep_cost_confidence: z of the upper bound on ``J_c``, the mean episode cost plus z standard errors
        (0: the mean; ``docs/algorithms/common.rst``, "The episode-cost estimate J_c")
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

    def __init__(
        self,
        policy: str | type[CostActorCriticPolicy],
        env: GymEnv | str,
        learning_rate: float | Schedule = 1e-3,
        n_steps: int = 2048,
        batch_size: int = 128,
        gamma: float = 0.99,
        cg_max_steps: int = 15,
        cg_damping: float = 0.1,
        line_search_shrinking_factor: float = 0.8,
        line_search_max_iter: int = 10,
        line_search_kl_factor: float = 1.0,
        n_critic_updates: int = 10,
        gae_lambda: float = 0.95,
        use_sde: bool = False,
        sde_sample_freq: int = -1,
        normalize_advantage: bool = True,
        cost_adv_norm: AdvNorm = "center",
        target_kl: float = 0.01,
        kl_dims: KLDims = "mean",
        fisher_sub_sampling: int = 1,
        critic_l2_coef: float = 0.0,
        max_grad_norm: float | None = None,
        std_schedule: float | Schedule | None = None,
        cost_limit: float | list[float] = 25.0,
        cost_gamma: float | None = None,
        cost_gae_lambda: float | None = None,
        cost_info_key: CostKey = "cost",
        ep_cost_source: EpCostSource = "window",
        ep_cost_confidence: float = 0.0,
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
            gamma=gamma,
            gae_lambda=gae_lambda,
            ent_coef=0.0,
            vf_coef=1.0,
            max_grad_norm=max_grad_norm,
            use_sde=use_sde,
            sde_sample_freq=sde_sample_freq,
            cost_limit=cost_limit,
            cost_gamma=cost_gamma,
            cost_gae_lambda=cost_gae_lambda,
            cost_info_key=cost_info_key,
            ep_cost_source=ep_cost_source,
            ep_cost_confidence=ep_cost_confidence,
            critic_learning_rate=learning_rate,  # the critics follow learning_rate (sb3-contrib's TRPO)
            std_schedule=std_schedule,
            rollout_buffer_class=rollout_buffer_class,
            rollout_buffer_kwargs=rollout_buffer_kwargs,
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            policy_kwargs=policy_kwargs,
            verbose=verbose,
            seed=seed,
            device=device,
            _init_setup_model=False,
            supported_action_spaces=(spaces.Box, spaces.Discrete, spaces.MultiDiscrete, spaces.MultiBinary),
        )
        positive_ints = {
            "batch_size": batch_size, "cg_max_steps": cg_max_steps, "line_search_max_iter": line_search_max_iter,
            "n_critic_updates": n_critic_updates, "fisher_sub_sampling": fisher_sub_sampling,
        }  # fmt: skip
        for name, value in positive_ints.items():
            if not isinstance(value, (int, np.integer)) or isinstance(value, bool) or value < 1:
                raise ValueError(f"{name} must be a positive integer, got {value!r}.")
        if not 0 < line_search_shrinking_factor < 1:
            raise ValueError(f"line_search_shrinking_factor must be in (0, 1), got {line_search_shrinking_factor}.")
        for name, size in (("target_kl", target_kl), ("line_search_kl_factor", line_search_kl_factor)):
            if size is None or not size > 0:
                raise ValueError(f"{name} must be a number > 0 (the trust region's size), got {size!r}.")
        if cg_damping < 0:
            raise ValueError(f"cg_damping must be >= 0, got {cg_damping}.")
        if kl_dims not in ("mean", "sum"):
            raise ValueError(f"kl_dims must be 'mean' or 'sum', got {kl_dims!r}.")
        self._set_advantage_normalization(normalize_advantage, cost_adv_norm)
        self.batch_size = batch_size
        self.cg_max_steps = cg_max_steps
        self.cg_damping = cg_damping
        self.line_search_shrinking_factor = line_search_shrinking_factor
        self.line_search_max_iter = line_search_max_iter
        self.line_search_kl_factor = line_search_kl_factor
        self.n_critic_updates = n_critic_updates
        self.target_kl = target_kl
        self.kl_dims: KLDims = kl_dims
        self.fisher_sub_sampling = fisher_sub_sampling
        self.critic_l2_coef = critic_l2_coef
        if _init_setup_model:
            self._setup_model()

    def _setup_model(self) -> None:
        super()._setup_model()
        if self.env is not None:  # here, not in __init__: ``load`` builds the model with default sizes first
            sizes = {"batch_size": self.batch_size}
            warn_about_batch_sizes(sizes, self.n_steps, self.env.num_envs, signature_defaults(type(self), sizes))

    # ------------------------------------------------------------------------------------------
    # Hooks: what CPO, PCPO and TRPOLag change
    # ------------------------------------------------------------------------------------------
    def _reward_advantages(self, advantages: th.Tensor, cost_advantages: th.Tensor) -> th.Tensor:
        """The advantages of the surrogate the step increases: ``A_r`` (CPO, PCPO); TRPOLag mixes in ``A_c``."""
        return advantages

    def _cost_objective(self, ratio: th.Tensor, cost_advantages: th.Tensor) -> th.Tensor:
        """The cost surrogate ``mean(ρ·A_c)`` the line search tracks; with k constraints (TRPOLag only) the sum of
        the k surrogates, logged as ``cost_surrogate_change``."""
        if cost_advantages.ndim > 1:
            return (ratio.unsqueeze(-1) * cost_advantages).mean(dim=0).sum()
        return (ratio * cost_advantages).mean()

    def _step_direction(self, problem: TrustRegionProblem) -> tuple[th.Tensor, SearchRule, dict[str, float]]:
        """The full step (before the line search), what the line search demands, and values to log (with
        ``cost_weight``). Implemented by each algorithm."""
        raise NotImplementedError

    # ------------------------------------------------------------------------------------------
    # The shared update
    # ------------------------------------------------------------------------------------------
    def _actor_parameters(self) -> list[nn.Parameter]:
        """The actor's trainable parameters (the optimizer's ``actor`` group: a fixed std is not among them)."""
        return [p for group in self.policy.optimizer.param_groups if group.get("name") == ACTOR_GROUP for p in group["params"]]

    def _mean_episode_length(self) -> float:
        """Mean length of the episodes ``J_c`` is computed from (for ``violation_scale="1/ep_len"``).

        When none finished (``J_c`` is then the last valid value), the last known mean length; before any, the
        rollout's length per env ``n_steps`` (no episode was shorter).
        """
        lengths = [float(info["l"]) for info in self.ep_info_buffer or [] if "l" in info]
        if self.ep_cost_source == "last_rollout":
            n = len(self._rollout_ep_costs)
            lengths = lengths[-n:] if n else []
        if lengths:
            self._last_mean_episode_length = float(np.mean(lengths))
        return getattr(self, "_last_mean_episode_length", float(self.n_steps))

    def train(self) -> None:
        """One update from the rollout buffer (``docs/algorithms/cpo.rst``, "One iteration")."""
        jc = self._start_update()
        full = next(self.rollout_buffer.get(None))
        logs = self._actor_update(full, jc)
        logs.update(self._critic_update())
        self._n_updates += 1
        self._record_update_logs(logs, jc)

    def _actor_update(self, full: CostSamples, jc: CostValue) -> dict[str, float]:
        """The trust-region step on the whole rollout; :return: values to log."""
        params = self._actor_parameters()
        observations, actions = full.observations, self._batch_actions(full)
        reward_advantages = self._reward_advantages(full.advantages, full.cost_advantages)
        with th.no_grad():  # the torch distribution: a snapshot (the SB3 wrapper object is reused by later calls)
            old_distribution = self.policy.get_distribution(observations).distribution
            if self.fisher_sub_sampling > 1:
                fisher_observations = _sub_sample(observations, self.fisher_sub_sampling)
                old_fisher = self.policy.get_distribution(fisher_observations).distribution
        if self.fisher_sub_sampling > 1:
            kl = exact_kl(old_fisher, self.policy.get_distribution(fisher_observations), self.kl_dims)
            distribution = self.policy.get_distribution(observations)
        else:
            distribution = self.policy.get_distribution(observations)
            kl = exact_kl(old_distribution, distribution, self.kl_dims)

        ratio = th.exp(th.clamp(distribution.log_prob(actions) - full.old_log_prob, max=MAX_LOG_RATIO))
        reward_objective = (ratio * reward_advantages).mean()
        cost_objective = self._cost_objective(ratio, full.cost_advantages)
        fvp = fisher_vector_product(kl, params, self.cg_damping)
        g = flat_grad(reward_objective, params, retain_graph=True)
        x = conjugate_gradient(fvp, g, self.cg_max_steps)
        cost_gradient: list[th.Tensor] = []

        def get_cost_gradient() -> th.Tensor:
            if not cost_gradient:
                cost_gradient.append(flat_grad(cost_objective, params, retain_graph=True))
            return cost_gradient[0]

        problem = TrustRegionProblem(
            g=g.detach(),
            x=x.detach(),
            q=float(x @ fvp(x)),
            fvp=fvp,
            cost_gradient=lambda: get_cost_gradient().detach(),
            solve=lambda vector: conjugate_gradient(fvp, vector, self.cg_max_steps).detach(),
            jc=jc,
        )
        step, rule, logs = self._step_direction(problem)

        # backtracking line search on the whole rollout
        step = step.detach()
        theta_old = [p.detach().clone() for p in params]
        reward_before, cost_before = float(reward_objective.detach()), float(cost_objective.detach())
        last: dict[str, th.Tensor] = {}

        def set_parameters(fraction: float) -> None:
            start = 0
            with th.no_grad():
                for param, old in zip(params, theta_old, strict=True):
                    n = param.numel()
                    param.copy_(old + fraction * step[start : start + n].view_as(param) if fraction else old)
                    start += n

        def evaluate(fraction: float) -> LineSearchPoint:
            set_parameters(fraction)
            with th.no_grad():
                new = self.policy.get_distribution(observations)
                log_ratio = new.log_prob(actions) - full.old_log_prob
                ratio = th.exp(th.clamp(log_ratio, max=MAX_LOG_RATIO))
                last.update(
                    reward=(ratio * reward_advantages).mean(),
                    cost=self._cost_objective(ratio, full.cost_advantages),
                    kl=exact_kl(old_distribution, new, self.kl_dims),
                    approx_kl=th.mean((ratio - 1) - th.clamp(log_ratio, max=MAX_LOG_RATIO)),
                )
            return LineSearchPoint(float(last["reward"]) - reward_before, float(last["cost"]) - cost_before, float(last["kl"]))

        fraction, iteration = 0.0, 0
        if th.isfinite(step).all():  # a non-finite step (e.g. from non-finite advantages) is not tried
            fraction, iteration, _ = backtracking_line_search(
                evaluate,
                self.line_search_max_iter,
                self.line_search_shrinking_factor,
                self.line_search_kl_factor * self.target_kl,
                rule.require_improvement,
                rule.cost_change_limit,
            )
        accepted = iteration > 0
        if accepted:
            logs.update(
                policy_objective=float(last["reward"]),
                kl=float(last["kl"]),
                approx_kl=float(last["approx_kl"]),
                cost_surrogate_change=float(last["cost"]) - cost_before,
            )
        else:
            set_parameters(0.0)  # no step met the conditions: back to the old parameters
            logs.update(policy_objective=reward_before, kl=0.0, approx_kl=0.0, cost_surrogate_change=0.0)
        logs.update(
            is_line_search_success=float(accepted),
            line_search_steps=float(iteration),
            step_fraction=fraction,
            actor_updates=float(accepted),
            policy_gradient_loss=-logs["policy_objective"],
        )
        return logs

    def _critic_update(self) -> dict[str, float]:
        """``n_critic_updates`` passes of minibatches of ``batch_size`` over both critics, after the actor step.

        The actor's gradients are dropped before each step (a features extractor shared with the actor is not
        moved by the critics, as in sb3-contrib's TRPO); non-finite losses skip their step.
        """
        actor_params = self._actor_parameters()
        value_losses, cost_value_losses = [], []
        updates = skipped = 0
        for _ in range(self.n_critic_updates):
            for rollout_data in self.rollout_buffer.get(self.batch_size):
                values, cost_values = self.policy.predict_values_with_cost(rollout_data.observations)
                value_loss = F.mse_loss(rollout_data.returns, values.flatten())
                cost_value_loss = F.mse_loss(rollout_data.cost_returns, cost_values.reshape(rollout_data.cost_returns.shape))
                loss = value_loss + cost_value_loss + self._critic_l2()
                value_losses.append(value_loss.detach())
                cost_value_losses.append(cost_value_loss.detach())
                if self._gradient_step(loss, frozen=actor_params):
                    updates += 1
                else:
                    skipped += 1
        logs = {
            "value_loss": th.stack(value_losses).mean().item(),
            "cost_value_loss": th.stack(cost_value_losses).mean().item(),
            "critic_updates": float(updates),
        }
        if skipped:
            logs["skipped_nonfinite"] = float(skipped)
        return logs

    def _record_update_logs(self, logs: dict[str, float], jc: CostValue) -> None:
        for key, value in logs.items():
            self.logger.record(f"train/{key}", value)
        self._record_shared_update_logs(jc)
