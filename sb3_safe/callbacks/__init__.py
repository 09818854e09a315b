"""Training callbacks: cost-aware evaluation (``SafeEvalCallback``), cost-limit schedules, the training-episode log,
episode-limit curricula (static, dynamic), evenly spaced checkpoints, resume checkpoints (``ResumeCallback``),
rollout-start resets, and the optional exact-episode batches (``EpisodeBatchPPO``/``A2C``/``TRPO``)."""

from sb3_safe.callbacks.checkpoints import EvenCheckpointCallback, latest_checkpoint, load_sidecars
from sb3_safe.callbacks.cost_limit import CostLimitScheduleCallback, parse_cost_limit_schedule
from sb3_safe.callbacks.curricula import (
    DynamicLimitCurriculum,
    LimitCurriculumBase,
    ResetAtRolloutStart,
    StaticLimitCurriculum,
)
from sb3_safe.callbacks.episode_batches import (
    EpisodeBatchA2C,
    EpisodeBatchMixin,
    EpisodeBatchPPO,
    EpisodeBatchTRPO,
    VariableRolloutBuffer,
)
from sb3_safe.callbacks.episode_log import EpisodeLogCallback
from sb3_safe.callbacks.progress_csv import ProgressCSVCallback
from sb3_safe.callbacks.resume import ResumeCallback
from sb3_safe.callbacks.safe_eval import SafeEvalCallback
from sb3_safe.callbacks.schedule import (
    DYNAMIC_TRPO_STATES,
    DynamicSchedule,
    LimitSchedule,
    StaticSchedule,
    paper_code_threshold,
    two_thirds_min_count,
)

__all__ = [
    "DYNAMIC_TRPO_STATES",
    "CostLimitScheduleCallback",
    "DynamicLimitCurriculum",
    "DynamicSchedule",
    "EpisodeBatchA2C",
    "EpisodeBatchMixin",
    "EpisodeBatchPPO",
    "EpisodeBatchTRPO",
    "EpisodeLogCallback",
    "EvenCheckpointCallback",
    "LimitCurriculumBase",
    "LimitSchedule",
    "ProgressCSVCallback",
    "ResetAtRolloutStart",
    "ResumeCallback",
    "SafeEvalCallback",
    "StaticLimitCurriculum",
    "StaticSchedule",
    "VariableRolloutBuffer",
    "latest_checkpoint",
    "load_sidecars",
    "paper_code_threshold",
    "parse_cost_limit_schedule",
    "two_thirds_min_count",
]
