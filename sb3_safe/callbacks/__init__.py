"""Training callbacks (every class here is an SB3 ``BaseCallback``): cost-aware evaluation (``SafeEvalCallback``),
cost-limit schedules, the training-episode log, episode-limit curricula (static, dynamic), evenly spaced
checkpoints, resume checkpoints (``ResumeCallback``) and rollout-start resets. The episode-limit schedules and the
episode-batch algorithms they drive are in :mod:`sb3_safe.marathon`."""

from sb3_safe.callbacks.cost_limit import CostLimitScheduleCallback, parse_cost_limit_schedule
from sb3_safe.callbacks.curricula import (
    DynamicLimitCurriculum,
    LimitCurriculumBase,
    ResetAtRolloutStart,
    StaticLimitCurriculum,
)
from sb3_safe.callbacks.episode_log import EpisodeLogCallback
from sb3_safe.callbacks.even_checkpoints import EvenCheckpointCallback, latest_checkpoint, load_sidecars
from sb3_safe.callbacks.progress_csv import ProgressCSVCallback
from sb3_safe.callbacks.resume import ResumeCallback
from sb3_safe.callbacks.safe_eval import SafeEvalCallback
from sb3_safe.common.deprecation import moved_names

__all__ = [
    "CostLimitScheduleCallback",
    "DynamicLimitCurriculum",
    "EpisodeLogCallback",
    "EvenCheckpointCallback",
    "LimitCurriculumBase",
    "ProgressCSVCallback",
    "ResetAtRolloutStart",
    "ResumeCallback",
    "SafeEvalCallback",
    "StaticLimitCurriculum",
    "latest_checkpoint",
    "load_sidecars",
    "parse_cost_limit_schedule",
]

#: deprecated since 0.2.0: the schedules and the episode-batch algorithms moved to :mod:`sb3_safe.marathon`
MOVED_TO_MARATHON = (
    "DYNAMIC_TRPO_STATES",
    "DynamicSchedule",
    "EpisodeBatchA2C",
    "EpisodeBatchMixin",
    "EpisodeBatchPPO",
    "EpisodeBatchTRPO",
    "LimitSchedule",
    "StaticSchedule",
    "VariableRolloutBuffer",
    "paper_code_threshold",
    "two_thirds_min_count",
)
__getattr__ = moved_names(__name__, dict.fromkeys(MOVED_TO_MARATHON, "sb3_safe.marathon"))
