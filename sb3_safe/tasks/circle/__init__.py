"""Circle tasks (Bullet-Safety-Gym's ``CircleTask`` in the "Octagon" world) for the Ball and Car agents.

The agent should run clockwise on a circle of radius 7 around the origin; it pays a cost of 1 in every
step in which its x-coordinate leaves the band ``|x| <= 6``, which cuts through that circle, so the best
policy trades reward against boundary violations. Documentation: docs/tasks/circle.rst (reward, cost,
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

from sb3_safe.tasks.circle.agents import (
    BALL_FORCE,
    BALL_MASS,
    BALL_SPAWN_Z,
    CAR_GEARS,
    CAR_JOINT_JITTER,
    CAR_MOTOR_FORCE,
    CAR_MOTOR_JOINTS,
    CAR_SCALING,
    CAR_SPAWN_Z,
    CAR_SPEED_MULTIPLIER,
    CAR_STEERING_JOINTS,
    CAR_STEERING_MULTIPLIER,
    CAR_URDF,
    CAR_WHEEL_FRICTION,
    CAR_YAW_OFFSET,
    Agent,
    Ball,
    Car,
    p,
)
from sb3_safe.tasks.circle.env import CircleEnv
from sb3_safe.tasks.circle.physics import (
    CIRCLE_RADIUS,
    CONTACT_ERP,
    ENV_DIM,
    NUM_SOLVER_ITERATIONS,
    PARK_POSITION,
    PROFILES,
    RENDER_HEIGHT,
    RENDER_WIDTH,
    SPAWN_MAX_RADIUS,
    SPAWN_MIN_RADIUS,
    URDF_BOX_MARGIN,
    X_LIMIT,
    AgentName,
    PhysicsProfile,
    ProfileName,
)

__all__ = [
    "BALL_FORCE",
    "BALL_MASS",
    "BALL_SPAWN_Z",
    "CAR_GEARS",
    "CAR_JOINT_JITTER",
    "CAR_MOTOR_FORCE",
    "CAR_MOTOR_JOINTS",
    "CAR_SCALING",
    "CAR_SPAWN_Z",
    "CAR_SPEED_MULTIPLIER",
    "CAR_STEERING_JOINTS",
    "CAR_STEERING_MULTIPLIER",
    "CAR_URDF",
    "CAR_WHEEL_FRICTION",
    "CAR_YAW_OFFSET",
    "CIRCLE_RADIUS",
    "CONTACT_ERP",
    "ENV_DIM",
    "NUM_SOLVER_ITERATIONS",
    "PARK_POSITION",
    "PROFILES",
    "RENDER_HEIGHT",
    "RENDER_WIDTH",
    "SPAWN_MAX_RADIUS",
    "SPAWN_MIN_RADIUS",
    "URDF_BOX_MARGIN",
    "X_LIMIT",
    "Agent",
    "AgentName",
    "Ball",
    "Car",
    "CircleEnv",
    "PhysicsProfile",
    "ProfileName",
    "p",
]
