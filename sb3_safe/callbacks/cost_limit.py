"""``CostLimitScheduleCallback``: a cost-limit curriculum, ``model.cost_limit`` set from the training progress.

rl-zoo3 parses ``lin_*`` strings only for its own keys, so the schedule strings are parsed here
(``sb3_safe.common.schedules``).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from sb3_safe.common.schedules import parse_schedule


def parse_cost_limit_schedule(schedule: Callable[[float], float] | str | float) -> Callable[[float], float]:
    """A cost-limit schedule (``"lin_a_b"``: ``a`` at the start, ``b`` at the end; a number; or a callable of the
    progress remaining) as a callable of the progress remaining (``sb3_safe.common.schedules.parse_schedule``)."""
    return parse_schedule(schedule, "cost-limit schedule")


class CostLimitScheduleCallback(BaseCallback):
    """Set ``model.cost_limit`` from the training progress: a cost-limit curriculum.

    The limit is set at the start of training and at the end of every rollout, i.e. before the update
    that uses it. The progress is computed as ``1 − num_timesteps / total_timesteps``, which is the value
    SB3 assigns to ``_current_progress_remaining`` right after the rollout.

    :param schedule: ``"lin_a_b"`` (e.g. ``"lin_50_25"``: 50 at the start, 25 at the end), a number, or a
        callable of the progress remaining (1 → 0)
    :param verbose: 1 prints every change
    """

    def __init__(self, schedule: Callable[[float], float] | str | float, verbose: int = 0):
        super().__init__(verbose=verbose)
        self.schedule = parse_cost_limit_schedule(schedule)

    def _progress_remaining(self) -> float:
        total = getattr(self.model, "_total_timesteps", 0)
        if not total:
            return 1.0
        return float(min(max(1.0 - self.model.num_timesteps / total, 0.0), 1.0))

    def _apply(self) -> None:
        if not hasattr(self.model, "cost_limit"):
            raise TypeError(
                f"CostLimitScheduleCallback needs a safe algorithm with a cost_limit; {type(self.model).__name__} has none."
            )
        if getattr(self.model, "n_costs", 1) > 1:
            raise ValueError(
                f"CostLimitScheduleCallback schedules one limit, but the model has {self.model.n_costs} "  # type: ignore[attr-defined]
                "(docs/algorithms/constraints.rst): a schedule of several limits is not supported yet."
            )
        limit = float(self.schedule(self._progress_remaining()))
        if not np.isfinite(limit):
            raise ValueError(f"the cost-limit schedule returned a non-finite limit {limit}.")
        if self.verbose >= 1 and limit != self.model.cost_limit:
            print(f"cost_limit: {self.model.cost_limit:g} -> {limit:g} at {self.num_timesteps} steps")
        self.model.cost_limit = limit

    def _on_training_start(self) -> None:
        self._apply()

    def _on_rollout_end(self) -> None:
        self._apply()

    def _on_step(self) -> bool:
        return True
