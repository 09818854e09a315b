"""Cost wrappers: turn any gymnasium env into a cost env, adapt Safety-Gymnasium's 6-tuple API,
monitor episode costs, and change the episode step limit during training."""

from sb3_safe.wrappers.cost import CostWrapper, GymnasiumToSafetyGymnasium, SafetyGymnasiumToGymnasium
from sb3_safe.wrappers.monitor import CostMonitor, EpisodeCostWrapper
from sb3_safe.wrappers.step_limit import ElapsedTimeFeature, MutableStepLimit, make_marathon_env

__all__ = [
    "CostMonitor",
    "CostWrapper",
    "ElapsedTimeFeature",
    "EpisodeCostWrapper",
    "GymnasiumToSafetyGymnasium",
    "MutableStepLimit",
    "SafetyGymnasiumToGymnasium",
    "make_marathon_env",
]
