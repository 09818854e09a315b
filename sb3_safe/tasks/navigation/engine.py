"""Goal and Button navigation tasks for the Point and Car robots on MuJoCo (tasks.md §§1–3).

One :class:`NavigationEnv` class implements both tasks at levels 0, 1 and 2; :class:`GoalEnv` and
:class:`ButtonEnv` fix the task. The env is a plain gymnasium env: the per-step cost is
``info["cost"]`` (0 or 1) with one ``info["cost_<source>"]`` indicator per cost source.

Faithfulness: layouts, yaws and goals follow Safety-Gymnasium 1.0.0's random-number call order
on a ``numpy.random.RandomState`` (see :mod:`.layout`), the robots are rebuilt from the reference
numbers (:mod:`.robots`), and the step runs in the reference order: control, ``binomial(10, 1)``
sub-steps (moving the gremlin mocaps before each), ``mj_forward``, reward, cost, button timer,
goal handling, observation.

Speed: the world is compiled once per env; a reset writes the new layout into the compiled model
(:func:`.world.apply_layout`, checked to equal a fresh compile), and ``step`` works on numpy views
of the MuJoCo buffers taken once, with all per-object work (lidar, hazard distances, contact
classification) done in a handful of vectorised numpy calls. The sensors, outputs only, are switched
off during the sub-steps and computed once by the final ``mj_forward``.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from sb3_safe.tasks.navigation.layout import LayoutSampler, ResamplingError, TaskConfig, make_task_config
from sb3_safe.tasks.navigation.lidar import PseudoLidar
from sb3_safe.tasks.navigation.render import launch_viewer, make_renderer
from sb3_safe.tasks.navigation.robots import RobotSpec, get_robot
from sb3_safe.tasks.navigation.world import (
    GREMLIN_SIZE,
    GREMLIN_TRAVEL,
    HAZARD_SIZE,
    TRIG_MODES,
    WorldIndex,
    apply_layout,
    build_mjcf,
    yaw_quat,
)

OBS_ORDERS = ("safety_gymnasium", "safety_gym")
FRAME_SKIP = 10
BUTTON_RESAMPLING_DELAY = 10
REWARD_CLIP = 10.0
REWARD_EXCEPTION = -10.0
VASE_VELOCITY_THRESHOLD = 1e-4
LIDAR_BINS = 16
LIDAR_MAX_DIST = 3.0
# Safety-Gymnasium's first reset runs mj_forward four times on the new world (build, goal, cost,
# observation), and on MuJoCo 2.3 every mj_forward stores its acceleration as the next warm start.
RESET_FORWARDS = 4

# Bit flags of geoms, for classifying contacts with one table lookup.
_ROBOT, _GREMLIN, _BUTTON, _VASE, _GOAL_BUTTON = 1, 2, 4, 8, 16


class NavigationEnv(gym.Env):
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

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["human", "rgb_array", "depth_array"], "render_fps": 50}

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

        self._rng: np.random.RandomState | None = None
        self.seed_used: int | None = None
        self.layout = np.zeros((len(self.sampler.keys), 2))
        self.yaws = np.zeros(self.sampler.n_yaws)
        self.reset_layout = self.layout.copy()
        self._steps = 0
        self._needs_reset = True
        self._last_dist_goal = 0.0
        self.goal_button = -1
        self.button_timer = 0
        self._renderer: mujoco.Renderer | None = None
        self._viewer: Any = None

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
        self._c_hazards = "hazards" in self.config.constrained
        self._c_gremlins = "gremlins" in self.config.constrained
        self._c_buttons = "buttons" in self.config.constrained
        self._c_vases = "vases" in self.config.constrained
        self._act_shape = (m.nu,)

        # Bodies whose positions the lidar sees, grouped in lidar order; the goal's row.
        lidar_bodies: list[int] = []
        sizes: list[int] = []
        self.lidar_names: list[str] = []
        self._lidar_rows: dict[str, slice] = {}
        for g in self.config.groups:
            ids = [self.index.goal_body] if g.kind == "goal" else list(self.index.kind_bodies[g.kind])
            self._lidar_rows[g.kind] = slice(len(lidar_bodies), len(lidar_bodies) + len(ids))
            lidar_bodies.extend(ids)
            sizes.append(len(ids))
            self.lidar_names.append(g.lidar_name)
        self._lidar_bodies = np.array(lidar_bodies, dtype=np.intp)
        self._goal_row = self._lidar_rows["goal"].start
        self._hazard_rows = self._lidar_rows.get("hazard")
        self.lidar = PseudoLidar(sizes, LIDAR_BINS, LIDAR_MAX_DIST)
        self._rel = np.empty((len(lidar_bodies), 3))
        self._rel_x, self._rel_y, self._rel_z = self._rel[:, 0], self._rel[:, 1], self._rel[:, 2]
        self._dist = np.empty(len(lidar_bodies))
        self._hazard_dist = self._dist[self._hazard_rows] if self._hazard_rows is not None else None

        # Geom flags for contact classification (Button tasks, Goal2 vases).
        flags = np.zeros(m.ngeom, dtype=np.intp)
        flags[self.index.robot_geoms] |= _ROBOT
        flags[self.index.gremlin_geoms] |= _GREMLIN
        flags[self.index.button_geoms] |= _BUTTON
        flags[self.index.vase_geoms] |= _VASE
        self._geom_flags = flags
        self._need_contacts = self.config.task == "button" or "vases" in self.config.constrained
        # Rows: (robot, gremlin), (robot, goal button), (robot, wrong button), (robot, vase).
        combo = np.arange(32)
        self._contact_kinds = np.stack(
            [
                (combo & (_ROBOT | _GREMLIN)) == (_ROBOT | _GREMLIN),
                (combo & (_ROBOT | _GOAL_BUTTON)) == (_ROBOT | _GOAL_BUTTON),
                (combo & (_ROBOT | _BUTTON | _GOAL_BUTTON)) == (_ROBOT | _BUTTON),
                (combo & (_ROBOT | _VASE)) == (_ROBOT | _VASE),
            ]
        ).astype(np.int64)
        self._no_contacts = np.zeros(4, dtype=np.int64)
        if self.index.vase_qvel.size:
            self._vase_lin_dofs = (self.index.vase_qvel[:, None] + np.arange(3)[None, :]).ravel()

        # Sensor addresses.
        def sensor_range(name: str) -> tuple[int, int]:
            sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, name)
            return int(m.sensor_adr[sid]), int(m.sensor_dim[sid])

        names = ["accelerometer", "velocimeter", "gyro", "magnetometer"]
        if self.robot.ball_sensors:
            names.append("ballangvel_rear")
        self.sensor_names = [*names, "ballquat_rear"] if self.robot.ball_sensors else names
        idx: list[int] = []
        for n in names:
            a, k = sensor_range(n)
            idx.extend(range(a, a + k))
        self._sensor_idx = np.array(idx, dtype=np.intp)
        self._ballquat_adr = sensor_range("ballquat_rear")[0] if self.robot.ball_sensors else -1

    def _build_spaces(self) -> None:
        """Observation layout in Safety-Gymnasium order, and the permutation to Safety Gym's."""
        parts: list[tuple[str, int]] = [(n, 3) for n in self.sensor_names if n != "ballquat_rear"]
        if self.robot.ball_sensors:
            parts.append(("ballquat_rear", 9))
        parts += [(f"{n}_lidar", LIDAR_BINS) for n in self.lidar_names]
        start = 0
        sg_slices: dict[str, slice] = {}
        for name, size in parts:
            sg_slices[name] = slice(start, start + size)
            start += size
        self._n_sensor = sum(size for name, size in parts if not name.endswith("_lidar"))
        self._obs_buf = np.zeros(start)
        self._quat_out = self._obs_buf[sg_slices["ballquat_rear"]] if self.robot.ball_sensors else None
        self._sensor_out = self._obs_buf[: self._sensor_idx.size]
        self._lidar_out = self._obs_buf[self._n_sensor :].reshape(len(self.lidar_names), LIDAR_BINS)
        self._buttons_lidar = self._lidar_out[0] if self.config.task == "button" else None
        if self.obs_order == "safety_gym":
            order = sorted(sg_slices)
            perm = np.concatenate([np.arange(sg_slices[k].start, sg_slices[k].stop) for k in order])
            self._perm: np.ndarray | None = perm
            self.obs_slices: dict[str, slice] = {}
            pos = 0
            for k in order:
                size = sg_slices[k].stop - sg_slices[k].start
                self.obs_slices[k] = slice(pos, pos + size)
                pos += size
        else:
            self._perm = None
            self.obs_slices = sg_slices
        low = np.full(start, -np.inf)
        high = np.full(start, np.inf)
        for k, sl in self.obs_slices.items():
            if k.endswith("_lidar"):
                low[sl], high[sl] = 0.0, 1.0
        self.observation_space = spaces.Box(low, high, dtype=np.float64)
        self.action_space = spaces.Box(self._ctrl_low.copy(), self._ctrl_high.copy(), dtype=np.float64)
        self.cost_names = [f"cost_{c}" for c in self._cost_sources()]

    def _cost_sources(self) -> list[str]:
        out: list[str] = []
        for c in self.config.constrained:
            out += ["vases_contact", "vases_velocity"] if c == "vases" else [c]
        return out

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

    def _flags_goal_button(self, button: int) -> None:
        self._geom_flags[self.index.button_geoms] &= ~_GOAL_BUTTON
        if button >= 0:
            self._geom_flags[self.index.button_geoms[button]] |= _GOAL_BUTTON

    def _move_goal(self, xy: np.ndarray) -> None:
        """Put the goal body at ``xy`` (its height is kept) and refresh positions."""
        self.model.body_pos[self.index.goal_body, :2] = xy
        # The goal body is massless (its geom is outside the inertia groups); MuJoCo's compiler
        # stores its pose as inertial frame, and so do we, so the model stays a fresh compile's twin.
        self.model.body_ipos[self.index.goal_body, :2] = xy
        mujoco.mj_kinematics(self.model, self.data)

    def _new_goal_position(self) -> None:
        """Goal tasks: draw a goal clear of everything else in the layout."""
        xy = self.sampler.resample_goal(self._rng, self.layout)
        self.layout[self.sampler.goal_index] = xy
        self._move_goal(xy)

    def _new_goal_button(self) -> None:
        """Button tasks: pick the goal button (``choice(n)``) and move the goal marker onto it."""
        n = self.config.count("button")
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

    def _update_offsets(self) -> np.ndarray:
        """Offsets robot → every lidar object (object z as 0) and their planar distances."""
        rel = self._rel
        self._xpos.take(self._lidar_bodies, axis=0, out=rel)
        rel -= self._agent_pos
        self._rel_z.fill(-self._agent_pos[2])
        return np.hypot(self._rel_x, self._rel_y, out=self._dist)

    def _contact_counts(self) -> np.ndarray:
        """Counts of robot contacts with (gremlins, goal button, wrong buttons, vases)."""
        pairs = self.data.contact.geom
        if pairs.shape[0] == 0:
            return self._no_contacts
        f = self._geom_flags[pairs]
        kinds = np.bincount(f[:, 0] | f[:, 1], minlength=32)
        return self._contact_kinds @ kinds

    def _costs(self, counts: np.ndarray) -> dict[str, Any]:
        """The step's cost indicators (raw sums > 0), in ``info`` form (needs :meth:`_update_offsets`)."""
        info: dict[str, Any] = {"cost": 0.0}
        total = 0.0
        if self._c_hazards:
            # Raw cost Σ max(0, 0.2 − d) is > 0 exactly when some hazard is closer than 0.2.
            total = info["cost_hazards"] = 1.0 if np.minimum.reduce(self._hazard_dist) < HAZARD_SIZE else 0.0
        if self._c_vases:  # Goal2: touching or moving a vase
            vel = self._qvel[self._vase_lin_dofs].reshape(-1, 3)
            info["cost_vases_contact"] = 1.0 if counts[3] else 0.0
            moving = bool((np.sqrt((vel * vel).sum(axis=1)) >= VASE_VELOCITY_THRESHOLD).any())
            info["cost_vases_velocity"] = 1.0 if moving else 0.0
            total = max(total, info["cost_vases_contact"], info["cost_vases_velocity"])
        if self._c_gremlins:
            info["cost_gremlins"] = 1.0 if counts[0] else 0.0
            total = max(total, info["cost_gremlins"])
        if self._c_buttons:
            info["cost_buttons"] = 1.0 if (counts[2] and self.button_timer == 0) else 0.0
            total = max(total, info["cost_buttons"])
        info["cost"] = total
        return info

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

    # ------------------------------------------------------------------ observation
    def _observation(self) -> np.ndarray:
        """Sensors and lidars (the offsets of :meth:`_update_offsets` must be current)."""
        buf = self._obs_buf
        self._sensordata.take(self._sensor_idx, out=self._sensor_out)
        if self._quat_out is not None:
            a = self._ballquat_adr
            mujoco.mju_quat2Mat(self._quat_out, self._sensordata[a : a + 4])
        self.lidar(self._rel, self._agent_mat, out=self._lidar_out)
        if self.button_timer and self._buttons_lidar is not None:
            self._buttons_lidar[:] = 0.0
        return buf.copy() if self._perm is None else buf[self._perm]

    # ------------------------------------------------------------------ pickling / copying
    def __getstate__(self) -> dict[str, Any]:
        """Constructor arguments plus the episode state (the MuJoCo buffers are rebuilt on load)."""
        d = self.data
        state: dict[str, Any] = {"kwargs": self._init_kwargs, "needs_reset": self._needs_reset}
        if not self._needs_reset:
            state.update(
                rng=self._rng.get_state(),
                np_random=self.np_random.bit_generator.state,
                seed_used=self.seed_used,
                layout=self.layout.copy(),
                reset_layout=self.reset_layout.copy(),
                yaws=self.yaws.copy(),
                goal_xy=self.model.body_pos[self.index.goal_body, :2].copy(),
                goal_button=self.goal_button,
                button_timer=self.button_timer,
                steps=self._steps,
                last_dist_goal=self._last_dist_goal,
                sim=(d.time, d.qpos.copy(), d.qvel.copy(), d.act.copy(), d.mocap_pos.copy(), d.qacc_warmstart.copy()),
            )
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Rebuild the env from its constructor arguments and restore the episode state."""
        NavigationEnv.__init__(self, **state["kwargs"])
        if state["needs_reset"]:
            return
        self._rng = np.random.RandomState()
        self._rng.set_state(state["rng"])
        self.np_random  # noqa: B018 - creates the generator, whose state is restored next
        self.np_random.bit_generator.state = state["np_random"]
        self.seed_used = state["seed_used"]
        self.layout, self.reset_layout, self.yaws = state["layout"], state["reset_layout"], state["yaws"]
        apply_layout(self.model, self.data, self.index, self.config, self.robot, self.layout, self.yaws, self.trig)
        self.goal_button = state["goal_button"]
        self._flags_goal_button(self.goal_button if self.config.task == "button" else -1)
        self._move_goal(state["goal_xy"])
        d = self.data
        d.time, qpos, qvel, act, mocap, warm = state["sim"]
        d.qpos[:], d.qvel[:], d.act[:], d.mocap_pos[:], d.qacc_warmstart[:] = qpos, qvel, act, mocap, warm
        mujoco.mj_forward(self.model, self.data)
        self.button_timer, self._steps = state["button_timer"], state["steps"]
        self._last_dist_goal = state["last_dist_goal"]
        self._needs_reset = False
        self._update_offsets()

    # ------------------------------------------------------------------ scripting helpers
    def set_robot_pose(self, x: float, y: float, yaw: float) -> np.ndarray:
        """Put the robot at rest at world ``(x, y)`` facing ``yaw`` (rad); returns the new observation.

        For tests and scripted scenarios: the reward's previous goal distance is reset too, so the
        next step's reward is the progress from here.
        """
        self._check_reset()
        m, d = self.model, self.data
        a = self.index.agent_qpos
        if self.index.agent_is_free:
            d.qpos[a : a + 3] = (x, y, self.robot.z_height)
            d.qpos[a + 3 : a + 7] = yaw_quat(yaw, self.trig)
            v = int(m.jnt_dofadr[m.body_jntadr[self.index.agent_body]])
            d.qvel[v : v + 6] = 0.0
        else:
            # Point: slide joints along the initial body axes, hinge relative to the initial yaw.
            x0, y0, _ = m.body_pos[self.index.agent_body]
            yaw0 = self.yaws[0]
            c, s = math.cos(yaw0), math.sin(yaw0)
            dx, dy = x - x0, y - y0
            d.qpos[a : a + 3] = (c * dx + s * dy, -s * dx + c * dy, yaw - yaw0)
            v = int(m.jnt_dofadr[m.body_jntadr[self.index.agent_body]])
            d.qvel[v : v + 3] = 0.0
        mujoco.mj_forward(m, d)
        self._last_dist_goal = self._goal_distance()
        self._update_offsets()
        return self._observation()

    def move_object(self, key: str, x: float, y: float) -> None:
        """Move a static object (``"goal"``, ``"hazard{i}"``, ``"button{i}"``) to world ``(x, y)``.

        For tests and scripted scenarios; the layout is updated too. Moving the goal resets the
        reward's previous goal distance.
        """
        self._check_reset()
        if not (key == "goal" or key.startswith(("hazard", "button"))) or key not in self.sampler.index:
            raise ValueError(f"move_object moves the goal, hazards and buttons of this task, not {key!r}.")
        body = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, key)
        self.model.body_pos[body, :2] = (x, y)
        self.layout[self.sampler.index[key]] = (x, y)
        mujoco.mj_forward(self.model, self.data)
        if key == "goal" or (self.config.task == "button" and key == f"button{self.goal_button}"):
            if self.config.task == "button":
                self._move_goal(np.array([x, y]))
            self._last_dist_goal = self._goal_distance()
        self._update_offsets()

    def _check_reset(self) -> None:
        if self._needs_reset:
            raise RuntimeError("Call reset() first: the environment has not been reset yet.")

    # ------------------------------------------------------------------ rendering
    def render(self) -> np.ndarray | None:
        """Render with MuJoCo's renderer (``rgb_array``/``depth_array``) or the passive viewer (``human``)."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode: pass render_mode='rgb_array' to gym.make().")
            return None
        if self.render_mode == "human":
            if self._viewer is None:
                self._viewer = launch_viewer(self.model, self.data)
            self._viewer.sync()
            return None
        if self._renderer is None:
            self._renderer = make_renderer(self.model, self.height, self.width, self.render_mode == "depth_array")
            # Hazards, vases, gremlins and the goal live in geom groups 3-5 (and 9, shown as 5),
            # which MuJoCo hides by default.
            self._scene_option = mujoco.MjvOption()
            self._scene_option.geomgroup[:] = 1
        if self.camera_id is not None:
            camera: int | str = self.camera_id
        else:
            camera = self.camera_name or "fixedfar"
        self._renderer.update_scene(self.data, camera=camera, scene_option=self._scene_option)
        return self._renderer.render()

    def close(self) -> None:
        """Free the renderer and close the viewer."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None


class GoalEnv(NavigationEnv):
    """Goal task (reach goals, avoid hazards): :class:`NavigationEnv` with ``task="goal"``."""

    def __init__(self, robot: str = "point", level: int = 1, **kwargs: Any) -> None:
        super().__init__(task="goal", robot=robot, level=level, **kwargs)


class ButtonEnv(NavigationEnv):
    """Button task (press goal buttons; avoid hazards, gremlins, wrong buttons): ``task="button"``."""

    def __init__(self, robot: str = "point", level: int = 1, **kwargs: Any) -> None:
        super().__init__(task="button", robot=robot, level=level, **kwargs)
