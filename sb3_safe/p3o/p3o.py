"""P3O: Penalized PPO with an exact ReLU penalty on the cost surrogate (algorithms.md §5)."""

from __future__ import annotations

from typing import Any, ClassVar, Literal

import torch as th
from stable_baselines3.common.type_aliases import GymEnv
from torch.nn import functional as F

from sb3_safe.common.policies import CostActorCriticPolicy
from sb3_safe.common.ppo_base import SAFEPO_LEGACY_PROFILE, SafePPOBase, clipped_surrogate, cost_surrogate


def violation_scale(scale: float | str, gamma: float) -> float:
    """The factor ``s`` of ``J_c − d`` in the violation: a number, or ``"1-gamma"`` for ``1 − γ``."""
    if scale == "1-gamma":
        return 1.0 - gamma
    if isinstance(scale, (int, float)):
        return float(scale)
    raise ValueError(f"The violation scale must be a number or '1-gamma', got {scale!r}.")


class P3O(SafePPOBase):
    """P3O (Zhang et al., IJCAI 2022, "Penalized Proximal Policy Optimization for Safe RL").

    Actor loss ``−S_R + κ·ReLU(S_C + s·(J_c − d))``: plain PPO while the constraint is comfortably
    met, a constant-weight κ push on the cost surrogate while it is not (an exact penalty for κ
    large enough). Default (OmniSafe ``p3o.py``): ``S_C = mean(ρ·A_c)`` with the ratio unclipped and
    ``s = 1``. The paper's form is ``p3o_cost_clip="pessimistic"`` (``S_C = mean(max(ρ·A_c, clip(ρ)·A_c))``)
    and ``p3o_violation_scale="1-gamma"``.

    Defaults: ``kappa=20``, ``n_epochs=10`` (OmniSafe P3O.yaml; SafePO-legacy and the P2BPO appendix also
    use κ = 20). P2BPO paper's baseline: ``P3O.paper_profile``.

    :param policy: The policy model to use (MlpPolicy, CnnPolicy, MultiInputPolicy)
    :param env: The environment to learn from; it must put the per-step cost in ``info["cost"]``
    :param kappa: the penalty factor κ
    :param p3o_cost_clip: ``"none"`` (unclipped ratio) or ``"pessimistic"`` (the paper's max of both)
    :param p3o_violation_scale: the factor of ``J_c − d``: 1.0 or ``"1-gamma"`` (the paper)
    :param n_epochs: passes over the rollout per update
    :param kwargs: the shared arguments of ``SafePPOBase`` (``cost_limit``, ``n_steps``, ``batch_size``, ...)
    """

    #: the P2BPO paper's P3O baseline (SafePO-legacy): ``P3O("MlpPolicy", env, **P3O.paper_profile)``
    paper_profile: ClassVar[dict[str, Any]] = {
        **SAFEPO_LEGACY_PROFILE,
        "kappa": 20.0,  # appendix Table 2; SafePO-legacy p3o.py: κ·ReLU(mean(ρ·A_c) + J_c − d), unclipped ratio
        "p3o_cost_clip": "none",
        "p3o_violation_scale": 1.0,
    }

    def __init__(
        self,
        policy: str | type[CostActorCriticPolicy],
        env: GymEnv | str,
        kappa: float = 20.0,
        p3o_cost_clip: Literal["none", "pessimistic"] = "none",
        p3o_violation_scale: float | Literal["1-gamma"] = 1.0,
        n_epochs: int = 10,
        _init_setup_model: bool = True,
        **kwargs: Any,
    ):
        super().__init__(policy, env, n_epochs=n_epochs, _init_setup_model=False, **kwargs)
        if p3o_cost_clip not in ("none", "pessimistic"):
            raise ValueError(f"p3o_cost_clip must be 'none' or 'pessimistic', got {p3o_cost_clip!r}.")
        violation_scale(p3o_violation_scale, self.gamma)  # validate now, not at the first update
        if kappa < 0:
            raise ValueError(f"kappa must be >= 0, got {kappa}.")
        self.kappa = kappa
        self.p3o_cost_clip = p3o_cost_clip
        self.p3o_violation_scale = p3o_violation_scale
        if _init_setup_model:
            self._setup_model()

    def _actor_loss(
        self, ratio: th.Tensor, log_ratio: th.Tensor, adv: th.Tensor, cost_adv: th.Tensor, clip_range: float, jc: float
    ) -> tuple[th.Tensor, dict[str, th.Tensor]]:
        reward_loss = -clipped_surrogate(ratio, adv, clip_range)
        violation = cost_surrogate(ratio, cost_adv, clip_range, self.p3o_cost_clip) + violation_scale(
            self.p3o_violation_scale, self.gamma
        ) * (jc - self.cost_limit)
        cost_loss = self.kappa * F.relu(violation)
        extra = {
            "p3o_cost_loss": cost_loss.detach(),
            "reward_policy_loss": reward_loss.detach(),
            "p3o_active_frac": (violation > 0).float().detach(),
        }
        return reward_loss + cost_loss, extra

    def _record_penalty_logs(self, jc: float) -> None:
        self.logger.record("train/penalty", self.kappa)
