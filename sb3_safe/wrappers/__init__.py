"""Cost wrappers: turn any gymnasium env into a cost env, adapt Safety-Gymnasium's 6-tuple API, monitor episode
costs. The mutable step limit of the marathon tools is :mod:`sb3_safe.marathon.step_limit`."""

from sb3_safe.common.deprecation import moved_names
from sb3_safe.wrappers.cost import CostWrapper, GymnasiumToSafetyGymnasium, SafetyGymnasiumToGymnasium
from sb3_safe.wrappers.monitor import CostMonitor, EpisodeCostWrapper

__all__ = [
    "CostMonitor",
    "CostWrapper",
    "EpisodeCostWrapper",
    "GymnasiumToSafetyGymnasium",
    "SafetyGymnasiumToGymnasium",
]

#: deprecated since 0.2.0: the step-limit wrappers moved to :mod:`sb3_safe.marathon`
__getattr__ = moved_names(
    __name__, dict.fromkeys(("ElapsedTimeFeature", "MutableStepLimit", "make_marathon_env"), "sb3_safe.marathon")
)
