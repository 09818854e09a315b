"""P2BPO: Permeable Penalty Barrier-based Policy Optimization (algorithms.md §6) — a reconstruction."""

from __future__ import annotations

from typing import Any, ClassVar, Literal

import torch as th
from stable_baselines3.common.type_aliases import GymEnv
from torch.nn import functional as F

from sb3_safe.common.constraints import LagrangeMultiplier
from sb3_safe.common.policies import CostActorCriticPolicy
from sb3_safe.common.ppo_base import SAFEPO_LEGACY_PROFILE, SafePPOBase, clipped_surrogate, cost_surrogate
from sb3_safe.p3o.p3o import violation_scale


def p2bpo_barrier(
    violation: th.Tensor, chi: float, beta: float, form: str = "chi_inside", threshold: float = 20.0
) -> tuple[th.Tensor, th.Tensor]:
    """The permeable barrier ``B``: ``softplus_β(χ·x)`` (R1, ``"chi_inside"``) or ``χ·softplus_β(x)`` (R2).

    ``softplus_β(z) = ln(1 + e^{βz})/β``; its derivative is ``sigmoid(βz)``, so for ``x < 0`` (constraint
    met) the barrier and its gradient are small but not zero (the "permeable" part), unlike P3O's ReLU.

    :return: the barrier and its gate (``∂B/∂x`` divided by χ: ``sigmoid(β·χ·x)`` for R1, ``sigmoid(β·x)`` for R2)
    """
    if form == "chi_inside":
        return F.softplus(chi * violation, beta=beta, threshold=threshold), th.sigmoid(beta * chi * violation)
    if form == "chi_outside":
        return chi * F.softplus(violation, beta=beta, threshold=threshold), th.sigmoid(beta * violation)
    raise ValueError(f"p2bpo_form must be 'chi_inside' (R1) or 'chi_outside' (R2), got {form!r}.")


class P2BPO(SafePPOBase):
    """P2BPO (Dey, Dasgupta & Dey, AAAI 2024, "P2BPO: Permeable Penalty Barrier-based Policy Optimization
    for Safe RL").

    **This is a reconstruction.** The main paper text and the authors' code were not available; only the
    appendix (softplus barrier with sharpness β, Lemma 1, the hyperparameter tables) and a third-party
    port were. The reconstructed update (algorithms.md §6.3, "R1") is: a penalty parameter χ ≥ 0 trained
    once per iteration like a Lagrange multiplier (Adam on ``−χ·(J_c − d)``), and the actor loss

        ``x = S_C + s·(J_c − d)``,  ``B = softplus_β(χ·x)``,  ``L = (−S_R + B)/(1 + χ)``

    with ``S_C = mean(ρ·A_c)``, ``s = 1 − γ``. The choices that are reconstructed, not known, each have a
    switch: where χ sits (``p2bpo_form``: ``"chi_inside"`` R1 or ``"chi_outside"`` R2, ``B = χ·softplus_β(x)``);
    the factor of ``J_c − d`` (``p2bpo_violation_scale``: ``"1-gamma"`` or 1.0); the division by ``1 + χ``
    (``p2bpo_normalize``); clipping of the cost ratio (``p2bpo_cost_clip``); and the ``J_c`` definition
    (``ep_cost_source``; the paper's SafePO-legacy base used ``"last_rollout"``).

    The gate ``sigmoid(β·χ·x)`` is ½ at the boundary, → 1 while violating and small but positive while
    feasible; the effective cost weight is ``χ·gate/(1 + χ)``.

    Defaults follow the appendix where it speaks (χ init 0.001, penalty lr 0.2, β = 10, d = 25, clip 0.2,
    lr 3e-4 linear decay) and the shared minibatch loop otherwise (``n_epochs=10, batch_size=64,
    target_kl=0.02``). ``P2BPO.paper_profile`` is what the paper ran: the appendix's values on SafePO-legacy's
    loop (30 000 steps per iteration, 80 full-batch actor steps, critics at 1e-4 in 40 passes of 16 minibatches,
    the fixed annealed std, ``J_c`` of the last rollout, standardised cost advantages); the appendix sets
    ``gae_lambda=0.97`` for Ant Run only.

    Why R1 is the default: a third-party port of P2BPO (github willsharpless/vdppo,
    ``rraa_rl/src/rl/utils/alg_utils.py``, ``_p2bpo_update_both``), which names the authors' code as its source,
    computes ``softplus_β(χ·(mean(ρ·A_c) + (1−γ)(J_c−d)))`` and divides by ``1 + χ``: R1 term for term. With χ
    inside the softplus the effective sharpness is ``β·χ`` (the barrier is nearly linear until χ ≳ 1); R2 keeps β.

    :param policy: The policy model to use (MlpPolicy, CnnPolicy, MultiInputPolicy)
    :param env: The environment to learn from; it must put the per-step cost in ``info["cost"]``
    :param penalty_init: initial χ
    :param penalty_lr: learning rate of χ's optimizer
    :param penalty_optimizer: ``"Adam"`` or ``"SGD"``
    :param penalty_max: upper bound of χ (None: unbounded)
    :param beta: the softplus sharpness β ("permeability": larger is closer to ReLU)
    :param p2bpo_form: ``"chi_inside"`` (R1, default) or ``"chi_outside"`` (R2)
    :param p2bpo_violation_scale: factor of ``J_c − d``: ``"1-gamma"`` (default) or a number (1.0 is P3O's convention)
    :param p2bpo_normalize: divide the actor loss by ``1 + χ``
    :param p2bpo_cost_clip: ``"none"`` (unclipped ratio in ``S_C``) or ``"pessimistic"``
    :param softplus_threshold: above ``β·z`` this the softplus is computed as linear (torch's ``threshold``)
    :param n_epochs: passes over the rollout per update
    :param kwargs: the shared arguments of ``SafePPOBase`` (``cost_limit``, ``n_steps``, ``batch_size``, ...)
    """

    #: the appendix's profile (Table 2 and SafePO-legacy's loop settings that the shared loop can express)
    paper_profile: ClassVar[dict[str, Any]] = {
        **SAFEPO_LEGACY_PROFILE,
        "penalty_init": 0.001,  # appendix Table 2
        "penalty_lr": 0.2,
        "beta": 10.0,
    }
    dual: LagrangeMultiplier

    def __init__(
        self,
        policy: str | type[CostActorCriticPolicy],
        env: GymEnv | str,
        penalty_init: float = 0.001,
        penalty_lr: float = 0.2,
        penalty_optimizer: Literal["Adam", "SGD"] = "Adam",
        penalty_max: float | None = None,
        beta: float = 10.0,
        p2bpo_form: Literal["chi_inside", "chi_outside"] = "chi_inside",
        p2bpo_violation_scale: float | Literal["1-gamma"] = "1-gamma",
        p2bpo_normalize: bool = True,
        p2bpo_cost_clip: Literal["none", "pessimistic"] = "none",
        softplus_threshold: float = 20.0,
        n_epochs: int = 10,
        _init_setup_model: bool = True,
        **kwargs: Any,
    ):
        super().__init__(policy, env, n_epochs=n_epochs, _init_setup_model=False, **kwargs)
        if p2bpo_form not in ("chi_inside", "chi_outside"):
            raise ValueError(f"p2bpo_form must be 'chi_inside' (R1) or 'chi_outside' (R2), got {p2bpo_form!r}.")
        if p2bpo_cost_clip not in ("none", "pessimistic"):
            raise ValueError(f"p2bpo_cost_clip must be 'none' or 'pessimistic', got {p2bpo_cost_clip!r}.")
        if beta <= 0:
            raise ValueError(f"beta must be > 0, got {beta}.")
        violation_scale(p2bpo_violation_scale, self.gamma)
        self.penalty_init = penalty_init
        self.penalty_lr = penalty_lr
        self.penalty_optimizer = penalty_optimizer
        self.penalty_max = penalty_max
        self.beta = beta
        self.p2bpo_form = p2bpo_form
        self.p2bpo_violation_scale = p2bpo_violation_scale
        self.p2bpo_normalize = p2bpo_normalize
        self.p2bpo_cost_clip = p2bpo_cost_clip
        self.softplus_threshold = softplus_threshold
        if _init_setup_model:
            self._setup_model()

    def _setup_dual(self) -> LagrangeMultiplier:
        return LagrangeMultiplier(self.penalty_init, self.penalty_lr, self.penalty_optimizer, self.penalty_max)

    @property
    def chi(self) -> float:
        """The current penalty parameter χ (>= 0)."""
        return self.dual.value

    def _actor_loss(
        self, ratio: th.Tensor, log_ratio: th.Tensor, adv: th.Tensor, cost_adv: th.Tensor, clip_range: float, jc: float
    ) -> tuple[th.Tensor, dict[str, th.Tensor]]:
        chi = self.dual.value
        reward_surrogate = clipped_surrogate(ratio, adv, clip_range)
        scale = violation_scale(self.p2bpo_violation_scale, self.gamma)
        violation = cost_surrogate(ratio, cost_adv, clip_range, self.p2bpo_cost_clip) + scale * (jc - self.cost_limit)
        barrier, gate = p2bpo_barrier(violation, chi, self.beta, self.p2bpo_form, self.softplus_threshold)
        loss = -reward_surrogate + barrier
        if self.p2bpo_normalize:
            loss = loss / (1.0 + chi)
        extra = {
            "p2bpo_violation": violation.detach(),
            "p2bpo_barrier": barrier.detach(),
            "p2bpo_gate": gate.detach(),
        }
        return loss, extra

    def _record_penalty_logs(self, jc: float) -> None:
        self.logger.record("train/p2bpo_chi", self.dual.value)
        self.logger.record("train/penalty", self.dual.value)
