"""IPO: Interior-point Policy Optimization with a log-barrier cost weight (algorithms.md §4)."""

from __future__ import annotations

import math
import warnings
from typing import Any, ClassVar, Literal

import torch as th
from stable_baselines3.common.type_aliases import GymEnv

from sb3_safe.common.policies import CostActorCriticPolicy
from sb3_safe.common.ppo_base import SAFEPO_LEGACY_PROFILE, SafePPOBase, clipped_surrogate, pessimistic_cost_surrogate

#: the argument of the log barrier below which the barrier falls back to the capped penalty
LOG_BARRIER_EPS = 1e-6


def ipo_penalty(jc: float, cost_limit: float, kappa: float, penalty_max: float) -> float:
    """The barrier's cost weight ``φ = κ/(d − J_c + 1e-8)``, set to ``penalty_max`` when negative
    (infeasible, ``J_c > d``) or larger than ``penalty_max`` (near the boundary)."""
    penalty = kappa / (cost_limit - jc + 1e-8)
    if penalty < 0 or penalty > penalty_max:
        return penalty_max
    return penalty


class IPO(SafePPOBase):
    """IPO (Liu, Ding & Liu, AAAI 2020, "IPO: Interior-point Policy Optimization under Constraints").

    The paper maximises ``L_clip + (1/t)·log(d − Ĵ_c)``; its gradient weights the cost surrogate by
    ``κ/(d − J_c)`` with ``κ = 1/t``. As both references (OmniSafe, SafePO) do, the default evaluates
    that weight once per iteration, ``φ = κ/(d − J_c)``, forced to ``penalty_max`` when infeasible or
    larger, and runs PPO on ``(A_r − φ·A_c)/(1 + φ)``. ``ipo_mode="log_barrier"`` is the paper's form
    ``−S_R − κ·log(d − Ĵ_c(θ))`` with ``Ĵ_c(θ) = J_c + mean(ρ·A_c)/(1 − γ)``; where its argument is not
    positive (J_c >= d, or the surrogate pushes it there) it falls back to the capped penalty, so the
    loss and its gradient stay finite. ``ipo_mode="separate"`` is SafePO-legacy's
    ``−S_R + φ·S_C^max`` (no ``1/(1 + φ)``).

    Defaults: ``kappa=0.01``, ``penalty_max=1.0``, ``n_epochs=10`` (OmniSafe IPO.yaml, without its
    reward/cost normalisation wrappers). P2BPO paper's baseline: ``kappa=0.01``, ``ipo_mode="separate"``,
    ``ep_cost_source="last_rollout"``, ``cost_adv_norm="standardize"`` (``IPO.paper_profile``).

    :param policy: The policy model to use (MlpPolicy, CnnPolicy, MultiInputPolicy)
    :param env: The environment to learn from; it must put the per-step cost in ``info["cost"]``
    :param kappa: κ = 1/t, the barrier coefficient
    :param penalty_max: cap of the weight φ (also its value when infeasible)
    :param ipo_mode: ``"penalty"`` (default), ``"separate"`` (SafePO-legacy) or ``"log_barrier"`` (paper)
    :param n_epochs: passes over the rollout per update
    :param kwargs: the shared arguments of ``SafePPOBase`` (``cost_limit``, ``n_steps``, ``batch_size``, ...)
    """

    #: the P2BPO paper's IPO baseline (SafePO-legacy): ``IPO("MlpPolicy", env, **IPO.paper_profile)``
    paper_profile: ClassVar[dict[str, Any]] = {
        **SAFEPO_LEGACY_PROFILE,
        "kappa": 0.01,  # appendix Table 2
        "penalty_max": 1.0,  # SafePO-legacy ipo.py
        "ipo_mode": "separate",
    }

    def __init__(
        self,
        policy: str | type[CostActorCriticPolicy],
        env: GymEnv | str,
        kappa: float = 0.01,
        penalty_max: float = 1.0,
        ipo_mode: Literal["penalty", "separate", "log_barrier"] = "penalty",
        n_epochs: int = 10,
        _init_setup_model: bool = True,
        **kwargs: Any,
    ):
        super().__init__(policy, env, n_epochs=n_epochs, _init_setup_model=False, **kwargs)
        if ipo_mode not in ("penalty", "separate", "log_barrier"):
            raise ValueError(f"ipo_mode must be 'penalty', 'separate' or 'log_barrier', got {ipo_mode!r}.")
        if kappa <= 0 or penalty_max <= 0:
            raise ValueError(f"IPO needs kappa > 0 and penalty_max > 0, got kappa={kappa}, penalty_max={penalty_max}.")
        self.kappa = kappa
        self.penalty_max = penalty_max
        self.ipo_mode = ipo_mode
        if _init_setup_model:
            self._setup_model()

    def _setup_model(self) -> None:
        super()._setup_model()
        if self.cost_limit <= 0:
            warnings.warn(
                f"IPO with cost_limit={self.cost_limit} <= 0: every cost is infeasible, so the weight stays at penalty_max.",
                stacklevel=2,
            )

    def _cost_weight(self, jc: float) -> float:
        return ipo_penalty(jc, self.cost_limit, self.kappa, self.penalty_max)

    def _actor_loss(
        self, ratio: th.Tensor, log_ratio: th.Tensor, adv: th.Tensor, cost_adv: th.Tensor, clip_range: float, jc: float
    ) -> tuple[th.Tensor, dict[str, th.Tensor]]:
        if self.ipo_mode == "penalty":
            return super()._actor_loss(ratio, log_ratio, adv, cost_adv, clip_range, jc)
        reward_surrogate = clipped_surrogate(ratio, adv, clip_range)
        if self.ipo_mode == "log_barrier":
            estimated_cost = jc + (ratio * cost_adv).mean() / (1.0 - self.gamma)
            slack = self.cost_limit - estimated_cost
            if slack.item() > LOG_BARRIER_EPS:
                return -reward_surrogate - self.kappa * th.log(slack), {"ipo_barrier_active": th.ones(())}
            # Outside the barrier's domain: the capped penalty (finite, pushes the cost down)
            penalty = self._cost_weight(jc)
            return -reward_surrogate + penalty * (ratio * cost_adv).mean(), {"ipo_barrier_active": th.zeros(())}
        penalty = self._cost_weight(jc)
        return -reward_surrogate + penalty * pessimistic_cost_surrogate(ratio, cost_adv, clip_range), {}

    def _record_penalty_logs(self, jc: float) -> None:
        self.logger.record("train/penalty", self._cost_weight(jc))
        self.logger.record("train/ipo_infeasible", int(jc >= self.cost_limit or not math.isfinite(jc)))
