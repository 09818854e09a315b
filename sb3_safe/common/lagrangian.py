"""``LagrangianMixin``: the ``multiplier_*`` parameters of a Lagrangian algorithm and the multiplier they build.

PPOLag's λ, P2BPO's χ, FOCOPS's ν and TRPOLag's λ are the same object, a
:class:`~sb3_safe.common.penalty_state.LagrangeMultiplier` trained by gradient ascent on ``λ·(J_c − d)``
(``docs/algorithms/common.rst``, "The penalty state"); this mix-in is its one home.
"""

from __future__ import annotations

from typing import Literal

from sb3_safe.common.penalty_state import LagrangeMultiplier, PenaltyState

MultiplierOptimizer = Literal["Adam", "SGD"]


class LagrangianMixin:
    """The multiplier group of a Lagrangian algorithm: ``multiplier_init``, ``multiplier_lr``,
    ``multiplier_optimizer`` and ``multiplier_max``, and the multiplier built from them.

    The algorithm keeps its explicit SB3-style signature (each of the four with its ``:param`` line), stores them
    with :meth:`_set_multiplier_parameters` in its ``__init__`` and lists the mix-in before its base class
    (``class PPOLag(LagrangianMixin, SafePPOBase)``), so that :meth:`_setup_penalty_state` builds the multiplier.

    It assumes nothing of the base: no rollout buffer, no on-policy ``train()``, only the four attributes it
    sets. An on-policy base (:class:`~sb3_safe.common.on_policy_algorithm.SafeOnPolicyAlgorithm`) and the off-policy mix-in
    (:class:`~sb3_safe.common.off_policy_algorithm.SafeOffPolicyMixin`, for SACLag, TD3Lag and DDPGLag) call
    ``_setup_penalty_state()`` in their ``_setup_model()``, store the result as ``penalty_state`` (saved with the
    model) and step it with ``update(J_c, cost_limit)`` as often as their rule says.
    """

    multiplier_init: float
    multiplier_lr: float
    multiplier_optimizer: MultiplierOptimizer
    multiplier_max: float | None
    n_costs: int  # SafeAlgorithmMixin's: one multiplier per constraint
    penalty_state: PenaltyState  # the base's: what _setup_penalty_state built

    @property
    def lagrange_multiplier(self) -> float:
        """The current multiplier (>= 0: PPOLag's and TRPOLag's λ, FOCOPS's ν, P2BPO's χ, the off-policy
        Lagrangians' λ); with k constraints the first (``penalty_state.values`` holds all k)."""
        return self.penalty_state.first

    def _set_multiplier_parameters(
        self,
        multiplier_init: float,
        multiplier_lr: float,
        multiplier_optimizer: MultiplierOptimizer,
        multiplier_max: float | None,
    ) -> None:
        """Store the multiplier group (checked when :meth:`_setup_penalty_state` builds the multiplier)."""
        self.multiplier_init = multiplier_init
        self.multiplier_lr = multiplier_lr
        self.multiplier_optimizer = multiplier_optimizer
        self.multiplier_max = multiplier_max

    def _setup_penalty_state(self) -> LagrangeMultiplier:
        """The multiplier: ``multiplier_init``, one ``multiplier_optimizer`` step of rate ``multiplier_lr`` per
        update, clamped to ``[0, multiplier_max]``; one per constraint with k limits (the rule for k constraints of
        every Lagrangian algorithm, ``docs/algorithms/constraints.rst``)."""
        return LagrangeMultiplier(
            self.multiplier_init,
            self.multiplier_lr,
            self.multiplier_optimizer,
            self.multiplier_max,
            n_costs=self.n_costs,
        )
