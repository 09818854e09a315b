"""Episode-limit schedules: pure-Python state machines of ``(N, L)`` pairs, no SB3 involved.

A state is ``(N, L)``: ``N`` episodes are judged per decision, ``L`` is the training step limit.
The dynamic schedule of "Learning to Run a Marathon" (reference code ``szegedai/rl_run_marathon``,
``trpo/src/train_dynamic.py``) grows the limit from 125 to 4000 steps while shrinking ``N`` so that
``N * L = 20000`` stays constant; it advances when more than ``K = round(2N/3)`` of the ``N`` episodes of a
batch reached the limit ("paper_code", the default), or, as the paper text reads, when at least ``2/3`` did
("two_thirds", i.e. ``count >= ceil(2N/3)``).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Sequence
from typing import Any

#: The dynamic TRPO schedule of the reference code: (N episodes per batch, step limit L).
DYNAMIC_TRPO_STATES: tuple[tuple[int, int], ...] = ((160, 125), (80, 250), (40, 500), (20, 1000), (10, 2000), (5, 4000))
#: The static schedule of the reference code: before and after the single switch.
STATIC_TRPO_BEFORE: tuple[int, int] = (20, 1000)
STATIC_TRPO_AFTER: tuple[int, int] = (10, 2000)

#: ``threshold(reached_count, n_episodes) -> advance?``
ThresholdFn = Callable[[int, int], bool]


def paper_code_threshold(n_episodes: int) -> int:
    """``K = round(2N/3)`` of the reference code: advance when strictly more than ``K`` episodes reached the limit.

    ``2N/3`` never has a fractional part of exactly 0.5, so Python's banker's rounding cannot differ from
    rounding half up here.
    """
    return round(2 * n_episodes / 3)


def two_thirds_min_count(n_episodes: int) -> int:
    """Minimal reached-count of the paper-text reading "at least 2/3 of the episodes": ``ceil(2N/3)``."""
    return math.ceil(2 * n_episodes / 3)


def _advance_paper_code(reached_count: int, n_episodes: int) -> bool:
    return reached_count > paper_code_threshold(n_episodes)


def _advance_two_thirds(reached_count: int, n_episodes: int) -> bool:
    # integer form of reached/N >= 2/3, free of float rounding
    return 3 * reached_count >= 2 * n_episodes


THRESHOLDS: dict[str, ThresholdFn] = {"paper_code": _advance_paper_code, "two_thirds": _advance_two_thirds}


def _check_states(states: Sequence[Sequence[int]]) -> list[tuple[int, int]]:
    """Validate a list of ``(N, L)`` states (positive integers)."""
    checked: list[tuple[int, int]] = []
    if len(states) == 0:
        raise ValueError("a schedule needs at least one (N, L) state")
    for state in states:
        if len(state) != 2:
            raise ValueError(f"each state must be a pair (N, L), got {state!r}")
        n_episodes, limit = state
        for name, value in (("N", n_episodes), ("L", limit)):
            if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1:
                raise ValueError(f"{name} must be a positive integer, got {value!r} in state {state!r}")
        checked.append((int(n_episodes), int(limit)))
    return checked


class _BaseSchedule:
    """Common part of the schedules: an ordered list of states and the index of the current one."""

    def __init__(self, states: Sequence[Sequence[int]]) -> None:
        self.states = _check_states(states)
        self.index = 0
        self.n_decisions = 0

    @property
    def state(self) -> tuple[int, int]:
        """The current ``(N, L)``."""
        return self.states[self.index]

    @property
    def n_episodes(self) -> int:
        """``N`` of the current state: episodes judged per decision."""
        return self.states[self.index][0]

    @property
    def step_limit(self) -> int:
        """``L`` of the current state: the training step limit."""
        return self.states[self.index][1]

    @property
    def is_final(self) -> bool:
        """True in the last (absorbing) state."""
        return self.index == len(self.states) - 1

    def constant_budget(self) -> bool:
        """True if ``N * L`` is the same in every state (the compute invariant of the paper's schedules)."""
        return len({n * limit for n, limit in self.states}) == 1

    def state_dict(self) -> dict[str, Any]:
        """JSON-serialisable state for resuming (states are included to detect a mismatching schedule)."""
        return {
            "type": type(self).__name__,
            "states": [list(s) for s in self.states],
            "index": self.index,
            "n_decisions": self.n_decisions,
        }

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        """Restore :meth:`state_dict` output; the state lists must match."""
        states = [tuple(s) for s in state_dict["states"]]
        if states != self.states:
            raise ValueError(f"schedule states differ: saved {states}, this schedule has {self.states}")
        index = int(state_dict["index"])
        if not 0 <= index < len(self.states):
            raise ValueError(f"saved state index {index} out of range for {len(self.states)} states")
        self.index = index
        self.n_decisions = int(state_dict.get("n_decisions", 0))

    def __repr__(self) -> str:
        return f"{type(self).__name__}(states={self.states}, index={self.index})"


class LimitSchedule(_BaseSchedule):
    """Dynamic schedule: advance one state when enough of a batch's episodes reached the step limit.

    :param states: ordered ``(N, L)`` pairs; the last one is absorbing. Default: the reference TRPO schedule
        ``(160, 125) ... (5, 4000)``.
    :param threshold: ``"paper_code"`` (advance if ``count > round(2N/3)``, default), ``"two_thirds"``
        (advance if ``count >= ceil(2N/3)``) or a callable ``(reached_count, n_episodes) -> bool``.
    """

    def __init__(
        self,
        states: Sequence[Sequence[int]] = DYNAMIC_TRPO_STATES,
        threshold: str | ThresholdFn = "paper_code",
    ) -> None:
        super().__init__(states)
        if callable(threshold):
            self.threshold_name = getattr(threshold, "__name__", "custom")
            self._advance_fn: ThresholdFn = threshold
        elif threshold in THRESHOLDS:
            self.threshold_name = threshold
            self._advance_fn = THRESHOLDS[threshold]
        else:
            raise ValueError(f"threshold must be one of {sorted(THRESHOLDS)} or a callable, got {threshold!r}")

    def min_count(self, n_episodes: int | None = None) -> int | None:
        """Smallest reached-count out of ``n_episodes`` (default ``N``) that advances, or None if none does."""
        n_episodes = self.n_episodes if n_episodes is None else n_episodes
        for count in range(n_episodes + 1):
            if self._advance_fn(count, n_episodes):
                return count
        return None

    def would_advance(self, reached: Sequence[bool]) -> bool:
        """Evaluate the rule on ``reached`` (any length) without changing the state."""
        n_episodes = len(reached)
        if n_episodes == 0:
            return False
        return (not self.is_final) and bool(self._advance_fn(int(sum(bool(r) for r in reached)), n_episodes))

    def decide(self, reached: Sequence[bool]) -> bool:
        """Judge one batch of exactly ``N`` episodes; advance at most one state. Returns True on an advance."""
        if len(reached) != self.n_episodes:
            raise ValueError(f"decide() takes exactly N={self.n_episodes} flags in state {self.index}, got {len(reached)}")
        return self._judge(reached)

    def decide_fraction(self, reached: Sequence[bool]) -> bool:
        """Judge the rule over however many episodes ``reached`` holds (``decision="rollout_fraction"``)."""
        if len(reached) == 0:
            raise ValueError("decide_fraction() needs at least one episode")
        return self._judge(reached)

    def _judge(self, reached: Sequence[bool]) -> bool:
        self.n_decisions += 1
        if self.would_advance(reached):
            self.index += 1
            return True
        return False

    def state_dict(self) -> dict[str, Any]:
        """See :meth:`_BaseSchedule.state_dict`; adds the threshold name."""
        return {**super().state_dict(), "threshold": self.threshold_name}


#: Name used by the spec for the dynamic schedule.
DynamicSchedule = LimitSchedule


class StaticSchedule(_BaseSchedule):
    """Static schedule: one permanent switch from ``before`` to ``after`` (decided by the callback)."""

    def __init__(self, before: Sequence[int] = STATIC_TRPO_BEFORE, after: Sequence[int] = STATIC_TRPO_AFTER) -> None:
        super().__init__([before, after])

    @property
    def switched(self) -> bool:
        """True once :meth:`switch` was called."""
        return self.index == 1

    def switch(self) -> bool:
        """Move to ``after``; returns True if this call switched (False if already switched)."""
        self.n_decisions += 1
        if self.switched:
            return False
        self.index = 1
        return True
