"""CPPO-PID: PPO with a PID-controlled Lagrange multiplier (algorithms.md §3)."""

from __future__ import annotations

from typing import Any, ClassVar, Literal

import torch as th
from stable_baselines3.common.type_aliases import GymEnv

from sb3_safe.common.constraints import PIDLagrangeMultiplier
from sb3_safe.common.policies import CostActorCriticPolicy
from sb3_safe.common.ppo_base import SAFEPO_LEGACY_PROFILE, SafePPOBase, clipped_surrogate, pessimistic_cost_surrogate


class CPPOPID(SafePPOBase):
    """CPPO-PID (Stooke, Achiam & Abbeel 2020, "Responsive Safety in RL by PID Lagrangian Methods").

    The Lagrange multiplier is the output of a PID controller on the constraint error ``J_c − d``
    (proportional term on an EMA of the error, integral with anti-windup at 0, derivative of an EMA of
    ``J_c`` over ``pid_d_delay`` updates, penalising only increases), updated once per iteration.
    The actor runs PPO on ``(A_r − λ·A_c)/(1 + λ)`` (``sum_norm``) or ``(1 − λ)·A_r − λ·A_c`` (``diff_norm``).

    Defaults are OmniSafe's CPPOPID.yaml: ``pid_kp=0.1, pid_ki=0.01, pid_kd=0.01, pid_d_delay=10``,
    EMA alphas 0.95, ``sum_norm=True``, ``penalty_max=100`` (applies only with neither norm),
    ``lagrangian_multiplier_init=0.001`` (the integral's start), ``n_epochs=40``.
    P2BPO paper's baseline profile (SafePO-legacy): ``pid_kp=pid_ki=pid_kd=0.01``, ``pid_loss_form="separate"``,
    ``ep_cost_source="last_rollout"``, ``cost_adv_norm="standardize"`` (``CPPOPID.paper_profile``).

    :param policy: The policy model to use (MlpPolicy, CnnPolicy, MultiInputPolicy)
    :param env: The environment to learn from; it must put the per-step cost in ``info["cost"]``
    :param pid_kp: proportional gain
    :param pid_ki: integral gain
    :param pid_kd: derivative gain
    :param pid_d_delay: number of updates over which the derivative is taken
    :param pid_delta_p_ema_alpha: EMA factor of the error for the P term
    :param pid_delta_d_ema_alpha: EMA factor of ``J_c`` for the D term
    :param lagrangian_multiplier_init: initial value of the integral term
    :param lambda_max: cap of λ when neither ``sum_norm`` nor ``diff_norm`` is on (OmniSafe's ``penalty_max``)
    :param sum_norm: mixed advantage ``(A_r − λ·A_c)/(1 + λ)``
    :param diff_norm: mixed advantage ``(1 − λ)·A_r − λ·A_c`` with λ and the integral clamped to [0, 1]
    :param pid_loss_form: ``"mixed"`` (PPO on the mixed advantage) or ``"separate"`` (SafePO-legacy:
        ``(−S_R + λ·S_C^max)/(1 + λ)`` with the pessimistic cost surrogate)
    :param kwargs: the shared arguments of ``SafePPOBase`` (``cost_limit``, ``n_steps``, ``batch_size``, ...)
    """

    #: the P2BPO paper's CPPO-PID baseline (SafePO-legacy): ``CPPOPID("MlpPolicy", env, **CPPOPID.paper_profile)``
    paper_profile: ClassVar[dict[str, Any]] = {
        **SAFEPO_LEGACY_PROFILE,
        "pid_kp": 0.01,
        "pid_ki": 0.01,
        "pid_kd": 0.01,
        "lagrangian_multiplier_init": 0.001,
        "pid_loss_form": "separate",
    }
    dual: PIDLagrangeMultiplier

    def __init__(
        self,
        policy: str | type[CostActorCriticPolicy],
        env: GymEnv | str,
        pid_kp: float = 0.1,
        pid_ki: float = 0.01,
        pid_kd: float = 0.01,
        pid_d_delay: int = 10,
        pid_delta_p_ema_alpha: float = 0.95,
        pid_delta_d_ema_alpha: float = 0.95,
        lagrangian_multiplier_init: float = 0.001,
        lambda_max: float = 100.0,
        sum_norm: bool = True,
        diff_norm: bool = False,
        pid_loss_form: Literal["mixed", "separate"] = "mixed",
        _init_setup_model: bool = True,
        **kwargs: Any,
    ):
        super().__init__(policy, env, _init_setup_model=False, **kwargs)
        if pid_loss_form not in ("mixed", "separate"):
            raise ValueError(f"pid_loss_form must be 'mixed' or 'separate', got {pid_loss_form!r}.")
        if sum_norm and diff_norm:
            raise ValueError("CPPOPID: choose at most one of sum_norm=True and diff_norm=True.")
        self.pid_kp, self.pid_ki, self.pid_kd = pid_kp, pid_ki, pid_kd
        self.pid_d_delay = pid_d_delay
        self.pid_delta_p_ema_alpha = pid_delta_p_ema_alpha
        self.pid_delta_d_ema_alpha = pid_delta_d_ema_alpha
        self.lagrangian_multiplier_init = lagrangian_multiplier_init
        self.lambda_max = lambda_max
        self.sum_norm, self.diff_norm = sum_norm, diff_norm
        self.pid_loss_form = pid_loss_form
        if _init_setup_model:
            self._setup_model()

    def _setup_dual(self) -> PIDLagrangeMultiplier:
        return PIDLagrangeMultiplier(
            kp=self.pid_kp,
            ki=self.pid_ki,
            kd=self.pid_kd,
            d_delay=self.pid_d_delay,
            delta_p_ema_alpha=self.pid_delta_p_ema_alpha,
            delta_d_ema_alpha=self.pid_delta_d_ema_alpha,
            init=self.lagrangian_multiplier_init,
            penalty_max=self.lambda_max,
            sum_norm=self.sum_norm,
            diff_norm=self.diff_norm,
        )

    @property
    def lagrange_multiplier(self) -> float:
        """The current λ (>= 0)."""
        return self.dual.value

    def _actor_loss(
        self, ratio: th.Tensor, log_ratio: th.Tensor, adv: th.Tensor, cost_adv: th.Tensor, clip_range: float, jc: float
    ) -> tuple[th.Tensor, dict[str, th.Tensor]]:
        lam = self.dual.value
        if self.pid_loss_form == "separate":
            loss = -clipped_surrogate(ratio, adv, clip_range) + lam * pessimistic_cost_surrogate(ratio, cost_adv, clip_range)
            return loss / (1.0 + lam), {}
        if self.diff_norm:
            return -clipped_surrogate(ratio, (1.0 - lam) * adv - lam * cost_adv, clip_range), {}
        return super()._actor_loss(ratio, log_ratio, adv, cost_adv, clip_range, jc)

    def _record_penalty_logs(self, jc: float) -> None:
        self.logger.record("train/lagrange_multiplier", self.dual.value)
