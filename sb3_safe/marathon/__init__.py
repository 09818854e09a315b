"""The marathon tools of *Learning to Run a Marathon* (``docs/marathon.rst``): step limits that change during
training (:mod:`~sb3_safe.marathon.step_limit`), the episode-limit schedules as pure state machines
(:mod:`~sb3_safe.marathon.limit_schedules`) and the algorithms that collect batches of whole episodes
(:mod:`~sb3_safe.marathon.episode_batches`). The curricula and checkpoint callbacks that drive them live in
:mod:`sb3_safe.callbacks` (curricula, even_checkpoints), the checkpoint selection in :mod:`sb3_safe.selection`;
``docs/marathon.rst``, "Where the pieces live", maps each piece to its module."""

from sb3_safe.marathon.episode_batches import (
    EpisodeBatchA2C,
    EpisodeBatchMixin,
    EpisodeBatchPPO,
    EpisodeBatchTRPO,
    VariableRolloutBuffer,
)
from sb3_safe.marathon.limit_schedules import (
    DYNAMIC_TRPO_STATES,
    DynamicSchedule,
    LimitSchedule,
    StaticSchedule,
    paper_code_threshold,
    two_thirds_min_count,
)
from sb3_safe.marathon.step_limit import ElapsedTimeFeature, MutableStepLimit, make_marathon_env

__all__ = [
    "DYNAMIC_TRPO_STATES",
    "DynamicSchedule",
    "ElapsedTimeFeature",
    "EpisodeBatchA2C",
    "EpisodeBatchMixin",
    "EpisodeBatchPPO",
    "EpisodeBatchTRPO",
    "LimitSchedule",
    "MutableStepLimit",
    "StaticSchedule",
    "VariableRolloutBuffer",
    "make_marathon_env",
    "paper_code_threshold",
    "two_thirds_min_count",
]
