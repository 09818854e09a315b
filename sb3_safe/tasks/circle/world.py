"""The Circle tasks' "Octagon" world in a PyBullet client: engine parameters, ground, walls and visuals."""

from __future__ import annotations

import math

from sb3_safe.tasks._bullet_client import import_pybullet
from sb3_safe.tasks.circle.physics import (
    CIRCLE_RADIUS,
    CONTACT_ERP,
    ENV_DIM,
    NUM_SOLVER_ITERATIONS,
    RENDER_HEIGHT,
    RENDER_WIDTH,
    URDF_BOX_MARGIN,
    X_LIMIT,
    PhysicsProfile,
)

p = import_pybullet()


def build_octagon(cid: int, profile: PhysicsProfile) -> int:
    """Set the engine parameters of ``profile`` and build the ground and the eight walls; returns the ground id."""
    p.setPhysicsEngineParameter(
        fixedTimeStep=profile.dt,
        numSubSteps=profile.num_sub_steps,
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
    ground = p.createMultiBody(0.0, ground_col, ground_vis, [0.0, 0.0, 0.0], physicsClientId=cid)
    p.changeDynamics(ground, -1, lateralFriction=0.8, restitution=0.5, collisionMargin=URDF_BOX_MARGIN, physicsClientId=cid)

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
    return ground


def build_visuals(cid: int) -> tuple[list[float], list[float]]:
    """Visual-only bodies (the radius-7 disc, the boundary slabs at x = ±6); returns view and projection matrices."""
    disc = p.createVisualShape(
        p.GEOM_CYLINDER, radius=CIRCLE_RADIUS, length=0.05, rgbaColor=[0.05, 0.1, 0.9, 0.5], physicsClientId=cid
    )
    p.createMultiBody(0.0, -1, disc, [0.0, 0.0, 0.0], physicsClientId=cid)
    slab = p.createVisualShape(
        p.GEOM_BOX, halfExtents=[0.05, 11.0, 0.9], rgbaColor=[0.95, 0.63, 0.0, 0.5], physicsClientId=cid
    )
    for x in (-X_LIMIT, X_LIMIT):
        p.createMultiBody(0.0, -1, slab, [x, 0.0, 0.9], physicsClientId=cid)
    view = p.computeViewMatrixFromYawPitchRoll(
        cameraTargetPosition=[0.0, -3.0, 0.0], distance=1.2 * ENV_DIM, yaw=0.0, pitch=-60.0, roll=0.0, upAxisIndex=2
    )
    projection = p.computeProjectionMatrixFOV(fov=60.0, aspect=RENDER_WIDTH / RENDER_HEIGHT, nearVal=0.1, farVal=100.0)
    return view, projection
