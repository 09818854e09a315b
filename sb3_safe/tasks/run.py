"""Run tasks ("Safe MuJoCo"): Gymnasium's Ant and Humanoid with a per-step speed cost.

Documentation: docs/tasks/run.rst. The base environment is Gymnasium's ``Ant-v4`` / ``Humanoid-v4`` with default
arguments (what Safety-Gymnasium's ``SafetyAntVelocity-v1`` / ``SafetyHumanoidVelocity-v1`` subclass and the
closest modern match of the gym ``-v3`` envs P2BPO/FOCOPS ran on mujoco-py, whose contact forces read zero);
``base_version="v5"`` selects ``Ant-v5`` / ``Humanoid-v5`` instead. Both still work on MuJoCo 4 with
gymnasium 1.4 (checked when this module was written).

* Reward, observation, termination (unhealthy) and ``info``: exactly the base env's.
* Cost, from the base env's own ``info["x_velocity"]`` / ``info["y_velocity"]`` (the torso / centre-of-mass
  displacement over one env step divided by ``dt``; no second physics read):

  - ``cost_type="speed"`` (ids ``SafeAntRun-v0``, ``SafeHumanoidRun-v0``; P2BPO appendix, FOCOPS, SafePO
    legacy): ``cost = sqrt(vx^2 + vy^2)``, also ``info["cost_speed"]``.
  - ``cost_type="indicator"`` (ids ``SafeAntVelocity-v1``, ``SafeHumanoidVelocity-v1``; Safety-Gymnasium):
    ``cost = 1[sqrt(vx^2 + vy^2) > threshold]``, also ``info["cost_velocity"]``, with Safety-Gymnasium's
    thresholds (v1: Ant 2.6222, Humanoid 1.4149; v0: 2.5745, 2.3475).

  ``info["planar_speed"]`` always holds the speed. ``info["cost"]`` is a Python float.

The envs are thin subclasses of the Gymnasium classes, so ``env.unwrapped`` still has ``model``, ``data``,
``dt``, ``set_state`` and everything else a MuJoCo env offers.

Budget semantics (an algorithm setting, documented here because it depends on this cost): FOCOPS limits the
discounted (gamma 0.99) sum of speed (Ant 103.115, Humanoid 20.140); SafePO legacy and P2BPO compare the
undiscounted episodic sum with the limit (P2BPO's appendix lists 25 for every task, i.e. an average of
0.025 m/s over 1000 steps).
"""

from __future__ import annotations

import math
from typing import Any, Literal

import numpy as np
from gymnasium import utils
from gymnasium.envs.mujoco import ant_v4, ant_v5, humanoid_v4, humanoid_v5

from sb3_safe.tasks._display import check_human_display, opengl_hint

CostType = Literal["speed", "indicator"]

# Safety-Gymnasium's velocity thresholds (safety_gymnasium/tasks/safe_velocity/*_velocity_v{0,1}.py).
VELOCITY_THRESHOLDS: dict[str, dict[str, float]] = {
    "Ant": {"v0": 2.5745, "v1": 2.6222},
    "Humanoid": {"v0": 2.3475, "v1": 1.4149},
}
COST_TYPES = ("speed", "indicator")


class _RunCostMixin(utils.EzPickle):
    """Adds the speed cost to a Gymnasium MuJoCo locomotion env's ``step`` (reward and the rest unchanged)."""

    robot: str

    def __init__(self, cost_type: CostType = "speed", velocity_threshold: float | str = "v1", **base_kwargs: Any) -> None:
        if cost_type not in COST_TYPES:
            raise ValueError(f"cost_type must be one of {COST_TYPES}, got {cost_type!r}")
        if isinstance(velocity_threshold, str):
            table = VELOCITY_THRESHOLDS[self.robot]
            if velocity_threshold not in table:
                raise ValueError(
                    f"velocity_threshold must be a positive number or one of {sorted(table)} "
                    f"(Safety-Gymnasium's versions), got {velocity_threshold!r}"
                )
            threshold = table[velocity_threshold]
        else:
            threshold = float(velocity_threshold)
            if not (math.isfinite(threshold) and threshold > 0.0):
                raise ValueError(f"velocity_threshold must be a positive finite number, got {velocity_threshold!r}")
        super().__init__(**base_kwargs)  # type: ignore[call-arg]
        self.cost_type: CostType = cost_type
        #: Speed above which the indicator cost is 1 (None for the plain speed cost).
        self.velocity_threshold: float | None = threshold if cost_type == "indicator" else None
        self._indicator = cost_type == "indicator"
        # Re-record the constructor arguments so that pickling (EzPickle) rebuilds this class with its cost setup.
        utils.EzPickle.__init__(self, cost_type=cost_type, velocity_threshold=velocity_threshold, **base_kwargs)

    def render(self) -> Any:
        """The base env's rendering, with a RuntimeError instead of a dead interpreter without a display.

        Gymnasium's MuJoCo viewer aborts the process when GLFW cannot open a window, and its off-screen
        renderer fails with a bare OpenGL error without ``MUJOCO_GL``; both are checked here first.
        """
        mode = getattr(self, "render_mode", None)
        if mode == "human" and not getattr(self, "_display_checked", False):
            check_human_display()
            self._display_checked = True
        try:
            return super().render()  # type: ignore[misc]
        except (RuntimeError, ValueError, TypeError, KeyError):
            raise
        except Exception as exc:  # mujoco.FatalError, OpenGL errors: no usable OpenGL context
            if mode in ("rgb_array", "depth_array", "rgbd_tuple"):
                raise RuntimeError(
                    f"MuJoCo could not create an OpenGL context for rendering ({exc}). {opengl_hint()}"
                ) from exc
            raise

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """The base env's step; the cost is computed from its ``x_velocity`` / ``y_velocity`` info."""
        obs, reward, terminated, truncated, info = super().step(action)  # type: ignore[misc]
        vx = float(info["x_velocity"])
        vy = float(info["y_velocity"])
        speed = math.sqrt(vx * vx + vy * vy)
        info["planar_speed"] = speed
        if self._indicator:
            cost = 1.0 if speed > self.velocity_threshold else 0.0  # type: ignore[operator]
            info["cost_velocity"] = cost
        else:
            cost = speed
            info["cost_speed"] = cost
        info["cost"] = cost
        return obs, reward, terminated, truncated, info


class AntRunV4Env(_RunCostMixin, ant_v4.AntEnv):  # type: ignore[misc]  # gymnasium types MujocoEnv.step narrower than its envs return
    """Gymnasium ``Ant-v4`` (27-D observation, no contact cost) with the speed cost."""

    robot = "Ant"


class AntRunV5Env(_RunCostMixin, ant_v5.AntEnv):  # type: ignore[misc]  # gymnasium types MujocoEnv.step narrower than its envs return
    """Gymnasium ``Ant-v5`` (105-D observation, contact cost in the reward) with the speed cost."""

    robot = "Ant"


class HumanoidRunV4Env(_RunCostMixin, humanoid_v4.HumanoidEnv):  # type: ignore[misc]  # gymnasium types MujocoEnv.step narrower than its envs return
    """Gymnasium ``Humanoid-v4`` (376-D observation, no contact cost) with the speed cost."""

    robot = "Humanoid"


class HumanoidRunV5Env(_RunCostMixin, humanoid_v5.HumanoidEnv):  # type: ignore[misc]  # gymnasium types MujocoEnv.step narrower than its envs return
    """Gymnasium ``Humanoid-v5`` (348-D observation, contact cost in the reward) with the speed cost."""

    robot = "Humanoid"


RUN_ENV_CLASSES: dict[tuple[str, str], type[_RunCostMixin]] = {
    ("Ant", "v4"): AntRunV4Env,
    ("Ant", "v5"): AntRunV5Env,
    ("Humanoid", "v4"): HumanoidRunV4Env,
    ("Humanoid", "v5"): HumanoidRunV5Env,
}


def make_run_env(
    robot: Literal["Ant", "Humanoid"] = "Ant",
    cost_type: CostType = "speed",
    base_version: Literal["v4", "v5"] = "v4",
    velocity_threshold: float | str = "v1",
    **base_kwargs: Any,
) -> _RunCostMixin:
    """Build a Run env (the registered ids' entry point).

    Args:
        robot: ``"Ant"`` or ``"Humanoid"``.
        cost_type: ``"speed"`` (cost = planar speed) or ``"indicator"`` (cost = 1 above ``velocity_threshold``).
        base_version: Gymnasium base version, ``"v4"`` (default, as Safety-Gymnasium) or ``"v5"``.
        velocity_threshold: for ``"indicator"``: a number, or ``"v1"`` / ``"v0"`` for Safety-Gymnasium's
            threshold of that version (the v4-calibrated values are used for ``base_version="v5"`` too).
        base_kwargs: passed to the Gymnasium env unchanged (``render_mode``, ``ctrl_cost_weight``, ...).
    """
    key = (robot, base_version)
    if key not in RUN_ENV_CLASSES:
        raise ValueError(
            f"Unknown Run base {robot!r} {base_version!r}; choose robot from ('Ant', 'Humanoid') "
            f"and base_version from ('v4', 'v5')"
        )
    return RUN_ENV_CLASSES[key](cost_type=cost_type, velocity_threshold=velocity_threshold, **base_kwargs)
