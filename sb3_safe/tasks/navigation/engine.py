"""Goal and Button navigation tasks for the Point and Car robots on MuJoCo.

One :class:`NavigationEnv` class implements both tasks at levels 0, 1 and 2; :class:`GoalEnv` and
:class:`ButtonEnv` fix the task. The env is a plain gymnasium env: the per-step cost is
``info["cost"]`` (0 or 1) with one ``info["cost_<source>"]`` indicator per cost source. The task
family (observation, reward, cost, layouts, robots) is described in docs/tasks/navigation.rst.

Faithfulness: layouts, yaws and goals follow Safety-Gymnasium 1.0.0's random-number call order
on a ``numpy.random.RandomState`` (see :mod:`.layout`), the robots are rebuilt from the reference
numbers (:mod:`.robots`), and the step runs in the reference order: control, ``binomial(10, 1)``
sub-steps (moving the gremlin mocaps before each), ``mj_forward``, reward, cost, button timer,
goal handling, observation. Where MuJoCo 3 computes differently from the reference's MuJoCo 2.3
(weld regularisation, quaternion normalisation, warm starts of forward passes) the world and the
reset compensate, so that trajectories agree step for step (docs/tasks/navigation.rst,
"Step-for-step agreement with Safety-Gymnasium").

Speed: the world is compiled once per env; a reset writes the new layout into the compiled model
(:func:`.world.apply_layout`, checked to equal a fresh compile), and ``step`` works on numpy views
of the MuJoCo buffers taken once, with all per-object work (lidar, hazard distances, contact
classification) done in a handful of vectorised numpy calls. The sensors, outputs only, are switched
off during the sub-steps and computed once by the final ``mj_forward``.

The env's parts live in mixins: :mod:`.observation` (layout, sensors, lidars), :mod:`.costs`
(contacts and cost indicators), :mod:`.state` (pickling, scripted placement) and :mod:`.render`.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

from sb3_safe.tasks.navigation.costs import CostMixin
from sb3_safe.tasks.navigation.layout import LayoutSampler, ResamplingError, TaskConfig, make_task_config
from sb3_safe.tasks.navigation.observation import ObservationMixin
from sb3_safe.tasks.navigation.render import RenderMixin
from sb3_safe.tasks.navigation.robots import RobotSpec, get_robot
from sb3_safe.tasks.navigation.state import EpisodeStateMixin
from sb3_safe.tasks.navigation.world import (
    GREMLIN_SIZE,
    GREMLIN_TRAVEL,
    TRIG_MODES,
    WorldIndex,
    apply_layout,
    build_mjcf,
)

OBS_ORDERS = ("safety_gymnasium", "safety_gym")
FRAME_SKIP = 10
BUTTON_RESAMPLING_DELAY = 10
REWARD_CLIP = 10.0
REWARD_EXCEPTION = -10.0
# Safety-Gymnasium's first reset runs mj_forward four times on the new world (build, goal, cost,
# observation), and on MuJoCo 2.3 every mj_forward stores its acceleration as the next warm start.
RESET_FORWARDS = 4


class NavigationEnv(ObservationMixin, CostMixin, EpisodeStateMixin, RenderMixin, gym.Env):
    """Safety-Gym style navigation: reach goals (or press goal buttons) while avoiding hazards.

    Observation (float64): robot sensors (accelerometer, velocimeter, gyro, magnetometer; the
    Car adds ``ballangvel_rear`` and the rear ball joint's rotation matrix), then one 16-bin
    pseudo-lidar per object group (Goal: goal, hazards, vases; Button: buttons, goal, hazards,
    gremlins). ``obs_order="safety_gym"`` uses the original Safety Gym order instead (dict
    keys sorted alphabetically). :attr:`obs_slices` names the index range of every component.

    Reward: ``(d_prev − d_now) + 1·[goal reached]``, clipped to ±10 (d = planar distance from the
    robot to the goal). Cost: ``info["cost"] = 1`` if any cost source is active this step, with
    ``info["cost_hazards"]`` (robot inside a hazard disc), ``info["cost_gremlins"]`` (touching a
    gremlin), ``info["cost_buttons"]`` (touching a wrong button while the button timer is 0) and,
    at level 2 of Goal, ``info["cost_vases_contact"]`` / ``info["cost_vases_velocity"]``.

    The episode never terminates (except if a goal cannot be resampled, which does not happen in
    practice); it is truncated after ``num_steps`` steps (and by gymnasium's ``TimeLimit`` for the
    registered ids). A reset without a seed continues the previous random stream, as the reference.
    If MuJoCo flags the simulation as unstable, the step returns reward −10, ``info["cost_exception"]
    = 1`` and ``truncated=True`` (the reference's handling); reset before stepping again.

    For tests and scripted scenarios, :meth:`set_robot_pose` and :meth:`move_object` place the robot
    and static objects by hand. The env can be pickled and deep-copied (the MuJoCo model is rebuilt
    and the episode state restored).

    :param task: ``"goal"`` or ``"button"``.
    :param robot: ``"point"`` or ``"car"``.
    :param level: 0 (no cost sources), 1 (the P2BPO tasks) or 2.
    :param obs_order: ``"safety_gymnasium"`` (default) or ``"safety_gym"``.
    :param num_steps: internal episode length; ``None`` disables the internal truncation (e.g.
        to run with ``gym.make(id, max_episode_steps=-1)`` under a custom step limit).
    :param render_mode: ``None``, ``"rgb_array"``, ``"depth_array"`` or ``"human"``.
    :param width: render width in pixels.
    :param height: render height in pixels.
    :param camera_name: camera to render from: ``"fixedfar"`` (default), ``"fixednear"``,
        ``"topdown"`` or ``"track"`` (follows the robot).
    :param camera_id: camera id instead of a name (``-1`` is MuJoCo's free camera).
    :param debug: check at every reset that the world starts cost-free (assertion).
    :param trig: how the layout's yaw quaternions are rounded: ``"svml"`` (default) as Safety-Gymnasium
        1.0.0 with NumPy 1.23 on a CPU with AVX-512, ``"libm"`` as on other CPUs or with NumPy 2. It
        only decides, at the last bit, whether bodies resting exactly on the floor touch it in the
        first physics step (docs/tasks/navigation.rst, "Floating-point details").
    """

    # typed as gymnasium.Env types it (an instance attribute with a class default), not ClassVar
    metadata: dict[str, Any] = {"render_modes": ["human", "rgb_array", "depth_array"], "render_fps": 50}  # noqa: RUF012

    def __init__(
        self,
        task: str = "goal",
        robot: str = "point",
        level: int = 1,
        obs_order: str = "safety_gymnasium",
        num_steps: int | None = 1000,
        render_mode: str | None = None,
        width: int = 256,
        height: int = 256,
        camera_name: str | None = None,
        camera_id: int | None = None,
        debug: bool = False,
        trig: str = "svml",
    ) -> None:
        super().__init__()
        self._init_kwargs = dict(
            task=task,
            robot=robot,
            level=level,
            obs_order=obs_order,
            num_steps=num_steps,
            render_mode=render_mode,
            width=width,
            height=height,
            camera_name=camera_name,
            camera_id=camera_id,
            debug=debug,
            trig=trig,
        )
        self.config: TaskConfig = make_task_config(task, level)
        self.robot: RobotSpec = get_robot(robot)
        if obs_order not in OBS_ORDERS:
            raise ValueError(f"Unknown obs_order {obs_order!r}: choose one of {', '.join(OBS_ORDERS)}.")
        if num_steps is not None and (not isinstance(num_steps, (int, np.integer)) or num_steps < 1):
            raise ValueError(f"num_steps must be a positive int or None, got {num_steps!r}.")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"Unknown render_mode {render_mode!r}: choose one of {self.metadata['render_modes']} or None.")
        if camera_name is not None and camera_id is not None:
            raise ValueError("Give camera_name or camera_id, not both.")
        if trig not in TRIG_MODES:
            raise ValueError(f"Unknown trig {trig!r}: choose one of {', '.join(TRIG_MODES)}.")
        self.trig = trig
        self.obs_order = obs_order
        self.num_steps = None if num_steps is None else int(num_steps)
        self.render_mode = render_mode
        self.width, self.height = int(width), int(height)
        self.camera_name = camera_name
        self.camera_id = camera_id
        self.debug = bool(debug)
        self.dt = self.robot.timestep * FRAME_SKIP
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.dt)}

        self.sampler = LayoutSampler(self.config, self.robot.keepout)
        self._build_world()
        self._build_spaces()

        self._rng = None
        self.seed_used: int | None = None
        self.layout = np.zeros((len(self.sampler.keys), 2))
        self.yaws = np.zeros(self.sampler.n_yaws)
        self.reset_layout = self.layout.copy()
        self._steps = 0
        self._needs_reset = True
        self._last_dist_goal = 0.0
        self.goal_button = -1
        self.button_timer = 0
        self._renderer = None
        self._viewer = None

    def _rebuild(self, kwargs: dict[str, Any]) -> None:
        """Re-run the constructor (used when unpickling; the subclasses' task argument is in ``kwargs``)."""
        NavigationEnv.__init__(self, **kwargs)

    # ------------------------------------------------------------------ construction
    def _build_world(self) -> None:
        """Compile the world once (from a placeholder layout) and take views of its buffers."""
        rng = np.random.RandomState(12345)
        layout = self.sampler.sample_layout(rng)
        yaws = self.sampler.sample_yaws(rng)
        self.xml = build_mjcf(self.robot, self.config, layout, yaws, self.trig)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        self.index = WorldIndex(self.model, self.robot, self.config)
        m, d = self.model, self.data
        self._xpos = d.xpos
        self._xmat = d.xmat
        self._sensordata = d.sensordata
        self._ctrl = d.ctrl
        self._qvel = d.qvel
        self._qacc = d.qacc
        self._qacc_warmstart = d.qacc_warmstart
        self._mocap_pos = d.mocap_pos
        self._warning_number = d.warning.number
        self._ctrl_low = m.actuator_ctrlrange[:, 0].copy()
        self._ctrl_high = m.actuator_ctrlrange[:, 1].copy()
        self._has_mocaps = m.nmocap > 0
        self._agent_pos = self._xpos[self.index.agent_body]
        self._agent_mat = self._xmat[self.index.agent_body].reshape(3, 3)  # a view: always current
        # MuJoCo counts unstable states (NaN/huge qpos, qvel, qacc) in these warnings and resets the data.
        self._bad_warnings = tuple(
            int(w)
            for w in (mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL, mujoco.mjtWarning.mjWARN_BADQACC)
        )
        self._flags = int(m.opt.disableflags)
        self._flags_no_sensor = self._flags | int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
        self._is_goal_task = self.config.task == "goal"
        self._act_shape = (m.nu,)

        self._build_observation_tables()
        self._build_cost_tables()

    # ------------------------------------------------------------------ reset
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Sample a new layout (seeded if ``seed`` is given) and return the first observation.

        ``seed`` creates a fresh ``RandomState(seed)``; without one the previous stream goes on
        (a first reset without a seed draws a seed from gymnasium's ``np_random``).
        """
        super().reset(seed=seed)
        if seed is not None:
            self._rng = np.random.RandomState(seed)
            self.seed_used = int(seed)
        elif self._rng is None:
            self.seed_used = int(self.np_random.integers(2**32))
            self._rng = np.random.RandomState(self.seed_used)
        rng = self._rng
        self.layout = self.sampler.sample_layout(rng)
        self.yaws = self.sampler.sample_yaws(rng)
        apply_layout(self.model, self.data, self.index, self.config, self.robot, self.layout, self.yaws, self.trig)
        # MuJoCo 2.3's mj_forward (unlike MuJoCo 3's) leaves its acceleration in qacc_warmstart, and the
        # reference's reset calls it four times: the Car's contact solution at rest depends on that chain.
        m, d = self.model, self.data
        mujoco.mj_forward(m, d)
        self._qacc_warmstart[:] = self._qacc
        self.reset_layout = self.layout.copy()
        self._flags_goal_button(-1)
        if self.config.task == "goal":
            self._new_goal_position()
        else:
            self._new_goal_button()
        for _ in range(RESET_FORWARDS - 1):
            mujoco.mj_forward(m, d)
            self._qacc_warmstart[:] = self._qacc
        self.button_timer = 0
        self._steps = 0
        self._needs_reset = False
        self._last_dist_goal = self._goal_distance()
        self._update_offsets()
        if self.debug:
            costs = self._costs(self._contact_counts())
            assert costs["cost"] == 0.0, f"The world starts with cost: {costs} (layout {self.layout})"
        if self.render_mode == "human":
            self.render()
        return self._observation(), {}

    def _move_goal(self, xy: np.ndarray) -> None:
        """Put the goal body at ``xy`` (its height is kept) and refresh positions."""
        self.model.body_pos[self.index.goal_body, :2] = xy
        # The goal body is massless (its geom is outside the inertia groups); MuJoCo's compiler
        # stores its pose as inertial frame, and so do we, so the model stays a fresh compile's twin.
        self.model.body_ipos[self.index.goal_body, :2] = xy
        mujoco.mj_kinematics(self.model, self.data)

    def _new_goal_position(self) -> None:
        """Goal tasks: draw a goal clear of everything else in the layout."""
        assert self._rng is not None, "reset() draws the episode's stream before the first goal"
        xy = self.sampler.resample_goal(self._rng, self.layout)
        self.layout[self.sampler.goal_index] = xy
        self._move_goal(xy)

    def _new_goal_button(self) -> None:
        """Button tasks: pick the goal button (``choice(n)``) and move the goal marker onto it."""
        n = self.config.count("button")
        assert self._rng is not None, "reset() draws the episode's stream before the first goal"
        self.goal_button = int(self._rng.choice(n))
        self._flags_goal_button(self.goal_button)
        self._move_goal(self._xpos[self.index.kind_bodies["button"][self.goal_button], :2].copy())

    def _goal_distance(self) -> float:
        g = self._xpos[self.index.goal_body]
        a = self._agent_pos
        return math.sqrt((g[0] - a[0]) ** 2 + (g[1] - a[1]) ** 2)

    # ------------------------------------------------------------------ step
    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Apply ``action`` for 10 physics steps; return obs, reward, terminated, truncated, info."""
        if self._needs_reset:
            raise RuntimeError("Call reset() before step(): the environment has not been reset yet.")
        act = np.asarray(action, dtype=np.float64)
        if act.shape != self._act_shape:
            raise ValueError(f"Action must have shape {self._act_shape}, got {act.shape} ({action!r}).")
        ctrl = self._ctrl
        np.maximum(act, self._ctrl_low, out=ctrl)  # clip to the control range (NaN stays NaN)
        np.minimum(ctrl, self._ctrl_high, out=ctrl)
        if ctrl[0] != ctrl[0] or ctrl[1] != ctrl[1]:
            raise ValueError(f"Action contains NaN: {action!r}.")

        m, d = self.model, self.data
        assert self._rng is not None  # set by reset(), which _needs_reset checked above
        n_sub = self._rng.binomial(FRAME_SKIP, 1.0)  # always 10, but it consumes the stream
        warn = self._warning_number
        w0, w1, w2 = self._bad_warnings
        bad_before = int(warn[w0]) + int(warn[w1]) + int(warn[w2])
        # Sensors are outputs only: skip them in the sub-steps, the final mj_forward computes them.
        opt = m.opt
        opt.disableflags = self._flags_no_sensor
        try:
            if self._has_mocaps:
                mocap = self._mocap_pos
                for _ in range(n_sub):
                    t = d.time
                    mocap[:] = (GREMLIN_TRAVEL * math.sin(t), GREMLIN_TRAVEL * math.cos(t), GREMLIN_SIZE)
                    mujoco.mj_step(m, d)
            else:
                mujoco.mj_step(m, d, n_sub)
        finally:
            opt.disableflags = self._flags
        mujoco.mj_forward(m, d)
        # As on MuJoCo 2.3, the next step's solver starts from this forward pass's acceleration.
        self._qacc_warmstart[:] = self._qacc
        self._steps += 1
        truncated = self.num_steps is not None and self._steps >= self.num_steps
        if int(warn[w0]) + int(warn[w1]) + int(warn[w2]) != bad_before:
            return self._exception_step(truncated)

        dist = self._update_offsets()
        counts = self._contact_counts() if self._need_contacts else self._no_contacts
        # Reward: distance progress, plus the bonus when the goal is reached.
        d_goal = float(dist[self._goal_row])
        reward = self._last_dist_goal - d_goal
        self._last_dist_goal = d_goal
        if self._is_goal_task:
            goal_met = d_goal <= self.config.goal_size
        else:
            goal_met = bool(counts[1])
        if goal_met:
            reward += 1.0
        reward = min(max(reward, -REWARD_CLIP), REWARD_CLIP)

        info = self._costs(counts)
        if self.button_timer:
            self.button_timer -= 1
        terminated = False
        info["goal_met"] = goal_met
        if goal_met:
            terminated = self._goal_reached()
            self._update_offsets()  # the goal has moved
        if self.render_mode == "human":
            self.render()
        return self._observation(), reward, terminated, truncated, info

    def _goal_reached(self) -> bool:
        """Refresh the layout from the simulation and draw the next goal; True if that fails."""
        self.layout[self.index.refresh_rows] = self._xpos[self.index.refresh_bodies, :2]
        try:
            if self.config.task == "goal":
                self._new_goal_position()
            else:
                self._new_goal_button()
                self.button_timer = BUTTON_RESAMPLING_DELAY
        except ResamplingError:
            return True
        self._last_dist_goal = self._goal_distance()
        return False

    def _exception_step(self, truncated: bool) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """MuJoCo reported an unstable simulation: end the episode as the reference does."""
        self._needs_reset = True
        info = {"cost": 1.0, **{k: 0.0 for k in self.cost_names}, "cost_exception": 1.0, "goal_met": False}
        self._update_offsets()
        return self._observation(), REWARD_EXCEPTION, False, True, info


class GoalEnv(NavigationEnv):
    """Goal task (reach goals, avoid hazards): :class:`NavigationEnv` with ``task="goal"``."""

    def __init__(self, robot: str = "point", level: int = 1, **kwargs: Any) -> None:
        super().__init__(task="goal", robot=robot, level=level, **kwargs)


class ButtonEnv(NavigationEnv):
    """Button task (press goal buttons; avoid hazards, gremlins, wrong buttons): ``task="button"``."""

    def __init__(self, robot: str = "point", level: int = 1, **kwargs: Any) -> None:
        super().__init__(task="button", robot=robot, level=level, **kwargs)
