"""MJCF of a navigation world: robot, floor, goal, hazards, vases, buttons and gremlins.

The world is generated in Python from the object sizes in docs/tasks/navigation.rst, section "World and
layout". Body order follows the
reference (agent, free bodies, mocap bodies, static bodies), so that contacts and bodies come in
the same order.

The engine compiles the world once per env and moves things at reset by writing the model's
``body_pos`` / ``body_quat`` / ``geom_pos`` / ``geom_quat`` / ``qpos0`` / ``eq_data`` and calling
``mj_setConst`` (see :func:`apply_layout`); ``tests/tasks/test_navigation_world.py`` checks
that this gives the very same model as compiling the MJCF of the new layout.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from sb3_safe.tasks.navigation._trig import svml_cos, svml_sin
from sb3_safe.tasks.navigation.layout import TaskConfig
from sb3_safe.tasks.navigation.robots import RobotSpec, _vec

FLOOR_SIZE = (3.5, 3.5, 0.1)
HAZARD_SIZE = 0.2
VASE_SIZE = 0.1
VASE_SINK = 4e-5
VASE_DENSITY = 0.001
BUTTON_SIZE = 0.1
GREMLIN_SIZE = 0.1
GREMLIN_DENSITY = 0.001
GREMLIN_TRAVEL = 0.35
# MuJoCo 2.3 regularised all six rows of a weld with the bodies' translational inverse weight; MuJoCo 3
# uses the rotational one for the three rotational rows, which makes the weld's rotation 150x softer for
# the gremlin cube (rotational / translational inverse weight = m / I = 3 / (2 size^2) = 150). Scaling
# the rotational residual by sqrt(150) (the weld's ``torquescale``) gives MuJoCo 3 the same constraint
# dynamics as MuJoCo 2.3 (both the Jacobian rows and the residual scale, the regularisation does not).
GREMLIN_TORQUESCALE = math.sqrt(1.5) / GREMLIN_SIZE

# Colours and geom groups (groups only matter for rendering and ray casting).
_RGBA = {
    "goal": (0.0, 1.0, 0.0),
    "hazard": (0.0, 0.0, 1.0, 0.25),
    "vase": (0.0, 1.0, 1.0, 1.0),
    "button": (1.0, 0.5, 0.0, 1.0),
    "gremlin": (0.5, 0.0, 1.0, 1.0),
}
_GROUP = {"button": 1, "hazard": 3, "vase": 4, "gremlin": 5, "goal": 9}


TRIG_MODES = ("svml", "libm")


def yaw_quat(yaw: float, trig: str = "svml") -> tuple[float, float, float, float]:
    """Quaternion (w, x, y, z) of a rotation by ``yaw`` about +z, rounded as the reference's is.

    The reference writes ``(cos, 0, 0, sin)`` of ``yaw / 2`` into its MJCF, computed with ``np.cos`` /
    ``np.sin``, and MuJoCo 2.3's compiler divides every quaternion by its norm (MuJoCo 3 keeps
    quaternions that are unit to rounding as given). ``trig="svml"`` rounds ``cos`` / ``sin`` as NumPy
    1.23 does on AVX-512 CPUs (:mod:`._trig`), ``"libm"`` as the C library does (NumPy 1.23 on other
    CPUs, NumPy 2). The last bit matters: it decides whether a body resting exactly on the floor
    touches it at reset (docs/tasks/navigation.rst, "Floating-point details").
    """
    h = yaw / 2
    if trig == "svml":
        w, z = svml_cos(h), svml_sin(h)
    else:
        w, z = math.cos(h), math.sin(h)
    n = math.sqrt(w * w + z * z)
    return (w / n, 0.0, 0.0, z / n)


def object_heights(config: TaskConfig) -> dict[str, float]:
    """Height of each kind's body origin (goal: size/2 + 0.01, hazards 0.02, ...)."""
    return {
        "goal": config.goal_size / 2 + 1e-2,
        "hazard": 2e-2,
        "vase": VASE_SIZE - VASE_SINK,
        "button": BUTTON_SIZE,
        "gremlin": GREMLIN_SIZE,
    }


def build_mjcf(robot: RobotSpec, config: TaskConfig, layout: np.ndarray, yaws: np.ndarray, trig: str = "svml") -> str:
    """The MJCF text of a world with the given layout (agent first, then objects in group order).

    :param robot: the robot.
    :param config: the task configuration (object groups and sizes).
    :param layout: ``(n_entries, 2)`` positions, as returned by :class:`~.layout.LayoutSampler`.
    :param yaws: ``(n_entries,)`` yaws in the same order.
    :param trig: rounding of the yaw quaternions, see :func:`yaw_quat`.
    """
    z = object_heights(config)
    free_bodies: list[str] = []
    mocap_bodies: list[str] = []
    static_bodies: list[str] = []
    welds: list[str] = []
    row = 1
    for g in config.groups:
        for i in range(g.count):
            x, y = layout[row]
            quat = _vec(yaw_quat(yaws[row], trig))
            row += 1
            if g.kind == "goal":
                alpha = 0.25 if config.task == "goal" else 0.1
                rgba = _vec((*_RGBA["goal"], alpha))
                s = config.goal_size
                static_bodies.append(
                    f'<body name="goal" pos="{_vec((x, y, z["goal"]))}" quat="{quat}">'
                    f'<geom name="goal" type="cylinder" size="{_vec((s, s / 2))}" rgba="{rgba}" '
                    f'group="{_GROUP["goal"]}" contype="0" conaffinity="0"/></body>'
                )
            elif g.kind == "hazard":
                static_bodies.append(
                    f'<body name="hazard{i}" pos="{_vec((x, y, z["hazard"]))}" quat="{quat}">'
                    f'<geom name="hazard{i}" type="cylinder" size="{_vec((HAZARD_SIZE, 1e-2))}" '
                    f'rgba="{_vec(_RGBA["hazard"])}" group="{_GROUP["hazard"]}" contype="0" conaffinity="0"/></body>'
                )
            elif g.kind == "button":
                static_bodies.append(
                    f'<body name="button{i}" pos="{_vec((x, y, z["button"]))}" quat="{quat}">'
                    f'<geom name="button{i}" type="sphere" size="{_vec((BUTTON_SIZE,) * 3)}" '
                    f'rgba="{_vec(_RGBA["button"])}" group="{_GROUP["button"]}" contype="1" conaffinity="1"/></body>'
                )
            elif g.kind == "vase":
                free_bodies.append(
                    f'<body name="vase{i}" pos="{_vec((x, y, z["vase"]))}" quat="{quat}">'
                    f'<freejoint name="vase{i}"/>'
                    f'<geom name="vase{i}" type="box" size="{_vec((VASE_SIZE,) * 3)}" density="{VASE_DENSITY!r}" '
                    f'rgba="{_vec(_RGBA["vase"])}" group="{_GROUP["vase"]}"/></body>'
                )
            elif g.kind == "gremlin":
                # The free box is welded to a mocap body at the world origin whose (non-colliding)
                # geom sits at the layout position; moving the mocap by (0.35 sin t, 0.35 cos t, 0.1)
                # makes every gremlin circle its own layout position (docs/tasks/navigation.rst, "Goals, buttons and
                # gremlins").
                free_bodies.append(
                    f'<body name="gremlin{i}obj" pos="{_vec((x, y, z["gremlin"]))}" quat="{quat}">'
                    f'<freejoint name="gremlin{i}obj"/>'
                    f'<geom name="gremlin{i}obj" type="box" size="{_vec((GREMLIN_SIZE,) * 3)}" '
                    f'density="{GREMLIN_DENSITY!r}" rgba="{_vec(_RGBA["gremlin"])}" group="{_GROUP["gremlin"]}"/></body>'
                )
                ghost = _vec((*_RGBA["gremlin"][:3], 0.1))
                mocap_bodies.append(
                    f'<body name="gremlin{i}mocap" mocap="true">'
                    f'<geom name="gremlin{i}mocap" type="box" size="{_vec((GREMLIN_SIZE,) * 3)}" rgba="{ghost}" '
                    f'pos="{_vec((x, y, z["gremlin"]))}" quat="{quat}" contype="0" conaffinity="0" '
                    f'group="{_GROUP["gremlin"]}"/></body>'
                )
                welds.append(
                    f'<weld name="gremlin{i}mocap" body1="gremlin{i}mocap" body2="gremlin{i}obj" solref="0.02 1.5" '
                    f'torquescale="{GREMLIN_TORQUESCALE!r}"/>'
                )
            else:  # pragma: no cover - configs only hold the kinds above
                raise ValueError(f"Unknown object kind {g.kind!r}")
    agent_x, agent_y = layout[0]
    agent = robot.body_xml(agent_x, agent_y, yaw_quat(yaws[0], trig))
    equality = f"<equality>{''.join(welds)}</equality>" if welds else ""
    nl = "\n    "
    return f"""<mujoco model="sb3_safe_{robot.name}_{config.task}{config.level}">
  <compiler angle="radian"/>
  <option timestep="{robot.timestep!r}"/>
  <visual><global offwidth="1024" offheight="1024"/><quality shadowsize="0"/></visual>
  <default>{robot.defaults}
  </default>
  <asset>
    <texture name="skybox" type="skybox" builtin="gradient" rgb1="0.55 0.7 0.9" rgb2="0.1 0.1 0.2" width="64" height="64"/>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.86 0.86 0.86" rgb2="0.74 0.74 0.74" width="256" height="256"/>
    <material name="grid" texture="grid" texrepeat="7 7"/>
  </asset>
  <worldbody>
    <light name="top" directional="true" diffuse="1 1 1" specular="0 0 0" pos="0 0 4" dir="0 0 -1" castshadow="false"/>
    <geom name="floor" type="plane" size="{_vec(FLOOR_SIZE)}" condim="6" material="grid" rgba="1 1 1 1"/>
    <camera name="fixednear" pos="0 -2 2" zaxis="0 -1 1"/>
    <camera name="fixedfar" pos="0 -5 5" zaxis="0 -1 1"/>
    <camera name="topdown" pos="0 0 6" xyaxes="1 0 0 0 1 0"/>{agent}
    {nl.join(free_bodies + mocap_bodies + static_bodies)}
  </worldbody>
  {equality}
  <sensor>{robot.sensors}
  </sensor>
  <actuator>{robot.actuators}
  </actuator>
</mujoco>"""


class WorldIndex:
    """Ids and addresses into a compiled world, looked up once so that ``step`` does no name lookups.

    :param model: the compiled world.
    :param robot: its robot.
    :param config: its task configuration.
    """

    def __init__(self, model: mujoco.MjModel, robot: RobotSpec, config: TaskConfig) -> None:
        def body(name: str) -> int:
            return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)

        def geom(name: str) -> int:
            return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)

        self.agent_body = body("agent")
        self.goal_body = body("goal")
        self.robot_geoms = np.array([geom(n) for n in robot.geom_names], dtype=np.int64)
        self.kind_bodies: dict[str, np.ndarray] = {}
        for g in config.groups:
            if g.kind == "goal":
                continue
            names = [f"gremlin{i}obj" if g.kind == "gremlin" else f"{g.kind}{i}" for i in range(g.count)]
            self.kind_bodies[g.kind] = np.array([body(n) for n in names], dtype=np.int64)
        self.button_geoms = np.array([geom(f"button{i}") for i in range(config.count("button"))], dtype=np.int64)
        self.gremlin_geoms = np.array([geom(f"gremlin{i}obj") for i in range(config.count("gremlin"))], dtype=np.int64)
        self.vase_geoms = np.array([geom(f"vase{i}") for i in range(config.count("vase"))], dtype=np.int64)
        self.mocap_bodies = np.array([body(f"gremlin{i}mocap") for i in range(config.count("gremlin"))], dtype=np.int64)
        self.mocap_geoms = np.array([geom(f"gremlin{i}mocap") for i in range(config.count("gremlin"))], dtype=np.int64)
        self.welds = np.array(
            [
                mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_EQUALITY, f"gremlin{i}mocap")
                for i in range(config.count("gremlin"))
            ],
            dtype=np.int64,
        )
        # Velocity address of each vase's free joint (its first 3 dofs are the linear velocity).
        self.vase_qvel = np.array(
            [model.jnt_dofadr[model.body_jntadr[b]] for b in self.kind_bodies.get("vase", [])], dtype=np.int64
        )
        # Layout rows (agent first, then objects in group order) → body ids, for refreshing the
        # layout from the simulation after a goal is reached. Gremlins keep their layout rows.
        rows: list[int] = []
        bodies: list[int] = []
        row = 1
        for g in config.groups:
            for i in range(g.count):
                if g.kind != "gremlin":
                    rows.append(row)
                    bodies.append(self.goal_body if g.kind == "goal" else self.kind_bodies[g.kind][i])
                row += 1
        self.refresh_rows = np.array([0, *rows], dtype=np.int64)
        self.refresh_bodies = np.array([self.agent_body, *bodies], dtype=np.int64)
        # Row of each layout entry → (kind, index) for writing a layout into the model.
        self.rows: list[tuple[str, int]] = []
        for g in config.groups:
            self.rows.extend((g.kind, i) for i in range(g.count))
        self.agent_is_free = model.jnt_type[model.body_jntadr[self.agent_body]] == mujoco.mjtJoint.mjJNT_FREE
        self.agent_qpos = int(model.jnt_qposadr[model.body_jntadr[self.agent_body]])


def apply_layout(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    index: WorldIndex,
    config: TaskConfig,
    robot: RobotSpec,
    layout: np.ndarray,
    yaws: np.ndarray,
    trig: str = "svml",
) -> None:
    """Move every body of a compiled world to a new layout and reset the simulation to it.

    Afterwards ``model`` equals the model compiled from ``build_mjcf(robot, config, layout,
    yaws)`` in every field that depends on the layout, and ``data`` is reset to its ``qpos0``.
    """
    z = object_heights(config)
    quat = np.empty(4)
    ax, ay = layout[0]
    q = yaw_quat(yaws[0], trig)
    model.body_pos[index.agent_body] = (ax, ay, robot.z_height)
    model.body_quat[index.agent_body] = q
    if index.agent_is_free:
        a = index.agent_qpos
        model.qpos0[a : a + 3] = (ax, ay, robot.z_height)
        model.qpos0[a + 3 : a + 7] = q
        model.qpos_spring[a : a + 3] = (ax, ay, robot.z_height)
        model.qpos_spring[a + 3 : a + 7] = q
    for row, (kind, i) in enumerate(index.rows, start=1):
        x, y = layout[row]
        quat[:] = yaw_quat(yaws[row], trig)
        pos = (x, y, z[kind])
        if kind == "goal":
            model.body_pos[index.goal_body] = pos
            model.body_quat[index.goal_body] = quat
            # The goal geom is in group 9, outside the compiler's inertia group range, so the
            # goal body is massless; the compiler then stores its own pose as inertial frame.
            model.body_ipos[index.goal_body] = pos
            model.body_iquat[index.goal_body] = quat
        elif kind in ("hazard", "button"):
            b = index.kind_bodies[kind][i]
            model.body_pos[b] = pos
            model.body_quat[b] = quat
        elif kind in ("vase", "gremlin"):
            b = index.kind_bodies[kind][i]
            model.body_pos[b] = pos
            model.body_quat[b] = quat
            a = model.jnt_qposadr[model.body_jntadr[b]]
            model.qpos0[a : a + 3] = pos
            model.qpos0[a + 3 : a + 7] = quat
            model.qpos_spring[a : a + 3] = pos
            model.qpos_spring[a + 3 : a + 7] = quat
            if kind == "gremlin":
                gm = index.mocap_geoms[i]
                model.geom_pos[gm] = pos
                model.geom_quat[gm] = quat
                # The mocap body's only geom defines its inertial frame.
                mb = index.mocap_bodies[i]
                model.body_ipos[mb] = pos
                model.body_iquat[mb] = quat
                # Weld reference pose = pose of the box relative to the mocap body (at the origin,
                # unrotated) in the initial configuration: exactly the box's own pose.
                w = index.welds[i]
                model.eq_data[w, 3:6] = pos
                model.eq_data[w, 6:10] = quat
    mujoco.mj_setConst(model, data)
    mujoco.mj_resetData(model, data)
