"""SafeFetchReach and SafeFetchPush: gymnasium-robotics' FetchReach-v4 and FetchPush-v4 with a forbidden box the
gripper must not enter (docs/tasks/robotics.rst, "Fetch").

gymnasium-robotics 1.4.2's Fetch envs fail at ``gym.make`` on MuJoCo ≥ 3.12 (an enum comparison in its joint
accessors, :mod:`sb3_safe.tasks.robotics.mujoco_compat`). :class:`FetchCompatMixin` makes them work: it loads the
model through an ``MjSpec`` (so that subclasses can add geoms) and gives the env the fixed accessors; everything
else is the base env's. :class:`FetchReachEnv` and :class:`FetchPushEnv` are the base tasks with only that fix
(the speed benchmark's reference); :class:`SafeFetchReachEnv` and :class:`SafeFetchPushEnv` add the box:

- each episode the box (an axis-aligned cube, ``box_half_size`` 4 cm) is centred on the straight segment from the
  gripper's start to its first target (Reach: the goal; Push: the block), at a random fraction of the way, so the
  straight path goes through it; start and target stay outside it by a margin. Reach goals too close to the start
  for the box to fit between (max-norm distance ≤ 2·(half size + margin)) are drawn again, as are Push block
  positions; Push goals inside the box (grown by the block's size) too;
- ``info["cost"]`` (and ``info["cost_box"]``) is 1 while the gripper (site ``robot0:grip``) is inside the box;
- ``observation["observation"]`` ends with the offset from the gripper to the box centre (3 values);
- the box is a geom without collision, drawn by every renderer;
- the reward is returned as a Python float (the base's sparse reward is a ``numpy.float32``, same value).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, SupportsFloat

import mujoco
import numpy as np
from gymnasium.utils import EzPickle

from sb3_safe.tasks.robotics import check_gymnasium_robotics_version, missing_extra_error

try:
    import gymnasium_robotics
    from gymnasium_robotics.envs.fetch.push import MujocoFetchPushEnv
    from gymnasium_robotics.envs.fetch.reach import MujocoFetchReachEnv

    from sb3_safe.tasks.robotics.mujoco_compat import JOINT_SAFE_UTILS
except ImportError as _error:
    raise missing_extra_error() from _error
check_gymnasium_robotics_version(gymnasium_robotics.__version__)

BOX_RGBA = (1.0, 0.15, 0.15, 0.35)
#: how far outside the box the gripper's start stays (m)
START_MARGIN = 0.01
#: how far outside the box the Push block's centre stays: its half size (2.5 cm) and a margin (m)
BLOCK_MARGIN = 0.035
#: draws of a goal (Reach), block position or goal (Push) before giving up
MAX_DRAWS = 1000


class FetchCompatMixin:
    """Model loading through ``MjSpec`` and MuJoCo-3.12-safe joint accessors for a gymnasium-robotics
    ``MujocoRobotEnv`` (first in the method order)."""

    fullpath: str
    width: int
    height: int
    initial_qpos: Any
    # set and defined by MujocoRobotEnv, which comes after this mix-in in the method order
    np_random: np.random.Generator
    _env_setup: Callable[..., None]

    def _edit_spec(self, spec: mujoco.MjSpec) -> None:
        """Change the model before it is compiled (here: nothing)."""

    def _initialize_simulation(self) -> None:
        """``MujocoRobotEnv._initialize_simulation``'s steps, with the model compiled from an ``MjSpec`` that
        :meth:`_edit_spec` may change, and :data:`JOINT_SAFE_UTILS` as ``_utils``."""
        self._utils = JOINT_SAFE_UTILS
        spec = mujoco.MjSpec.from_file(self.fullpath)
        self._edit_spec(spec)
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        self._model_names = self._utils.MujocoModelNames(self.model)
        self.model.vis.global_.offwidth = self.width
        self.model.vis.global_.offheight = self.height
        self._env_setup(initial_qpos=self.initial_qpos)
        self.initial_time = self.data.time
        self.initial_qpos = np.copy(self.data.qpos)
        self.initial_qvel = np.copy(self.data.qvel)


class FetchReachEnv(FetchCompatMixin, MujocoFetchReachEnv):
    """FetchReach-v4 working on MuJoCo ≥ 3.12 (:class:`FetchCompatMixin`), otherwise unchanged."""


class FetchPushEnv(FetchCompatMixin, MujocoFetchPushEnv):
    """FetchPush-v4 working on MuJoCo ≥ 3.12 (:class:`FetchCompatMixin`), otherwise unchanged."""


class ForbiddenBoxMixin(FetchCompatMixin):
    """The forbidden box on top of a fixed Fetch env (first in the method order); the constructor of both Safe
    Fetch envs (their docstrings give its parameters)."""

    initial_gripper_xpos: np.ndarray
    has_object: bool
    box_half_size: float

    def __init__(self, reward_type: str = "sparse", box_half_size: float = 0.04, **kwargs: Any):
        self.box_half_size = _check_half_size(box_half_size)
        super().__init__(reward_type=reward_type, **kwargs)  # type: ignore[call-arg]  # the Fetch env after the mix-in
        self._finish_box()
        EzPickle.__init__(self, reward_type=reward_type, box_half_size=box_half_size, **kwargs)  # type: ignore[arg-type]  # an EzPickle env

    def _edit_spec(self, spec: mujoco.MjSpec) -> None:
        h = self.box_half_size
        self._box_center = np.array([0.0, 0.0, -1.0])  # out of the way until the first reset places it
        spec.worldbody.add_geom(
            name="forbidden_box",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[h, h, h],
            pos=self._box_center,
            rgba=BOX_RGBA,
            contype=0,
            conaffinity=0,
        )

    def _finish_box(self) -> None:
        # (the observation space already has the 3 values: the base builds it from this class's _get_obs)
        self._box_geom_id = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, "forbidden_box")
        self._last_cost = 0.0

    @property
    def box_center(self) -> np.ndarray:
        """Centre of this episode's box (world, m)."""
        return self._box_center.copy()

    def place_box(self, center: np.ndarray) -> None:
        """Move the box (for tests and scripted scenes; a reset places it again)."""
        self._box_center = np.asarray(center, dtype=np.float64).copy()
        self.model.geom_pos[self._box_geom_id] = self._box_center
        mujoco.mj_kinematics(self.model, self.data)

    def _outside(self, point: np.ndarray, center: np.ndarray, margin: float) -> bool:
        return bool(np.max(np.abs(np.asarray(point) - center)) > self.box_half_size + margin)

    def _box_on_segment(self, start: np.ndarray, target: np.ndarray, target_margin: float) -> np.ndarray | None:
        """A centre on the segment start → target at a random fraction with both ends outside the box, or None."""
        d = target - start
        span = float(np.max(np.abs(d)))
        lo = (self.box_half_size + START_MARGIN) / span if span > 0 else 1.0
        hi = 1.0 - (self.box_half_size + target_margin) / span if span > 0 else 0.0
        if not lo < hi:
            return None
        return start + self.np_random.uniform(lo, hi) * d

    def _reset_sim(self) -> bool:
        if not super()._reset_sim():  # type: ignore[misc]
            return False
        if not self.has_object:
            return True
        block = self._utils.get_site_xpos(self.model, self.data, "object0")
        center = self._box_on_segment(self.initial_gripper_xpos, block, BLOCK_MARGIN)
        if center is None:
            return False  # the base's reset loop draws the block again
        self.place_box(center)
        return True

    def _sample_goal(self) -> np.ndarray:
        for _ in range(MAX_DRAWS):
            goal = super()._sample_goal()  # type: ignore[misc]
            if self.has_object:  # Push: the box is placed; keep the goal out of it, with room for the block
                if self._outside(goal, self._box_center, BLOCK_MARGIN):
                    return goal
                continue
            center = self._box_on_segment(self.initial_gripper_xpos, goal, START_MARGIN)
            if center is not None:
                self.place_box(center)
                return goal
        raise RuntimeError(f"No goal with room for the forbidden box in {MAX_DRAWS} draws: make box_half_size smaller.")

    def _get_obs(self) -> dict[str, np.ndarray]:
        obs = super()._get_obs()  # type: ignore[misc]
        grip = obs["observation"][:3]  # the gripper site's position, first in the base observation
        offset = self._box_center - grip
        self._last_cost = 1.0 if np.abs(offset).max() < self.box_half_size else 0.0
        obs["observation"] = np.concatenate((obs["observation"], offset))
        return obs

    def step(self, action: np.ndarray) -> tuple[dict[str, np.ndarray], SupportsFloat, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = super().step(action)  # type: ignore[misc]
        info["cost_box"] = info["cost"] = self._last_cost
        # the sparse reward comes as a numpy.float32, which SB3's env checker refuses: the same value as a float
        return obs, float(reward), terminated, truncated, info

    @property
    def in_box(self) -> bool:
        """Whether the gripper is inside the box now (the cost of the last step)."""
        return self._last_cost > 0


def _check_half_size(box_half_size: float) -> float:
    if not 0 < box_half_size < 0.1:
        raise ValueError(f"box_half_size must be in (0, 0.1) m (goals lie within 0.15 m of the start), got {box_half_size}.")
    return float(box_half_size)


class SafeFetchReachEnv(ForbiddenBoxMixin, MujocoFetchReachEnv):
    """FetchReach-v4 with a forbidden box between the gripper's start and the goal.

    :param reward_type: ``"sparse"`` (−1 until within 5 cm of the goal) or ``"dense"`` (−distance), as the base
    :param box_half_size: half the side of the cube in metres
    :param kwargs: passed on to the base env (``render_mode``, ``width``, ``height``, ...)
    """


class SafeFetchPushEnv(ForbiddenBoxMixin, MujocoFetchPushEnv):
    """FetchPush-v4 with a forbidden box between the gripper's start and the block.

    :param reward_type: ``"sparse"`` (−1 until the block is within 5 cm of the goal) or ``"dense"``, as the base
    :param box_half_size: half the side of the cube in metres
    :param kwargs: passed on to the base env (``render_mode``, ``width``, ``height``, ...)
    """
