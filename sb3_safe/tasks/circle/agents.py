"""The Circle tasks' agents: the Ball (a pushed sphere) and the Car (the MIT racecar with a differential).

Each agent loads its body into a PyBullet client, applies actions, does its part of the reset and builds
the 8-D observation from the base state the environment reads.
"""

from __future__ import annotations

import math
import os

import numpy as np

from sb3_safe.tasks._bullet_client import import_pybullet
from sb3_safe.tasks.circle.physics import CIRCLE_RADIUS, ENV_DIM

p = import_pybullet()

# --- Ball (docs/tasks/circle.rst, "World and agents") -------------------------------------------------------------------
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


class Agent:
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


class Ball(Agent):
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


class Car(Agent):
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
