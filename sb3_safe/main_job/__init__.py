"""The main job of ``make run`` (``sb3-safe run``): a safe agent and an unconstrained reference trained side by side
on a real task, the verdict of their stochastic policies against the cost limit, learning curves and a picture."""

from sb3_safe.main_job.job import (
    DEFAULT_ALGO,
    DEFAULT_ENV,
    DEFAULT_REFERENCE,
    QUICK_SETTINGS,
    JobResult,
    RunPlan,
    plan_runs,
    run_main_job,
)

__all__ = [
    "DEFAULT_ALGO",
    "DEFAULT_ENV",
    "DEFAULT_REFERENCE",
    "QUICK_SETTINGS",
    "JobResult",
    "RunPlan",
    "plan_runs",
    "run_main_job",
]
