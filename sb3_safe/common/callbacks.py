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
        **dict.fromkeys(
            ("CostLimitScheduleCallback", "ProgressCSVCallback", "SafeEvalCallback", "parse_cost_limit_schedule"),
            "sb3_safe.callbacks",
        ),
        "SelectionLiteral": "sb3_safe.callbacks.safe_eval",
    },
)
