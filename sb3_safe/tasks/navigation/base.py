"""What the parts of :class:`~sb3_safe.tasks.navigation.engine.NavigationEnv` share: the attributes its constructor
sets and the methods one part calls on another.

``NavigationEnv`` is built from mix-ins (observation, costs, episode state, rendering), each in its own module.
They all derive from :class:`NavigationBase`, which declares, with their types, the attributes that
``NavigationEnv.__init__`` and ``_build_world`` set and the methods that another part implements, so that each
mix-in reads as the env it is part of (and the type checker checks it so).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

from sb3_safe.tasks.navigation.layout import LayoutSampler, TaskConfig
from sb3_safe.tasks.navigation.robots import RobotSpec
from sb3_safe.tasks.navigation.world import WorldIndex


class NavigationBase(gym.Env[np.ndarray, np.ndarray]):
    """The shared state of a navigation env (set by ``NavigationEnv``) and the methods its parts call."""

    # the task, set by NavigationEnv.__init__
    config: TaskConfig
    robot: RobotSpec
    sampler: LayoutSampler
    trig: str
    obs_order: str
    button_timer: int
    width: int
    height: int
    camera_name: str | None
    camera_id: int | None
    _init_kwargs: dict[str, Any]
    # the compiled world and views of its buffers, set by NavigationEnv._build_world
    model: mujoco.MjModel
    data: mujoco.MjData
    index: WorldIndex
    _xpos: np.ndarray
    _sensordata: np.ndarray
    _qvel: np.ndarray
    _agent_pos: np.ndarray
    _agent_mat: np.ndarray
    _ctrl_low: np.ndarray
    _ctrl_high: np.ndarray
    # set by ObservationMixin._build_observation_tables: the lidar distances of the hazards (empty without any)
    _hazard_dist: np.ndarray
    # the episode's random stream (None until the first reset) and the render handles (None until rendered)
    _rng: np.random.RandomState | None
    _needs_reset: bool
    _renderer: mujoco.Renderer | None
    _viewer: Any

    def _rebuild(self, kwargs: dict[str, Any]) -> None:
        """Re-run the constructor with ``kwargs`` (NavigationEnv)."""
        raise NotImplementedError

    def _move_goal(self, xy: np.ndarray) -> None:
        """Put the goal at ``xy`` (NavigationEnv)."""
        raise NotImplementedError

    def _goal_distance(self) -> float:
        """The agent's distance to the goal (NavigationEnv)."""
        raise NotImplementedError

    def _update_offsets(self) -> np.ndarray:
        """Refresh the agent-relative offsets of the lidar bodies (ObservationMixin)."""
        raise NotImplementedError

    def _observation(self) -> np.ndarray:
        """The observation vector (ObservationMixin)."""
        raise NotImplementedError

    def _cost_sources(self) -> list[str]:
        """The task's cost sources (CostMixin)."""
        raise NotImplementedError

    def _flags_goal_button(self, button: int) -> None:
        """Mark ``button`` as the goal button in the cost tables (CostMixin)."""
        raise NotImplementedError
