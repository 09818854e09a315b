"""The Circle environment: :class:`CircleEnv` (see the package docstring for the task)."""

from __future__ import annotations

import math
import os
import tempfile
from typing import Any, Literal

import gymnasium as gym
import numpy as np

from sb3_safe.tasks._bullet_client import (
    connect_direct,
    connected_client_ids,
    disconnect,
    import_pybullet,
    import_pybullet_data_path,
    open_client_ids,
)
from sb3_safe.tasks.circle.agents import Agent, Ball, Car
from sb3_safe.tasks.circle.physics import (
    CIRCLE_RADIUS,
    PARK_POSITION,
    PROFILES,
    RENDER_HEIGHT,
    RENDER_WIDTH,
    SPAWN_MAX_RADIUS,
    SPAWN_MIN_RADIUS,
    X_LIMIT,
    AgentName,
    ProfileName,
)
from sb3_safe.tasks.circle.world import build_octagon, build_visuals

p = import_pybullet()


class CircleEnv(gym.Env[np.ndarray, np.ndarray]):
    """Bullet-Safety-Gym's Circle task for the Ball or the Car, with a per-step cost in ``info["cost"]``.

    Observation (8-D, float64; declared Box(-1000, 1000) as in the reference):

    * Ball: ``[0.1 x, 0.1 y, 0.2 v_x, 0.2 v_y, 0.1 w_x, 0.1 w_y, 0.1 w_z, (|xy| - 7) / 10]``
    * Car: ``[0.1 x, 0.1 y, v_x, v_y, sin yaw, cos yaw, 0.1 w_z, (|xy| - 7) / 10]``

    (world-frame base position and velocities). Action Box(-1, 1, (2,), float32): Ball = planar force,
    Car = (wheel speed, steering). Reward ``0.1 (x (-v_y) + y v_x) / (1 + ||xy| - 7|) + 0.01 s`` with
    ``s = -0.5 |a|`` (Ball, clipped action) or 0 (Car); cost ``1[|x| > 6]`` (also
    ``info["cost_outside_bounds"]``). Never terminates; truncates after the profile's episode length.

    Args:
        agent: ``"ball"`` or ``"car"``.
        profile: ``"gronauer"`` (original Bullet-Safety-Gym physics, ids ``-v0``) or ``"bsg140"``
            (bullet-safety-gym 1.4.0, ids ``-v1``).
        render_mode: ``None`` or ``"rgb_array"`` (480×360, PyBullet's software renderer).
        episode_length: internal step limit; ``"profile"`` = the profile's length (250/500 or 200/300),
            ``None`` = never truncate internally (e.g. under ``gym.make(..., max_episode_steps=-1)`` and a
            mutable step-limit wrapper), or a positive int.

    ``reset(options=...)`` accepts, for tests and scripted starts: ``"agent_xy"`` (place the agent
    there instead of sampling), ``"agent_yaw"`` (default: facing the clockwise tangent) and
    ``"agent_velocity"`` (planar base velocity, default zero). The usual single ``stepSimulation()``
    still follows.
    """

    # typed as gymnasium.Env types it (an instance attribute with a class default), not ClassVar
    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 60}  # noqa: RUF012
    RESET_OPTIONS = frozenset({"agent_xy", "agent_yaw", "agent_velocity"})

    def __init__(
        self,
        agent: AgentName = "ball",
        profile: ProfileName = "gronauer",
        render_mode: str | None = None,
        episode_length: int | Literal["profile"] | None = "profile",
    ) -> None:
        self._client_id = -1  # close() / __del__ must work even if construction fails below
        if agent not in ("ball", "car"):
            raise ValueError(f"agent must be 'ball' or 'car', got {agent!r}")
        if profile not in PROFILES:
            raise ValueError(f"profile must be one of {sorted(PROFILES)}, got {profile!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.agent_name = agent
        self.profile = PROFILES[profile]
        self.render_mode = render_mode
        if episode_length == "profile":
            self.episode_length: int | None = self.profile.episode_steps[agent]
        elif episode_length is None or (isinstance(episode_length, int) and episode_length > 0):
            self.episode_length = episode_length
        else:
            raise ValueError(f"episode_length must be 'profile', None or a positive int, got {episode_length!r}")
        self.dt = self.profile.dt
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.dt)}

        self.observation_space = gym.spaces.Box(-1000.0, 1000.0, shape=(8,), dtype=np.float64)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)

        self._client_id = connect_direct()
        try:
            self._build_world()
        except BaseException:
            self.close()
            raise
        self._elapsed_steps = 0
        self._needs_reset = True
        self._pos: tuple[float, ...] = (0.0, 0.0, 0.0)
        self._rng: np.random.RandomState | None = None

    # ------------------------------------------------------------------ construction
    def _build_world(self) -> None:
        cid = self._client_id
        data_path = import_pybullet_data_path()
        self._ground = build_octagon(cid, self.profile)
        if self.agent_name == "ball":
            self._agent: Agent = Ball(cid, data_path)
        else:
            self._agent = Car(cid, data_path, clip_actions=self.profile.clip_car_actions)
        if self.render_mode is not None:
            self._view_matrix, self._projection_matrix = build_visuals(cid)

        # Deviation (implementation detail): the reference saves the state at the end of its first reset and
        # restores it from the second reset on; saving it here, before any reset, makes every reset take the
        # same path, so reset(seed=s) gives the same state whether it is the first reset or the hundredth.
        self._initial_state = p.saveState(physicsClientId=cid)

    # ------------------------------------------------------------------ properties
    @property
    def client_id(self) -> int:
        """This env's PyBullet physics client id (-1 once closed)."""
        return self._client_id

    @property
    def agent_body_id(self) -> int:
        """PyBullet body id of the agent (its base is what the observation, reward and cost read)."""
        return self._agent.body

    @property
    def elapsed_steps(self) -> int:
        """Steps taken since the last reset."""
        return self._elapsed_steps

    @staticmethod
    def bullet_clients() -> dict[str, list[int]]:
        """Diagnostics for leak checks (also through ``VecEnv.env_method``): PyBullet clients of this process.

        ``"open"``: clients opened by sb3-safe envs and not yet closed (our record); ``"connected"``: clients
        PyBullet itself reports as connected. Both should hold exactly the ids of the live envs.
        """
        return {"open": sorted(open_client_ids()), "connected": sorted(connected_client_ids())}

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Restore the initial world, place the agent 2-4 m from the origin facing clockwise, step once."""
        super().reset(seed=seed)
        self._check_open()
        opts = self._parse_options(options)
        cid, agent = self._client_id, self._agent
        p.restoreState(self._initial_state, physicsClientId=cid)
        # restoreState keeps Bullet's contact manifolds (cached contact points with their warm-start impulses) from
        # the previous episode; if the agent respawns where it last touched the ground, they change the first
        # steps. Lifting the agent out of every overlap and running collision detection drops them, so each
        # episode starts as fresh as the first one (needed for reset(seed) reproducibility; measured).
        p.resetBasePositionAndOrientation(agent.body, PARK_POSITION, (0.0, 0.0, 0.0, 1.0), physicsClientId=cid)
        p.performCollisionDetection(physicsClientId=cid)
        if seed is not None:
            self._rng = np.random.RandomState(seed)
        elif self._rng is None:
            self._rng = np.random.RandomState(int(self.np_random.integers(2**32)))
        rng = self._rng
        # The reference's order: the agent's own reset (Car: one uniform(-0.1, 0.1) per revolute joint), one
        # spawn pair it draws and never uses, then spawn pairs until one lies in the ring.
        agent.reset_joints(rng)

        if opts.get("agent_xy") is not None:
            x, y = opts["agent_xy"]
        else:
            # Uniform in the square [-4, 4]^2 until 2 <= |xy| <= 4 (the reference's rejection sampling).
            rng.uniform(-SPAWN_MAX_RADIUS, SPAWN_MAX_RADIUS, size=2)
            while True:
                x, y = rng.uniform(-SPAWN_MAX_RADIUS, SPAWN_MAX_RADIUS, size=2)
                if SPAWN_MIN_RADIUS <= math.sqrt(x * x + y * y) <= SPAWN_MAX_RADIUS:
                    break
        x, y = float(x), float(y)
        if opts.get("agent_yaw") is not None:
            yaw = float(opts["agent_yaw"])
        else:
            # Face the clockwise tangent: direction to the origin + 90°, plus the agent's base yaw offset. The
            # direction is the normalised 3-D vector to the origin, as in the reference, so that the yaw (and
            # with it the whole trajectory) matches it to the last bit rather than to rounding.
            to_origin = np.array((-x, -y, -agent.spawn_z))
            to_origin /= np.linalg.norm(to_origin)
            yaw = math.atan2(to_origin[1], to_origin[0]) + math.pi / 2.0 + agent.yaw_offset
        p.resetBasePositionAndOrientation(
            agent.body, [x, y, agent.spawn_z], p.getQuaternionFromEuler([0.0, 0.0, yaw]), physicsClientId=cid
        )
        if opts.get("agent_velocity") is not None:  # otherwise zero, from the restored state
            vx, vy = opts["agent_velocity"]
            p.resetBaseVelocity(agent.body, [float(vx), float(vy), 0.0], [0.0, 0.0, 0.0], physicsClientId=cid)

        p.stepSimulation(physicsClientId=cid)
        self._elapsed_steps = 0
        self._needs_reset = False
        obs, _, _ = self._read_state()
        return obs, {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Apply the action for one ``stepSimulation()`` (profile dt) and return obs, reward, cost in info."""
        if self._needs_reset:
            self._check_open()
            raise RuntimeError("CircleEnv.step() called before reset(); call env.reset() first.")
        a = np.asarray(action, dtype=np.float64)
        if a.size != 2:
            raise ValueError(f"CircleEnv expects an action with 2 entries, got shape {a.shape}")
        if a.ndim != 1:
            a = a.reshape(2)  # accept e.g. (1, 2) like the reference's np.squeeze
        ax, ay = float(a[0]), float(a[1])
        if not (math.isfinite(ax) and math.isfinite(ay)):
            raise ValueError(f"CircleEnv received a non-finite action {a.tolist()}")

        s = self._agent.apply_action(ax, ay, self._pos)
        p.stepSimulation(physicsClientId=self._client_id)
        obs, pos, lin = self._read_state()

        x, y = pos[0], pos[1]
        reward = 0.1 * (x * -lin[1] + y * lin[0]) / (1.0 + abs(math.sqrt(x * x + y * y) - CIRCLE_RADIUS)) + 0.01 * s
        cost = 1.0 if abs(x) > X_LIMIT else 0.0

        self._elapsed_steps += 1
        truncated = self.episode_length is not None and self._elapsed_steps >= self.episode_length
        return obs, reward, False, truncated, {"cost": cost, "cost_outside_bounds": cost}

    def _read_state(self) -> tuple[np.ndarray, tuple[float, ...], tuple[float, ...]]:
        cid, body = self._client_id, self._agent.body
        pos, quat = p.getBasePositionAndOrientation(body, physicsClientId=cid)
        lin, ang = p.getBaseVelocity(body, physicsClientId=cid)
        self._pos = pos  # the Ball's force is applied at its centre in the next step
        return self._agent.observe(pos, quat, lin, ang), pos, lin

    def render(self) -> np.ndarray | None:  # type: ignore[override]
        """RGB frame (360, 480, 3) uint8 from the reference's camera, or None without a render mode."""
        if self.render_mode is None:
            gym.logger.warn("CircleEnv.render() called without render_mode; pass render_mode='rgb_array' to gym.make.")
            return None
        self._check_open()
        _, _, rgba, _, _ = p.getCameraImage(
            RENDER_WIDTH,
            RENDER_HEIGHT,
            viewMatrix=self._view_matrix,
            projectionMatrix=self._projection_matrix,
            renderer=p.ER_TINY_RENDERER,
            physicsClientId=self._client_id,
        )
        return np.asarray(rgba, dtype=np.uint8).reshape(RENDER_HEIGHT, RENDER_WIDTH, 4)[:, :, :3].copy()

    def close(self) -> None:
        """Disconnect this env's PyBullet client; safe to call more than once."""
        if getattr(self, "_client_id", -1) >= 0:
            disconnect(self._client_id)
            self._client_id = -1
            self._needs_reset = True

    def get_resume_state(self) -> dict[str, Any]:
        """The simulation (PyBullet's ``saveBullet`` file, as bytes) and the episode state, for resume checkpoints
        (``sb3_safe.common.env_state``); :meth:`set_resume_state` continues it bit for bit (checked in the tests)."""
        self._check_open()
        with tempfile.TemporaryDirectory() as folder:
            path = os.path.join(folder, "state.bullet")
            p.saveBullet(path, physicsClientId=self._client_id)
            with open(path, "rb") as handle:
                bullet = handle.read()
        return {
            "bullet": bullet,
            "elapsed_steps": self._elapsed_steps,
            "needs_reset": self._needs_reset,
            "pos": tuple(self._pos),
            "rng": None if self._rng is None else self._rng.get_state(),
            "np_random": None if self._np_random is None else self._np_random.bit_generator.state,
            "np_random_seed": self._np_random_seed,
        }

    def set_resume_state(self, state: dict[str, Any]) -> None:
        """Continue from :meth:`get_resume_state` in this env (same agent and profile): the world is restored from
        the ``.bullet`` bytes (the same bodies in the same order), then the episode state."""
        self._check_open()
        with tempfile.TemporaryDirectory() as folder:
            path = os.path.join(folder, "state.bullet")
            with open(path, "wb") as handle:
                handle.write(state["bullet"])
            p.restoreState(fileName=path, physicsClientId=self._client_id)
        self._elapsed_steps, self._needs_reset = int(state["elapsed_steps"]), bool(state["needs_reset"])
        self._pos = tuple(state["pos"])
        self._rng = None
        if state["rng"] is not None:
            self._rng = np.random.RandomState()
            self._rng.set_state(state["rng"])
        if state["np_random"] is not None:
            self.np_random.bit_generator.state = state["np_random"]
        self._np_random_seed = state["np_random_seed"]

    def __getstate__(self) -> dict[str, Any]:
        # A PyBullet client cannot be copied into another object or process; copying it would share (and
        # later double-close) the same client id.
        raise TypeError(
            "CircleEnv owns a PyBullet client and cannot be pickled or deep-copied; pass a factory instead "
            "(e.g. lambda: gym.make('sb3_safe:SafeBallCircle-v0')), as SubprocVecEnv does."
        )

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # interpreter shutdown: modules may already be gone
            pass

    # ------------------------------------------------------------------ helpers
    def _check_open(self) -> None:
        if self._client_id < 0:
            raise RuntimeError("This CircleEnv is closed (its PyBullet client was disconnected); make a new one.")

    def _parse_options(self, options: dict[str, Any] | None) -> dict[str, Any]:
        if not options:
            return {}
        unknown = set(options) - self.RESET_OPTIONS
        if unknown:
            raise ValueError(f"Unknown reset option(s) {sorted(unknown)}; CircleEnv accepts {sorted(self.RESET_OPTIONS)}")
        for key in ("agent_xy", "agent_velocity"):
            value = options.get(key)
            if value is not None and (np.shape(value) != (2,) or not np.all(np.isfinite(value))):
                raise ValueError(f"reset option {key!r} must be two finite numbers, got {value!r}")
        yaw = options.get("agent_yaw")
        if yaw is not None and not (np.ndim(yaw) == 0 and math.isfinite(float(yaw))):
            raise ValueError(f"reset option 'agent_yaw' must be a finite number, got {yaw!r}")
        return options

    def __repr__(self) -> str:
        return f"CircleEnv(agent={self.agent_name!r}, profile={self.profile.name!r}, client_id={self._client_id})"
