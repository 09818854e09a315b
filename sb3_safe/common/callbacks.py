"""Deprecated alias (since 0.2.0, ``docs/changelog.rst``; goes in 0.3.0): the cost-aware callbacks live in
:mod:`sb3_safe.callbacks`.

Kept so that configs and code written against it (``sb3_safe.common.callbacks.CostLimitScheduleCallback`` in a
zoo YAML, for example) keep working. The names are looked up when used, so ``common`` does not import
``callbacks`` (no folder loop).
"""

from sb3_safe.common.deprecation import moved_names

__getattr__ = moved_names(
    __name__,
    {
        "CostLimitScheduleCallback": "sb3_safe.callbacks.cost_limit",
        "ProgressCSVCallback": "sb3_safe.callbacks.progress_csv",
        "SafeEvalCallback": "sb3_safe.callbacks.safe_eval",
        "SelectionLiteral": "sb3_safe.callbacks.safe_eval",
        "parse_cost_limit_schedule": "sb3_safe.callbacks.cost_limit",
    },
)
