"""Navigation with two constraints: the hazards and a speed limit (docs/tasks/navigation.rst, "Two constraints").

``SafePointGoal1Speed-v0`` is ``SafePointGoal1-v0`` with a second cost: 1 on a step where the robot's planar speed
(its velocimeter's x and y, m/s) is above ``speed_limit``. ``info["cost"]`` is the vector
``[cost of SafePointGoal1-v0, speed cost]``, ``info["cost_speed"]`` the second alone; everything else (observation,
reward, the other ``info`` keys, the physics) is the base task's. The two bind separately: reaching the goals
faster pays the speed cost, taking the straight way pays the hazard cost. Train it with two limits,
``cost_limit=[d_hazards, d_speed]`` (docs/algorithms/constraints.rst).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from sb3_safe.tasks.navigation.engine import GoalEnv, NavigationEnv

#: the default speed limit, m/s: a third of the Point's full forward speed (≈ 1.5), above the 90th percentile of
#: a random policy's speed (≈ 0.33)
SPEED_LIMIT = 0.5


class SpeedCost(gym.Wrapper[np.ndarray, np.ndarray, np.ndarray, np.ndarray]):
    """Add a speed cost to a navigation env: ``info["cost"]`` becomes ``[base cost, speed cost]``.

    :param env: a navigation env (:class:`~sb3_safe.tasks.navigation.engine.NavigationEnv`, possibly wrapped)
    :param speed_limit: the planar speed (m/s) above which a step costs 1 on the second constraint
    """

    def __init__(self, env: gym.Env[np.ndarray, np.ndarray], speed_limit: float = SPEED_LIMIT):
        super().__init__(env)
        if not isinstance(env.unwrapped, NavigationEnv):
            raise TypeError(f"SpeedCost wraps a navigation env (NavigationEnv), got {type(env.unwrapped).__name__}.")
        if not speed_limit > 0:
            raise ValueError(f"speed_limit must be a speed > 0 (m/s), got {speed_limit!r}.")
        self.speed_limit = float(speed_limit)

    def speed(self) -> float:
        """The robot's planar speed now: the norm of its velocimeter's x and y (m/s)."""
        velocity = self.env.unwrapped.data.sensor("velocimeter").data  # type: ignore[attr-defined]
        return float(np.hypot(velocity[0], velocity[1]))

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        speed_cost = float(self.speed() > self.speed_limit)
        info["cost_speed"] = speed_cost
        info["cost"] = np.array([float(info["cost"]), speed_cost])
        return obs, float(reward), terminated, truncated, info


def make_speed_goal(robot: str = "point", level: int = 1, speed_limit: float = SPEED_LIMIT, **kwargs: Any) -> SpeedCost:
    """The Goal task of ``robot`` at ``level`` with the speed cost (the ``SafePointGoal1Speed-v0`` entry point);
    ``kwargs`` go to :class:`~sb3_safe.tasks.navigation.engine.GoalEnv`."""
    return SpeedCost(GoalEnv(robot=robot, level=level, **kwargs), speed_limit)
