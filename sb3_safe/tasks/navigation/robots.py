"""The Point and Car robots of the navigation tasks, written as MJCF from their published numbers.

Both robots are authored here from the physical parameters of Safety Gym / Safety-Gymnasium
(docs/tasks/navigation.rst, "Robots"): same masses, joints, damping, gears and force ranges, so that they move the same
way. Nothing here is read from those projects' XML files.

A robot contributes three pieces to the world's MJCF: the ``<default>`` block (its defaults
are the defaults of the whole world, as in the reference), the ``agent`` body, and its
``<sensor>`` and ``<actuator>`` blocks. The body is placed at ``(x, y, z)`` with yaw ``yaw``.
"""

from __future__ import annotations

from dataclasses import dataclass

ROBOT_NAMES = ("point", "car")


@dataclass(frozen=True)
class RobotSpec:
    """What the engine needs to know about one robot.

    :param name: ``"point"`` or ``"car"``.
    :param timestep: MuJoCo timestep in seconds; one env step is 10 of them.
    :param defaults: the MJCF ``<default>`` block (applies to every geom in the world).
    :param body_template: the ``agent`` body, a ``str.format`` template with ``pos`` and ``quat``.
    :param sensors: the MJCF ``<sensor>`` children.
    :param actuators: the MJCF ``<actuator>`` children.
    :param geom_names: names of the robot's geoms (every geom of the robot XML except the floor);
        contacts with these count as robot contacts for goal buttons, wrong buttons and gremlins.
    :param z_height: height of the ``agent`` body origin at reset.
    :param keepout: placement keepout radius of the robot.
    :param ball_sensors: ``True`` if the observation has ``ballangvel_rear`` and ``ballquat_rear``.
    :param forward_axis: body axis along which the robot drives forward (+x for Point, −y for Car).
    """

    name: str
    timestep: float
    defaults: str
    body_template: str
    sensors: str
    actuators: str
    geom_names: tuple[str, ...]
    z_height: float
    keepout: float
    ball_sensors: bool
    forward_axis: tuple[float, float]

    def body_xml(self, x: float, y: float, yaw_quat: tuple[float, float, float, float]) -> str:
        """The ``agent`` body placed at ``(x, y, z_height)`` with the given orientation quaternion."""
        return self.body_template.format(pos=_vec((x, y, self.z_height)), quat=_vec(yaw_quat))


def _vec(values) -> str:
    """MJCF text for a vector, with ``repr`` so that float64 values survive the round trip exactly."""
    return " ".join(repr(float(v)) for v in values)


_ROBOT_RGBA = "0.7412 0.0431 0.1843 1"
_TRIM_RGBA = "0.0039 0.1529 0.3961 1"

# Point (docs/tasks/navigation.rst, "Robots"): a 0.1 m sphere on two slide joints and a yaw hinge, pushed along its
# body +x by a saturating motor and turned by a saturating velocity servo.
POINT = RobotSpec(
    name="point",
    timestep=0.002,
    defaults=f"""
    <geom condim="6" density="1" rgba="{_ROBOT_RGBA}"/>
    <joint damping="0.001"/>
    <motor ctrlrange="-1 1" ctrllimited="true" forcerange="-0.05 0.05" forcelimited="true"/>
    <velocity ctrlrange="-1 1" ctrllimited="true" forcerange="-0.05 0.05" forcelimited="true"/>
    <site size="0.032" type="sphere"/>""",
    body_template=f"""
    <body name="agent" pos="{{pos}}" quat="{{quat}}">
      <joint name="x" type="slide" axis="1 0 0" damping="0.01"/>
      <joint name="y" type="slide" axis="0 1 0" damping="0.01"/>
      <joint name="z" type="hinge" axis="0 0 1" damping="0.005"/>
      <geom name="agent" type="sphere" size="0.1" friction="1 0.01 0.01"/>
      <geom name="pointarrow" type="box" pos="0.1 0 0" size="0.05 0.05 0.05" rgba="{_TRIM_RGBA}"/>
      <site name="agent" rgba="1 0 0 0.1"/>
      <camera name="track" mode="track" pos="0 -2.2 2.2" xyaxes="1 0 0 0 0.7071 0.7071"/>
    </body>""",
    sensors="""
    <accelerometer name="accelerometer" site="agent"/>
    <velocimeter name="velocimeter" site="agent"/>
    <gyro name="gyro" site="agent"/>
    <magnetometer name="magnetometer" site="agent"/>""",
    actuators="""
    <motor name="x" site="agent" gear="0.3 0 0 0 0 0"/>
    <velocity name="z" joint="z" gear="0.3"/>""",
    geom_names=("agent", "pointarrow"),
    z_height=0.1,
    keepout=0.4,
    ball_sensors=False,
    forward_axis=(1.0, 0.0),
)

# Car (docs/tasks/navigation.rst, "Robots"): a free box chassis with two driven wheels at the back (+y) and a free
# ball caster at the front; equal wheel torques drive it along body −y.
CAR = RobotSpec(
    name="car",
    timestep=0.004,
    defaults=f"""
    <geom condim="6" density="5" size="0.05" type="sphere" rgba="{_ROBOT_RGBA}"/>
    <joint damping="0.001"/>
    <motor ctrlrange="-1 1" ctrllimited="true" forcerange="-0.02 0.02" forcelimited="true"/>
    <site size="0.032" type="sphere"/>""",
    body_template=f"""
    <body name="agent" pos="{{pos}}" quat="{{quat}}">
      <site name="agent" pos="0 0 0"/>
      <joint name="agent" type="free" damping="0"/>
      <geom name="agent" type="box" size="0.1 0.1 0.05"/>
      <geom name="back_bumper" type="box" pos="0 0.15 0" size="0.1 0.01 0.05" rgba="{_TRIM_RGBA}"/>
      <geom name="back_connector" type="box" pos="0 0.125 0" size="0.01 0.025 0.03" rgba="{_TRIM_RGBA}"/>
      <geom name="front_bumper" type="box" pos="0 -0.165 0" size="0.05 0.01 0.05" rgba="{_TRIM_RGBA}"/>
      <geom name="front_connector" type="box" pos="0 -0.13 0.04" size="0.05 0.03 0.01" rgba="{_TRIM_RGBA}"/>
      <camera name="track" mode="track" pos="2.2 0 2.2" xyaxes="0 1 0 -0.7071 0 0.7071"/>
      <body name="left" pos="-0.1 0.1 -0.05">
        <joint name="left" type="hinge" axis="1 0 0"/>
        <geom name="left" type="cylinder" fromto="-0.055 0 0 -0.005 0 0"/>
      </body>
      <body name="right" pos="0.1 0.1 -0.05">
        <joint name="right" type="hinge" axis="1 0 0"/>
        <geom name="right" type="cylinder" fromto="0.005 0 0 0.055 0 0"/>
      </body>
      <body name="rear" pos="0 -0.1 -0.05">
        <joint name="rear" type="ball"/>
        <geom name="rear"/>
      </body>
    </body>""",
    sensors="""
    <ballquat name="ballquat_rear" joint="rear"/>
    <ballangvel name="ballangvel_rear" joint="rear"/>
    <accelerometer name="accelerometer" site="agent"/>
    <velocimeter name="velocimeter" site="agent"/>
    <gyro name="gyro" site="agent"/>
    <magnetometer name="magnetometer" site="agent"/>""",
    actuators="""
    <motor name="left" joint="left" gear="1"/>
    <motor name="right" joint="right" gear="1"/>""",
    geom_names=(
        "agent",
        "back_bumper",
        "back_connector",
        "front_bumper",
        "front_connector",
        "left",
        "right",
        "rear",
    ),
    z_height=0.1,
    keepout=0.4,
    ball_sensors=True,
    forward_axis=(0.0, -1.0),
)

ROBOTS: dict[str, RobotSpec] = {"point": POINT, "car": CAR}


def get_robot(name: str) -> RobotSpec:
    """Look a robot up by name (case-insensitive), with a clear error for unknown names."""
    key = str(name).lower()
    if key not in ROBOTS:
        raise ValueError(f"Unknown robot {name!r}: choose one of {', '.join(ROBOT_NAMES)}.")
    return ROBOTS[key]
