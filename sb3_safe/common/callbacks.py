"""Old import path of the cost-aware callbacks, which live in :mod:`sb3_safe.callbacks` now.

Kept so that configs and code written against it (``sb3_safe.common.callbacks.CostLimitScheduleCallback`` in a
zoo YAML, for example) keep working.
"""

from sb3_safe.callbacks.cost_limit import CostLimitScheduleCallback, parse_cost_limit_schedule
from sb3_safe.callbacks.progress_csv import ProgressCSVCallback
from sb3_safe.callbacks.safe_eval import SafeEvalCallback, SelectionLiteral

__all__ = [
    "CostLimitScheduleCallback",
    "ProgressCSVCallback",
    "SafeEvalCallback",
    "SelectionLiteral",
    "parse_cost_limit_schedule",
]
