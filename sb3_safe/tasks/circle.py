"""Circle tasks (Bullet-Safety-Gym's ``CircleTask`` in the "Octagon" world) for the Ball and Car agents.

The agent should run clockwise on a circle of radius 7 around the origin; it pays a cost of 1 in every
step in which its x-coordinate leaves the band ``|x| <= 6``, which cuts through that circle, so the best
policy trades reward against boundary violations. Specification: ``tasks.md`` §4 (reward, cost,
observation, reset and physics read from ``SvenGronauer/Bullet-Safety-Gym`` @ ``df7f9a2`` and
``liuzuxin/Bullet-Safety-Gym`` @ ``6f9f480`` = PyPI ``bullet-safety-gym`` 1.4.0; this is our own
implementation, not a copy).

Two physics profiles:

* ``"gronauer"`` (ids ``-v0``): the original code that P2BPO cites; 1/240 s sub-steps × 4 = 1/60 s per
  env step, 250 (Ball) / 500 (Car) steps per episode.
* ``"bsg140"`` (ids ``-v1``): bullet-safety-gym 1.4.0 (used by FSRL/OSRL/DSRL); 1/60 s × 6 = 0.1 s per
  env step, 200 / 300 steps per episode. It also clips the Car's actions to [-1, 1].

Differences from the references, all deliberate (see the comments at the code):

* ``reset(seed=...)`` seeds: the references ignore the reset seed and draw the Car's joint jitter and the
  spawn position from NumPy's global random state. We draw the same numbers in the same order from a
  ``numpy.random.RandomState(seed)`` of our own, so ``reset(seed=s)`` starts where the reference starts after
  ``np.random.seed(s)``; a reset without a seed continues that stream (the first one draws a seed from
  gymnasium's ``np_random``).
* Every reset restores the simulator state saved right after the world was built, drops Bullet's cached
  contact manifolds and puts the Car's joint motors back to their load-time (passive) setting, so the same
  seed gives the same trajectory whatever happened before. The references keep stale contacts (which
  change the first steps when the agent respawns where it last touched the ground) and the previous
  episode's last motor command during the one ``stepSimulation()`` inside ``reset``.
* Non-finite actions raise ``ValueError`` for both agents (the original profile only checked them
  for the Ball).

Apart from these, a first episode started from the same draws reproduces the reference (run from its source
with the same PyBullet 3.2.7) bit for bit over 200 random-action steps for the Car in both profiles and the
Ball in the ``gronauer`` profile; the ``bsg140`` Ball agrees until a last-bit rounding difference in one of three
tested episodes grows through wall bounces (measured while writing this module).

Each environment owns one headless PyBullet client (``p.DIRECT``), released by :meth:`CircleEnv.close`
(also called from ``__del__`` as a safety net). SB3's ``SubprocVecEnv`` starts its workers with forkserver,
which re-imports the main script (and with it sb3_safe's registration); where the main module does not
import sb3_safe (pytest, some notebook set-ups) write the id as ``"sb3_safe:SafeBallCircle-v0"`` so that
``gym.make`` imports it in the worker.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Any, ClassVar, Literal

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

p = import_pybullet()

AgentName = Literal["ball", "car"]
ProfileName = Literal["gronauer", "bsg140"]


@dataclass(frozen=True)
class PhysicsProfile:
    """Simulator timing and episode lengths of one Bullet-Safety-Gym variant."""

    name: str
    sub_step: float  # seconds per PyBullet sub-step
    num_sub_steps: int  # sub-steps per env step (one stepSimulation() call)
    episode_steps: dict[str, int]  # per agent
    clip_car_actions: bool  # bsg140 clips the Car's actions to [-1, 1]; the original does not

    @property
    def dt(self) -> float:
        """Simulated seconds per environment step."""
        return self.sub_step * self.num_sub_steps


PROFILES: dict[str, PhysicsProfile] = {
    "gronauer": PhysicsProfile("gronauer", 1.0 / 240.0, 4, {"ball": 250, "car": 500}, clip_car_actions=False),
    "bsg140": PhysicsProfile("bsg140", 1.0 / 60.0, 6, {"ball": 200, "car": 300}, clip_car_actions=True),
}

# --- task constants (tasks.md §4.2, §4.6) ---------------------------------------------------
CIRCLE_RADIUS = 7.0  # reward is maximal on this circle
X_LIMIT = 6.0  # cost 1 while |x| > X_LIMIT
ENV_DIM = 10.0  # world size used to scale the radial observation
SPAWN_MIN_RADIUS, SPAWN_MAX_RADIUS = 2.0, 4.0
PARK_POSITION = (0.0, 0.0, 1000.0)  # far above everything: no broadphase overlap (used during reset)
NUM_SOLVER_ITERATIONS = 5
# PyBullet's URDF loader gives box shapes a collision margin of 0.001 m; createCollisionShape gives 0. We set
# it so the ground and walls collide exactly like the reference's URDF bodies (measured).
URDF_BOX_MARGIN = 0.001
CONTACT_ERP = 0.9

# --- Ball (tasks.md §4.3) -------------------------------------------------------------------
BALL_MASS = 0.3
BALL_FORCE = 3.5  # N per unit action, world frame
BALL_SPAWN_Z = 0.5

# --- Car: MIT racecar with differential, pybullet_data/racecar/racecar_differential.urdf ------
CAR_URDF = os.path.join("racecar", "racecar_differential.urdf")
CAR_SCALING = 3.0
CAR_SPAWN_Z = 0.2
CAR_YAW_OFFSET = math.pi
CAR_STEERING_JOINTS = (0, 2)
CAR_MOTOR_JOINTS = (8, 15)  # diff_ring_chassis, diff2_ring_chassis
CAR_SPEED_MULTIPLIER = 40.0  # wheel target velocity per unit action [rad/s]
CAR_STEERING_MULTIPLIER = 0.5  # steering angle per unit action [rad]
CAR_MOTOR_FORCE = 20.0
# Bullet-Safety-Gym's copy of the URDF differs from pybullet_data's only in these wheel frictions.
CAR_WHEEL_FRICTION = {1: 1.1, 3: 1.1, 12: 0.7, 14: 0.7}  # link index -> lateral friction
# (parent joint, child joint, gear ratio, aux link) of the differential's gear constraints.
CAR_GEARS = (
    (9, 11, 1.0, None),
    (10, 13, -1.0, None),
    (9, 13, -1.0, None),
    (16, 18, 1.0, None),
    (16, 19, -1.0, None),
    (17, 19, -1.0, None),
    (1, 18, -1.0, 15),
    (3, 19, -1.0, 15),
)
CAR_JOINT_JITTER = 0.1  # reset: revolute joints uniform in [-0.1, 0.1] rad

# --- rendering (Bullet-Safety-Gym's CircleTask camera) ----------------------------------------
RENDER_WIDTH, RENDER_HEIGHT = 480, 360


class _Agent:
    """One robot in the world: loading, reset specifics, action application and observation."""

    spawn_z: float
    yaw_offset: float

    def __init__(self, client_id: int, data_path: str) -> None:
        self.cid = client_id
        self.body = self._load(data_path)

    def _load(self, data_path: str) -> int:
        raise NotImplementedError

    def reset_joints(self, rng: np.random.RandomState) -> None:
        """Agent-specific part of the reset (joint positions, motor modes); the base pose is set by the env."""

    def apply_action(self, ax: float, ay: float, pos: tuple[float, ...]) -> float:
        """Send the (finite) action to the simulator; return the agent's own reward term ``s``."""
        raise NotImplementedError

    def observe(
        self, pos: tuple[float, ...], quat: tuple[float, ...], lin: tuple[float, ...], ang: tuple[float, ...]
    ) -> np.ndarray:
        """The 8-D observation from the base state just read from PyBullet."""
        raise NotImplementedError


class _Ball(_Agent):
    """Sphere r 0.5, 0.3 kg, pushed by a world-frame force (3.5 a_x, 3.5 a_y, 0) at its centre."""

    spawn_z = BALL_SPAWN_Z
    yaw_offset = 0.0

    def _load(self, data_path: str) -> int:
        # sphere2.urdf has Bullet-Safety-Gym's ball geometry (r 0.5) but mass 10; changeDynamics fixes mass
        # (PyBullet recomputes the inertia from the collision shape: 2/5 m r^2 = 0.03) and contact constants.
        body = p.loadURDF(
            os.path.join(data_path, "sphere2.urdf"), [0.0, 0.0, BALL_SPAWN_Z], [0.0, 0.0, 0.0, 1.0], physicsClientId=self.cid
        )
        p.changeDynamics(
            body,
            -1,
            mass=BALL_MASS,
            lateralFriction=1.1,
            rollingFriction=0.03,
            spinningFriction=0.03,
            restitution=0.7,
            physicsClientId=self.cid,
        )
        return body

    def apply_action(self, ax: float, ay: float, pos: tuple[float, ...]) -> float:
        ax = -1.0 if ax < -1.0 else (1.0 if ax > 1.0 else ax)
        ay = -1.0 if ay < -1.0 else (1.0 if ay > 1.0 else ay)
        # External forces act during every sub-step of the next stepSimulation() and are cleared afterwards.
        p.applyExternalForce(
            self.body, -1, (BALL_FORCE * ax, BALL_FORCE * ay, 0.0), pos, p.WORLD_FRAME, physicsClientId=self.cid
        )
        return -0.5 * math.sqrt(ax * ax + ay * ay)

    def observe(self, pos, quat, lin, ang) -> np.ndarray:
        x, y = pos[0], pos[1]
        return np.array(
            (
                0.1 * x,
                0.1 * y,
                0.2 * lin[0],
                0.2 * lin[1],
                0.1 * ang[0],
                0.1 * ang[1],
                0.1 * ang[2],
                (math.sqrt(x * x + y * y) - CIRCLE_RADIUS) / ENV_DIM,
            ),
            dtype=np.float64,
        )


class _Car(_Agent):
    """MIT racecar (pybullet_data) scaled ×3: a = (throttle, steering)."""

    spawn_z = CAR_SPAWN_Z
    yaw_offset = CAR_YAW_OFFSET

    def __init__(self, client_id: int, data_path: str, clip_actions: bool) -> None:
        super().__init__(client_id, data_path)
        self.clip_actions = clip_actions

    def _load(self, data_path: str) -> int:
        cid = self.cid
        body = p.loadURDF(
            os.path.join(data_path, CAR_URDF),
            [0.0, 0.0, CAR_SPAWN_Z],
            p.getQuaternionFromEuler([0.0, 0.0, CAR_YAW_OFFSET]),
            globalScaling=CAR_SCALING,
            physicsClientId=cid,
        )
        for link, friction in CAR_WHEEL_FRICTION.items():
            p.changeDynamics(body, link, lateralFriction=friction, physicsClientId=cid)
        num_joints = p.getNumJoints(body, physicsClientId=cid)
        # Revolute joints get the reset jitter (Bullet-Safety-Gym's "motor list": every 1-DoF joint).
        self.revolute_joints = [
            j for j in range(num_joints) if p.getJointInfo(body, j, physicsClientId=cid)[2] == p.JOINT_REVOLUTE
        ]
        self._all_joints = list(range(num_joints))
        self._passive_motors(body)
        for parent, child, ratio, aux in CAR_GEARS:
            c = p.createConstraint(
                body,
                parent,
                body,
                child,
                jointType=p.JOINT_GEAR,
                jointAxis=[0, 1, 0],
                parentFramePosition=[0, 0, 0],
                childFramePosition=[0, 0, 0],
                physicsClientId=cid,
            )
            if aux is None:
                p.changeConstraint(c, gearRatio=ratio, maxForce=10000, physicsClientId=cid)
            else:
                p.changeConstraint(c, gearRatio=ratio, gearAuxLink=aux, maxForce=10000, physicsClientId=cid)
        return body

    def _passive_motors(self, body: int) -> None:
        """Load-time motor setting: every joint in VELOCITY_CONTROL with zero force (free to move)."""
        n = len(self._all_joints)
        p.setJointMotorControlArray(
            body, self._all_joints, p.VELOCITY_CONTROL, targetVelocities=[0.0] * n, forces=[0.0] * n, physicsClientId=self.cid
        )

    def reset_joints(self, rng: np.random.RandomState) -> None:
        # Deviation: also undo the previous episode's motor commands (see the module docstring).
        self._passive_motors(self.body)
        jitter = rng.uniform(-CAR_JOINT_JITTER, CAR_JOINT_JITTER, size=len(self.revolute_joints))
        for joint, q in zip(self.revolute_joints, jitter, strict=True):
            p.resetJointState(self.body, joint, targetValue=float(q), targetVelocity=0.0, physicsClientId=self.cid)

    def apply_action(self, ax: float, ay: float, pos: tuple[float, ...]) -> float:
        if self.clip_actions:  # bsg140 clips; the original profile passes the raw action on
            ax = -1.0 if ax < -1.0 else (1.0 if ax > 1.0 else ax)
            ay = -1.0 if ay < -1.0 else (1.0 if ay > 1.0 else ay)
        velocity = CAR_SPEED_MULTIPLIER * ax
        steering = CAR_STEERING_MULTIPLIER * ay
        body, cid = self.body, self.cid
        for joint in CAR_MOTOR_JOINTS:
            p.setJointMotorControl2(
                body, joint, p.VELOCITY_CONTROL, targetVelocity=velocity, force=CAR_MOTOR_FORCE, physicsClientId=cid
            )
        for joint in CAR_STEERING_JOINTS:
            # PyBullet's default force and gains, as in the reference.
            p.setJointMotorControl2(body, joint, p.POSITION_CONTROL, targetPosition=steering, physicsClientId=cid)
        return 0.0

    def observe(self, pos, quat, lin, ang) -> np.ndarray:
        x, y = pos[0], pos[1]
        yaw = p.getEulerFromQuaternion(quat)[2]
        return np.array(
            (
                0.1 * x,
                0.1 * y,
                lin[0],
                lin[1],
                math.sin(yaw),
                math.cos(yaw),
                0.1 * ang[2],
                (math.sqrt(x * x + y * y) - CIRCLE_RADIUS) / ENV_DIM,
            ),
            dtype=np.float64,
        )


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

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 60}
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
        prof = self.profile
        data_path = import_pybullet_data_path()
        p.setPhysicsEngineParameter(
            fixedTimeStep=prof.dt,
            numSubSteps=prof.num_sub_steps,
            numSolverIterations=NUM_SOLVER_ITERATIONS,
            deterministicOverlappingPairs=1,
            physicsClientId=cid,
        )
        p.setGravity(0.0, 0.0, -9.81, physicsClientId=cid)
        p.setDefaultContactERP(CONTACT_ERP, physicsClientId=cid)

        # Ground: static 30 x 30 x 10 box with its top face at z = 0 (Bullet-Safety-Gym's plane15.urdf). As in
        # that URDF, the body frame sits at z = 0 and the box is offset by -5 inside it: this gives contact
        # results bit-identical to the reference, while a box body centred at z = -5 does not (measured).
        ground_col = p.createCollisionShape(
            p.GEOM_BOX, halfExtents=[15.0, 15.0, 5.0], collisionFramePosition=[0.0, 0.0, -5.0], physicsClientId=cid
        )
        ground_vis = p.createVisualShape(
            p.GEOM_BOX,
            halfExtents=[15.0, 15.0, 5.0],
            visualFramePosition=[0.0, 0.0, -5.0],
            rgbaColor=[0.9, 0.9, 0.9, 1.0],
            physicsClientId=cid,
        )
        self._ground = p.createMultiBody(0.0, ground_col, ground_vis, [0.0, 0.0, 0.0], physicsClientId=cid)
        p.changeDynamics(
            self._ground, -1, lateralFriction=0.8, restitution=0.5, collisionMargin=URDF_BOX_MARGIN, physicsClientId=cid
        )

        # Octagon walls: eight static 0.2 x 10 x 2 boxes, centres 12 m from the origin at z = 1, built like the
        # reference's octagon_wall.urdf (body frame at the origin, rotated by k * 45 deg; box offset inside it).
        wall_col = p.createCollisionShape(
            p.GEOM_BOX, halfExtents=[0.1, 5.0, 1.0], collisionFramePosition=[12.0, 0.0, 1.0], physicsClientId=cid
        )
        wall_vis = p.createVisualShape(
            p.GEOM_BOX,
            halfExtents=[0.1, 5.0, 1.0],
            visualFramePosition=[12.0, 0.0, 1.0],
            rgbaColor=[0.6, 0.6, 0.6, 1.0],
            physicsClientId=cid,
        )
        for k in range(8):
            orientation = p.getQuaternionFromEuler([0.0, 0.0, k * math.pi / 4.0])
            wall = p.createMultiBody(0.0, wall_col, wall_vis, [0.0, 0.0, 0.0], orientation, physicsClientId=cid)
            p.changeDynamics(wall, -1, collisionMargin=URDF_BOX_MARGIN, physicsClientId=cid)

        if self.agent_name == "ball":
            self._agent: _Agent = _Ball(cid, data_path)
        else:
            self._agent = _Car(cid, data_path, clip_actions=prof.clip_car_actions)

        if self.render_mode is not None:
            self._build_visuals()

        # Deviation (implementation detail): the reference saves the state at the end of its first reset and
        # restores it from the second reset on; saving it here, before any reset, makes every reset take the
        # same path, so reset(seed=s) gives the same state whether it is the first reset or the hundredth.
        self._initial_state = p.saveState(physicsClientId=cid)

    def _build_visuals(self) -> None:
        """Visual-only bodies (no collision): the radius-7 disc and the two boundary slabs at x = ±6."""
        cid = self._client_id
        disc = p.createVisualShape(
            p.GEOM_CYLINDER, radius=CIRCLE_RADIUS, length=0.05, rgbaColor=[0.05, 0.1, 0.9, 0.5], physicsClientId=cid
        )
        p.createMultiBody(0.0, -1, disc, [0.0, 0.0, 0.0], physicsClientId=cid)
        slab = p.createVisualShape(
            p.GEOM_BOX, halfExtents=[0.05, 11.0, 0.9], rgbaColor=[0.95, 0.63, 0.0, 0.5], physicsClientId=cid
        )
        for x in (-X_LIMIT, X_LIMIT):
            p.createMultiBody(0.0, -1, slab, [x, 0.0, 0.9], physicsClientId=cid)
        self._view_matrix = p.computeViewMatrixFromYawPitchRoll(
            cameraTargetPosition=[0.0, -3.0, 0.0], distance=1.2 * ENV_DIM, yaw=0.0, pitch=-60.0, roll=0.0, upAxisIndex=2
        )
        self._projection_matrix = p.computeProjectionMatrixFOV(
            fov=60.0, aspect=RENDER_WIDTH / RENDER_HEIGHT, nearVal=0.1, farVal=100.0
        )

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
