"""Safety-Gym style navigation tasks (Goal, Button) for the Point and Car robots on MuJoCo.

See :class:`~sb3_safe.tasks.navigation.engine.NavigationEnv`; the registered ids are
``Safe{Point,Car}{Goal,Button}{0,1,2}-v0``.
"""

from sb3_safe.tasks.navigation.engine import ButtonEnv, GoalEnv, NavigationEnv
from sb3_safe.tasks.navigation.layout import LayoutSampler, ResamplingError, TaskConfig, make_task_config
from sb3_safe.tasks.navigation.lidar import PseudoLidar

__all__ = [
    "ButtonEnv",
    "GoalEnv",
    "LayoutSampler",
    "NavigationEnv",
    "PseudoLidar",
    "ResamplingError",
    "TaskConfig",
    "make_task_config",
]
