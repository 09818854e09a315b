"""PPO-Lagrangian: PPO with a Lagrange multiplier trained by gradient ascent (algorithms.md §2)."""

from __future__ import annotations

from typing import Any, ClassVar, Literal

import torch as th
from stable_baselines3.common.type_aliases import GymEnv

from sb3_safe.common.constraints import LagrangeMultiplier
from sb3_safe.common.policies import CostActorCriticPolicy
from sb3_safe.common.ppo_base import SAFEPO_LEGACY_PROFILE, SafePPOBase, clipped_surrogate


class PPOLag(SafePPOBase):
    """PPO-Lagrangian (Ray, Achiam & Amodei 2019, "Benchmarking Safe Exploration in Deep RL").

    Solves ``max J_r s.t. J_c <= d`` at the saddle point of ``J_r − λ(J_c − d)``. Once per
    iteration the multiplier takes one optimizer step on ``−λ·(J_c − d)`` and is clamped to
    ``[0, λ_max]``; the actor then runs PPO on ``A = (A_r − λ·A_c)/(1 + λ)``.

    Defaults are OmniSafe's (``lambda_lr=0.035``, init 0.001, Adam, ``n_epochs=40``; the shared
    defaults of ``SafePPOBase``). The P2BPO paper's baseline profile (SafePO-legacy) is
    ``lambda_lr=0.2``, ``lagrangian_multiplier_init=0.001``, ``lag_loss_form="separate"``,
    ``ep_cost_source="last_rollout"``, ``cost_adv_norm="standardize"`` (``PPOLag.paper_profile``).

    :param policy: The policy model to use (MlpPolicy, CnnPolicy, MultiInputPolicy)
    :param env: The environment to learn from; it must put the per-step cost in ``info["cost"]``
    :param lagrangian_multiplier_init: initial λ
    :param lambda_lr: learning rate of the multiplier's optimizer
    :param lambda_optimizer: ``"Adam"`` (steps of about ±lambda_lr) or ``"SGD"`` (steps ``lr·(J_c − d)``)
    :param lambda_max: upper bound of λ (None: unbounded)
    :param lag_loss_form: ``"mixed"`` (PPO on the mixed advantage; OmniSafe, SafePO) or ``"separate"``
        (SafePO-legacy: ``(−S_R + λ·mean(ρ·A_c))/(1 + λ)`` with an unclipped cost surrogate)
    :param kwargs: the shared arguments of ``SafePPOBase`` (``cost_limit``, ``n_steps``, ``batch_size``, ...)
    """

    #: the P2BPO paper's PPO-Lag baseline (SafePO-legacy): ``PPOLag("MlpPolicy", env, **PPOLag.paper_profile)``
    paper_profile: ClassVar[dict[str, Any]] = {
        **SAFEPO_LEGACY_PROFILE,
        "lagrangian_multiplier_init": 0.001,  # appendix Table 2 (SafePO-legacy's own lambda_lr is 0.035)
        "lambda_lr": 0.2,
        "lag_loss_form": "separate",
    }
    dual: LagrangeMultiplier

    def __init__(
        self,
        policy: str | type[CostActorCriticPolicy],
        env: GymEnv | str,
        lagrangian_multiplier_init: float = 0.001,
        lambda_lr: float = 0.035,
        lambda_optimizer: Literal["Adam", "SGD"] = "Adam",
        lambda_max: float | None = None,
        lag_loss_form: Literal["mixed", "separate"] = "mixed",
        _init_setup_model: bool = True,
        **kwargs: Any,
    ):
        super().__init__(policy, env, _init_setup_model=False, **kwargs)
        if lag_loss_form not in ("mixed", "separate"):
            raise ValueError(f"lag_loss_form must be 'mixed' or 'separate', got {lag_loss_form!r}.")
        self.lagrangian_multiplier_init = lagrangian_multiplier_init
        self.lambda_lr = lambda_lr
        self.lambda_optimizer = lambda_optimizer
        self.lambda_max = lambda_max
        self.lag_loss_form = lag_loss_form
        if _init_setup_model:
            self._setup_model()

    def _setup_dual(self) -> LagrangeMultiplier:
        return LagrangeMultiplier(self.lagrangian_multiplier_init, self.lambda_lr, self.lambda_optimizer, self.lambda_max)

    @property
    def lagrange_multiplier(self) -> float:
        """The current λ (>= 0)."""
        return self.dual.value

    def _actor_loss(
        self, ratio: th.Tensor, log_ratio: th.Tensor, adv: th.Tensor, cost_adv: th.Tensor, clip_range: float, jc: float
    ) -> tuple[th.Tensor, dict[str, th.Tensor]]:
        if self.lag_loss_form == "mixed":
            return super()._actor_loss(ratio, log_ratio, adv, cost_adv, clip_range, jc)
        lam = self.dual.value
        return (-clipped_surrogate(ratio, adv, clip_range) + lam * (ratio * cost_adv).mean()) / (1.0 + lam), {}

    def _record_penalty_logs(self, jc: float) -> None:
        self.logger.record("train/lagrange_multiplier", self.dual.value)
