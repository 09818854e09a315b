"""Schedules written as strings: the one parser behind every ``lin_…`` value in configs and callbacks.

A schedule is a function of the progress remaining (1 at the start of training, 0 at the end), as in SB3.
Strings follow rl-zoo3's convention and extend it by an end value:

- ``"lin_<start>"``: linear from ``start`` to 0 (rl-zoo3's meaning, e.g. ``lin_3e-4`` for a learning rate);
- ``"lin_<start>_<end>"``: linear from ``start`` to ``end`` (e.g. ``lin_0.509_0.01``, SafePO-legacy's std anneal,
  or ``lin_50_25`` for a cost-limit curriculum).

They become SB3's own :class:`~stable_baselines3.common.utils.LinearSchedule`, so a model saved with one loads
without sb3-safe's config code.
"""

from __future__ import annotations

import re
from collections.abc import Callable

from stable_baselines3.common.utils import ConstantSchedule, LinearSchedule

_FLOAT = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
LINEAR_SCHEDULE_RE = re.compile(rf"^lin_({_FLOAT})(?:_({_FLOAT}))?$")


def parse_linear_schedule(text: str, what: str = "schedule") -> LinearSchedule:
    """``"lin_<start>"`` or ``"lin_<start>_<end>"`` as an SB3 ``LinearSchedule``; a clear error otherwise.

    :param text: the string
    :param what: what the value is (a config key, ...), named in the error
    """
    match = LINEAR_SCHEDULE_RE.match(text.strip())
    if match is None:
        raise ValueError(
            f"{what} {text!r} is not understood: write a number, 'lin_<start>' (linear from start to 0, e.g. "
            "lin_3e-4) or 'lin_<start>_<end>' (linear from start to end, e.g. lin_50_25)."
        )
    start = float(match.group(1))
    end = 0.0 if match.group(2) is None else float(match.group(2))
    return LinearSchedule(start, end, 1.0)


def parse_schedule(value: Callable[[float], float] | str | float, what: str = "schedule") -> Callable[[float], float]:
    """A number, a ``lin_…`` string or a callable of the progress remaining, as a callable of the progress remaining.

    :param value: the schedule as given
    :param what: what the value is, named in the error
    """
    if isinstance(value, str):
        return parse_linear_schedule(value, what)
    if callable(value):
        return value
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return ConstantSchedule(float(value))
    raise ValueError(f"{what} must be a number, 'lin_<start>', 'lin_<start>_<end>' or a callable, got {value!r}.")
