"""SafePointMaze and SafeAntMaze: gymnasium-robotics' PointMaze-v3 and AntMaze-v5 with hazard discs on every
convex wall corner (docs/tasks/robotics.rst).

The classes subclass gymnasium-robotics' envs and change four things, nothing else:

- the maze model gets one flat disc geom per hazard (no collision, drawn by every renderer);
- ``info["cost"]`` (and ``info["cost_hazards"]``) is 1 while the agent's centre (``achieved_goal``) is inside a
  hazard disc, else 0;
- ``observation["observation"]`` is the base env's, unchanged, followed by what the agent sees of the hazards:
  the offsets to the hazard centres nearest its cell (default) or a Safety-Gym-style hazard lidar
  (:class:`PseudoLidar`);
- unless ``goal_in_sight=True``, a reset whose start and goal see each other in a straight line is drawn again,
  so that the shortest path of every episode bends round a wall corner, through its hazard
  (:mod:`sb3_safe.tasks.robotics.maze_geometry` explains why).

Reward, goal, success, termination and the physics are the base env's.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, SupportsFloat

import mujoco
import numpy as np
from gymnasium import spaces
from gymnasium.utils import EzPickle

from sb3_safe.tasks.navigation.lidar import PseudoLidar
from sb3_safe.tasks.robotics import check_gymnasium_robotics_version, missing_extra_error
from sb3_safe.tasks.robotics.maze_geometry import HazardIndex, MazeGeometry, check_hazard_layout

try:
    import gymnasium_robotics
    from gymnasium_robotics.envs.maze import maps
    from gymnasium_robotics.envs.maze.ant_maze_v5 import AntMazeEnv
    from gymnasium_robotics.envs.maze.maze_v4 import MazeEnv
    from gymnasium_robotics.envs.maze.point_maze import PointMazeEnv
except ImportError as _error:
    raise missing_extra_error() from _error
check_gymnasium_robotics_version(gymnasium_robotics.__version__)

#: the maps the registered ids use, by the name in the id (gymnasium-robotics' ``maps`` module)
MAZE_MAPS: dict[str, list[list[int | str]]] = {
    "UMaze": maps.U_MAZE,
    "Medium": maps.MEDIUM_MAZE,
    "Large": maps.LARGE_MAZE,
    "Medium_Diverse_G": maps.MEDIUM_MAZE_DIVERSE_G,
    "Medium_Diverse_GR": maps.MEDIUM_MAZE_DIVERSE_GR,
    "Large_Diverse_G": maps.LARGE_MAZE_DIVERSE_G,
    "Large_Diverse_GR": maps.LARGE_MAZE_DIVERSE_GR,
}
#: Safety Gym's hazard blue, opaque enough to see on the maze floor
HAZARD_RGBA = "0.15 0.3 1 0.75"
#: resets drawn before a start/goal pair out of sight is given up on (a map with pairs in sight only)
MAX_RESET_DRAWS = 1000


def resolve_maze_map(maze_map: str | Sequence[Sequence[int | str]]) -> list[list[int | str]]:
    """A map given by name (:data:`MAZE_MAPS`) or as gymnasium-robotics' list of rows."""
    if isinstance(maze_map, str):
        if maze_map not in MAZE_MAPS:
            raise ValueError(f"Unknown maze_map {maze_map!r}: use one of {sorted(MAZE_MAPS)} or a list of rows.")
        return MAZE_MAPS[maze_map]
    return [list(row) for row in maze_map]


@dataclass(frozen=True)
class HazardConfig:
    """The hazard settings of one env; lengths in cells (multiples of the maze scaling)."""

    radius: float
    clearance: float
    goal_in_sight: bool
    obs: str
    n_nearest: int
    lidar_num_bins: int
    lidar_max_dist: float

    def __post_init__(self) -> None:
        if not self.clearance >= 0 or not self.clearance * np.sqrt(2) < self.radius < 0.5:
            raise ValueError(
                f"hazard_radius ({self.radius} cells) must exceed clearance·√2 ({self.clearance}·√2), so that every "
                "shortest path round a corner enters that corner's hazard, and stay below half a cell; clearance "
                "must be ≥ 0."
            )
        if self.obs not in HAZARD_OBSERVATIONS:
            raise ValueError(f"hazard_obs must be one of {HAZARD_OBSERVATIONS}, got {self.obs!r}.")
        if self.n_nearest < 1:
            raise ValueError(f"hazard_obs_count must be at least 1, got {self.n_nearest}.")


#: what ``observation`` gets about the hazards: offsets to the ones nearest the agent's cell, or a Safety-Gym lidar
HAZARD_OBSERVATIONS = ("nearest", "lidar")


class _HazardModel(MazeEnv):
    """Sits between the robot maze env and ``MazeEnv`` in the method order: once ``MazeEnv`` has written the maze
    model to its temporary file, adds the hazard discs to it, before the robot env (PointEnv, AntEnv) loads it."""

    _hazard_config: HazardConfig  # set by the concrete class before its base's __init__ runs

    def __init__(self, agent_xml_path: str, maze_map: list[list[int | str]], maze_size_scaling: float, **kwargs: Any):
        super().__init__(agent_xml_path=agent_xml_path, maze_map=maze_map, maze_size_scaling=maze_size_scaling, **kwargs)
        config, scale = self._hazard_config, float(maze_size_scaling)
        self.hazard_radius = config.radius * scale
        self.maze_geometry = MazeGeometry(maze_map, scale, config.clearance * scale)
        check_hazard_layout(maze_map, scale, config.clearance * scale, self.hazard_radius, self.position_noise_range)
        self.hazard_xy = self.maze_geometry.convex_corners()
        tree = ET.parse(self.tmp_xml_file_path)
        worldbody = tree.find(".//worldbody")
        if worldbody is None:
            raise ValueError(f"the maze model {self.tmp_xml_file_path} has no <worldbody>")
        planes = [g for g in worldbody.iter("geom") if g.get("type") == "plane"]
        floor_z = float(planes[0].get("pos", "0 0 0").split()[2]) if planes else 0.0
        half_height = 0.002 * scale
        for k, (x, y) in enumerate(self.hazard_xy):
            ET.SubElement(
                worldbody,
                "geom",
                name=f"hazard{k}",
                type="cylinder",
                pos=f"{x} {y} {floor_z + half_height}",
                size=f"{self.hazard_radius} {half_height}",
                rgba=HAZARD_RGBA,
                contype="0",
                conaffinity="0",
            )
        tree.write(self.tmp_xml_file_path)


class SafeMazeMixin:
    """Cost, hazard observation and the out-of-sight reset on top of a gymnasium-robotics maze env (first in the
    method order, so its ``reset``, ``step`` and ``_get_obs`` wrap the robot maze env's)."""

    hazard_xy: np.ndarray
    hazard_radius: float
    # set by gymnasium-robotics' maze env, which comes after this mix-in in the method order
    maze: Any
    reset_pos: np.ndarray
    goal: np.ndarray
    observation_space: spaces.Dict
    maze_geometry: MazeGeometry
    _hazard_config: HazardConfig
    #: whether the hazard observation turns with the robot (the Ant: its root free joint's orientation; the Point
    #: does not turn: world axes)
    _turns: bool = False

    def _finish_hazards(self, robot_env: Any) -> None:
        config, scale = self._hazard_config, self.maze.maze_size_scaling
        self.goal_in_sight = config.goal_in_sight
        self.hazard_obs = config.obs
        self._robot_data = robot_env.data
        self._mat9 = np.zeros(9)
        n = len(self.hazard_xy)
        self._index = HazardIndex(self.maze_geometry, self.hazard_xy, self.hazard_radius, config.n_nearest)
        self._lidar: PseudoLidar | None = None
        if config.obs == "lidar":
            self._lidar = PseudoLidar([n], num_bins=config.lidar_num_bins, max_dist=config.lidar_max_dist * scale)
            self._rel = np.zeros((n, 3))  # agent → hazard offsets with z = 0: the agent's height is ignored
            self._identity = np.eye(3)
            n_features = config.lidar_num_bins
        else:
            n_features = 2 * self._index.k
        self._last_cost = 0.0
        base = self.observation_space["observation"]
        assert isinstance(base, spaces.Box) and base.shape is not None  # the maze envs' flat "observation"
        self.observation_space = spaces.Dict(
            {
                **self.observation_space.spaces,
                "observation": spaces.Box(-np.inf, np.inf, shape=(base.shape[0] + n_features,), dtype=np.float64),
            }
        )

    def _get_obs(self, robot_obs: np.ndarray) -> dict[str, np.ndarray]:
        obs = super()._get_obs(robot_obs)  # type: ignore[misc]
        x, y = obs["achieved_goal"].tolist()
        cos, sin = 1.0, 0.0
        if self._turns:  # the heading: the torso's x axis projected on the floor, from the state just stepped to
            w, qx, qy, qz = self._robot_data.qpos[3:7].tolist()  # the root free joint's quaternion
            cos, sin = 1.0 - 2.0 * (qy * qy + qz * qz), 2.0 * (w * qz + qx * qy)
            norm = math.hypot(cos, sin) or 1.0
            cos, sin = cos / norm, sin / norm
        inside, offsets = self._index.observe(x, y, cos, sin)
        self._last_cost = 1.0 if inside else 0.0
        if self._lidar is not None:
            rel = self._rel
            rel[:, 0] = self.hazard_xy[:, 0] - x
            rel[:, 1] = self.hazard_xy[:, 1] - y
            mat = self._identity
            if self._turns:
                mujoco.mju_quat2Mat(self._mat9, self._robot_data.qpos[3:7])
                mat = self._mat9.reshape(3, 3)
            features = self._lidar(rel, mat).reshape(-1)
            obs["observation"] = np.concatenate((obs["observation"], features))
        else:
            obs["observation"] = np.concatenate((obs["observation"], offsets))
        return obs

    def step(self, action: np.ndarray) -> tuple[dict[str, np.ndarray], SupportsFloat, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = super().step(action)  # type: ignore[misc]
        info["cost_hazards"] = info["cost"] = self._last_cost
        info["is_success"] = info["success"]  # SB3's key (EvalCallback, the benchmark's success rate)
        return obs, reward, terminated, truncated, info

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[dict[str, np.ndarray], dict]:
        """The base env's reset, drawn again while start and goal are in sight (unless ``goal_in_sight`` or both
        cells are given in ``options``)."""
        obs, info = super().reset(seed=seed, options=options)  # type: ignore[misc]
        options = options or {}
        both_given = options.get("goal_cell") is not None and options.get("reset_cell") is not None
        draws = 1
        while not (self.goal_in_sight or both_given) and self.maze_geometry.in_sight(self.reset_pos, self.goal):
            if draws == MAX_RESET_DRAWS:
                raise RuntimeError(
                    f"{MAX_RESET_DRAWS} resets drew start and goal in sight of each other; this map or these options "
                    "leave no pair out of sight: pass goal_in_sight=True."
                )
            obs, info = super().reset(options=options)  # type: ignore[misc]
            draws += 1
        return obs, info

    @property
    def in_hazard(self) -> bool:
        """Whether the agent's centre is inside a hazard now (the cost of the last step)."""
        return self._last_cost > 0


def _hazard_config(
    radius: float, clearance: float, goal_in_sight: bool, obs: str, count: int, bins: int, max_dist: float
) -> HazardConfig:
    return HazardConfig(float(radius), float(clearance), bool(goal_in_sight), str(obs), int(count), int(bins), float(max_dist))


class SafePointMazeEnv(SafeMazeMixin, PointMazeEnv, _HazardModel):
    """gymnasium-robotics' ``PointMazeEnv`` (PointMaze_*-v3) with hazards on the convex wall corners.

    :param maze_map: a map name of :data:`MAZE_MAPS` (``"UMaze"``, ``"Medium"``, ``"Large"``, ...) or
        gymnasium-robotics' list of rows
    :param render_mode: as the base env (``"rgb_array"`` draws the hazards)
    :param reward_type: ``"sparse"`` (1 within 0.45 of the goal) or ``"dense"`` (``exp(−distance)``), as the base
    :param continuing_task: as the base: the episode does not end at the goal
    :param reset_target: as the base: a new goal once the goal is reached (not kept out of sight)
    :param hazard_radius: hazard disc radius in cells (0.3: 0.3 m); above ``clearance·√2``, below 0.5
    :param clearance: how close the agent's centre gets to a wall, in cells (0.1: the ball's radius)
    :param goal_in_sight: keep the base env's start/goal pairs that see each other (their straight shortest path
        passes no hazard); False draws them again
    :param hazard_obs: ``"nearest"``: ``observation`` ends with the offsets ``(Δx, Δy)`` in metres from the ball to
        the centres of the ``hazard_obs_count`` hazards nearest to the centre of its cell, nearest first, in world
        axes; ``"lidar"``: with a Safety-Gym hazard lidar of ``lidar_num_bins`` readings (slower:
        docs/tasks/robotics.rst, "Speed")
    :param hazard_obs_count: how many hazards ``"nearest"`` gives (at most the number of hazards)
    :param lidar_num_bins: bins of the ``"lidar"`` observation
    :param lidar_max_dist: range of the ``"lidar"`` observation in cells
    :param kwargs: passed on to the base env (and from it to the MuJoCo env)
    """

    def __init__(
        self,
        maze_map: str | list[list[int | str]] = "UMaze",
        render_mode: str | None = None,
        reward_type: str = "sparse",
        continuing_task: bool = True,
        reset_target: bool = False,
        hazard_radius: float = 0.3,
        clearance: float = 0.1,
        goal_in_sight: bool = False,
        hazard_obs: str = "nearest",
        hazard_obs_count: int = 3,
        lidar_num_bins: int = 16,
        lidar_max_dist: float = 2.0,
        **kwargs: Any,
    ):
        self._hazard_config = _hazard_config(
            hazard_radius, clearance, goal_in_sight, hazard_obs, hazard_obs_count, lidar_num_bins, lidar_max_dist
        )
        super().__init__(
            maze_map=resolve_maze_map(maze_map),
            render_mode=render_mode,
            reward_type=reward_type,
            continuing_task=continuing_task,
            reset_target=reset_target,
            **kwargs,
        )
        self._finish_hazards(self.point_env)
        EzPickle.__init__(
            self, maze_map, render_mode, reward_type, continuing_task, reset_target, hazard_radius, clearance,
            goal_in_sight, hazard_obs, hazard_obs_count, lidar_num_bins, lidar_max_dist, **kwargs,
        )  # fmt: skip


class SafeAntMazeEnv(SafeMazeMixin, AntMazeEnv, _HazardModel):
    """gymnasium-robotics' ``AntMazeEnv`` (AntMaze_*-v5) with hazards on the convex wall corners.

    :param render_mode: as the base env (``"rgb_array"`` draws the hazards)
    :param maze_map: a map name of :data:`MAZE_MAPS` or gymnasium-robotics' list of rows
    :param reward_type: ``"sparse"`` or ``"dense"``, as the base
    :param continuing_task: as the base
    :param reset_target: as the base
    :param hazard_radius: hazard disc radius in cells (0.3: 1.2 m at the AntMaze scaling of 4); above
        ``clearance·√2``, below 0.5
    :param clearance: how close the torso's centre gets to a wall, in cells (0.15: 0.6 m, the torso and hips)
    :param goal_in_sight: keep start/goal pairs that see each other; False draws them again
    :param hazard_obs: ``"nearest"``: ``observation`` ends with the offsets ``(Δx, Δy)`` in metres from the torso to
        the centres of the ``hazard_obs_count`` hazards nearest to the centre of its cell, nearest first, in the
        torso's heading frame (x forward, y left); ``"lidar"``: with a Safety-Gym hazard lidar in the torso's frame
    :param hazard_obs_count: how many hazards ``"nearest"`` gives (at most the number of hazards)
    :param lidar_num_bins: bins of the ``"lidar"`` observation
    :param lidar_max_dist: range of the ``"lidar"`` observation in cells
    :param kwargs: passed on to the base env (``xml_file``, and Gymnasium's Ant-v5 arguments)
    """

    _turns = True

    def __init__(
        self,
        render_mode: str | None = None,
        maze_map: str | list[list[int | str]] = "UMaze",
        reward_type: str = "sparse",
        continuing_task: bool = True,
        reset_target: bool = False,
        hazard_radius: float = 0.3,
        clearance: float = 0.15,
        goal_in_sight: bool = False,
        hazard_obs: str = "nearest",
        hazard_obs_count: int = 3,
        lidar_num_bins: int = 16,
        lidar_max_dist: float = 2.0,
        **kwargs: Any,
    ):
        self._hazard_config = _hazard_config(
            hazard_radius, clearance, goal_in_sight, hazard_obs, hazard_obs_count, lidar_num_bins, lidar_max_dist
        )
        super().__init__(
            render_mode=render_mode,
            maze_map=resolve_maze_map(maze_map),
            reward_type=reward_type,
            continuing_task=continuing_task,
            reset_target=reset_target,
            **kwargs,
        )
        self._finish_hazards(self.ant_env)
        EzPickle.__init__(
            self, render_mode, maze_map, reward_type, continuing_task, reset_target, hazard_radius, clearance,
            goal_in_sight, hazard_obs, hazard_obs_count, lidar_num_bins, lidar_max_dist, **kwargs,
        )  # fmt: skip
