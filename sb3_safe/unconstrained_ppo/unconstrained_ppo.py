"""UnconstrainedPPO: PPO on the safe algorithms' own pipeline, the cost measured but not constrained."""

from __future__ import annotations

from typing import Any, ClassVar

from sb3_safe.common.ppo_base import SAFEPO_LEGACY_PROFILE, SafePPOBase


class UnconstrainedPPO(SafePPOBase):
    """PPO (Schulman et al. 2017) that ignores the cost: the unconstrained reference of the benchmark tables.

    It is ``SafePPOBase`` with no penalty state, so the actor loss is PPO's clipped surrogate on the reward
    advantages alone, while everything else is exactly what the safe algorithms run: the same rollout, the cost
    critic trained and ``rollout/ep_cost_mean`` / ``train/ep_cost_estimate`` logged, the same update schedule and
    defaults (OmniSafe's PPO). Comparing a safe algorithm with it isolates what the constraint costs in return.
    SB3's own ``PPO`` differs in its loop (per-minibatch advantage normalisation, no cost critic, SB3's KL rule),
    which is why the tables use this class. ``UnconstrainedPPO.paper_profile`` is SafePO-legacy's PPO loop, the
    one every ``paper_profile`` of the safe algorithms builds on.

    It takes exactly the arguments of :class:`~sb3_safe.common.ppo_base.SafePPOBase`; ``cost_limit`` is only
    logged (``train/cost_violation``) and used by evaluations to judge the result.
    """

    #: SafePO-legacy's PPO loop: ``UnconstrainedPPO("MlpPolicy", env, **UnconstrainedPPO.paper_profile)``
    paper_profile: ClassVar[dict[str, Any]] = {**SAFEPO_LEGACY_PROFILE}
