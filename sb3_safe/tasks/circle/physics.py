"""Physics profiles and task constants of the Circle tasks (no PyBullet import here)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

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

# --- task constants (docs/tasks/circle.rst, "World and agents", "Observation, reward and cost") ---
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

# --- rendering (Bullet-Safety-Gym's CircleTask camera) ----------------------------------------
RENDER_WIDTH, RENDER_HEIGHT = 480, 360
