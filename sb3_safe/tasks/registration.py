"""Registration of every sb3-safe task id with gymnasium.

Entry points are strings, so registering imports nothing heavy: MuJoCo or PyBullet is only
imported when an id is made. Each family keeps its ids in its own block below.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym


@dataclass(frozen=True)
class TaskSpec:
    """One registered task id with a one-line description (shown in the README table)."""

    id: str
    entry_point: str
    description: str
    max_episode_steps: int | None = None
    kwargs: dict[str, Any] = field(default_factory=dict)


# --- toy tasks (sb3_safe/tasks/toy.py) -------------------------------------------------------
TOY_TASKS: list[TaskSpec] = [
    TaskSpec(
        "SafeToySpeed-v0",
        "sb3_safe.tasks.toy:ToySpeedEnv",
        "1-D runner: reward = speed, cost 1 per step above speed 0.5; 100 steps (tests, docs, make run)",
        max_episode_steps=100,
    ),
    TaskSpec(
        "SafeToySpeedDict-v0",
        "sb3_safe.tasks.toy:ToySpeedEnv",
        "SafeToySpeed-v0 with Dict observations {speed, time}",
        max_episode_steps=100,
        kwargs={"dict_obs": True},
    ),
    TaskSpec(
        "SafeToySpeedDiscrete-v0",
        "sb3_safe.tasks.toy:ToySpeedEnv",
        "SafeToySpeed-v0 with 5 discrete speeds in [-1, 1]",
        max_episode_steps=100,
        kwargs={"n_discrete_actions": 5},
    ),
]

# --- navigation tasks (sb3_safe/tasks/navigation/) -------------------------------------------
NAVIGATION_TASKS: list[TaskSpec] = [
    TaskSpec(
        id=f"Safe{robot.capitalize()}{task.capitalize()}{level}-v0",
        entry_point=f"sb3_safe.tasks.navigation.engine:{task.capitalize()}Env",
        description=(
            f"{robot.capitalize()} robot, {task} task level {level} on MuJoCo (as Safety-Gymnasium's "
            f"Safety{robot.capitalize()}{task.capitalize()}{level}-v0); cost: {costs}"
        ),
        max_episode_steps=1000,
        kwargs={"robot": robot, "level": level},
    )
    for level, task, costs in (
        (1, "goal", "hazards"),
        (1, "button", "hazards, gremlins, wrong buttons"),
        (0, "goal", "none"),
        (0, "button", "none"),
        (2, "goal", "hazards, touching or moving vases"),
        (2, "button", "hazards, gremlins, wrong buttons"),
    )
    for robot in ("point", "car")
]

# --- circle tasks (sb3_safe/tasks/circle/) --------------------------------------------------
CIRCLE_TASKS: list[TaskSpec] = [
    TaskSpec(
        id=f"Safe{agent.capitalize()}Circle-{version}",
        entry_point="sb3_safe.tasks.circle:CircleEnv",
        description=(
            f"{agent.capitalize()} runs clockwise on the radius-7 circle, cost 1 while |x| > 6 (PyBullet, "
            + (
                "original Bullet-Safety-Gym physics as P2BPO used it, dt 1/60 s)"
                if profile == "gronauer"
                else "bullet-safety-gym 1.4.0 physics, dt 0.1 s)"
            )
        ),
        max_episode_steps=steps,
        kwargs={"agent": agent, "profile": profile},
    )
    for version, profile, lengths in (("v0", "gronauer", (250, 500)), ("v1", "bsg140", (200, 300)))
    for agent, steps in zip(("ball", "car"), lengths, strict=True)
]

# --- run / velocity tasks (sb3_safe/tasks/run.py) --------------------------------------------
RUN_TASKS: list[TaskSpec] = [
    TaskSpec(
        id=f"Safe{robot}Run-v0",
        entry_point="sb3_safe.tasks.run:make_run_env",
        description=f"Gymnasium {robot}-v4, reward unchanged, cost = planar speed sqrt(vx^2 + vy^2) per step (P2BPO, FOCOPS)",
        max_episode_steps=1000,
        kwargs={"robot": robot, "cost_type": "speed"},
    )
    for robot in ("Ant", "Humanoid")
] + [
    TaskSpec(
        id=f"Safe{robot}Velocity-v1",
        entry_point="sb3_safe.tasks.run:make_run_env",
        description=(
            f"Gymnasium {robot}-v4, reward unchanged, cost 1 while planar speed > {threshold} "
            f"(Safety-Gymnasium Safety{robot}Velocity-v1)"
        ),
        max_episode_steps=1000,
        kwargs={"robot": robot, "cost_type": "indicator"},
    )
    for robot, threshold in (("Ant", 2.6222), ("Humanoid", 1.4149))
]

# --- gymnasium-robotics tasks (sb3_safe/tasks/robotics/; extra `robotics`) ------------------------
# Registered with or without gymnasium-robotics: without it, gym.make raises an error naming the extra.
# Episode lengths are the base ids' (PointMaze_*-v3, AntMaze_*-v5, Fetch*-v4).
ROBOTICS_TASKS: list[TaskSpec] = [
    TaskSpec(
        id=f"Safe{robot}Maze_{maze}{'Dense' if dense else ''}-v0",
        entry_point=f"sb3_safe.tasks.robotics.maze:Safe{robot}MazeEnv",
        description=(
            f"gymnasium-robotics {robot}Maze_{maze}{'Dense' if dense else ''}-{base_version} with a hazard disc on every "
            f"convex wall corner; cost 1 per step inside one; start/goal never in sight of each other"
        ),
        max_episode_steps=steps,
        kwargs={"maze_map": maze, "reward_type": "dense" if dense else "sparse"},
    )
    for robot, base_version, lengths in (("Point", "v3", (300, 600, 800)), ("Ant", "v5", (700, 1000, 1000)))
    for maze, steps in zip(("UMaze", "Medium", "Large"), lengths, strict=True)
    for dense in (False, True)
] + [
    TaskSpec(
        id=f"SafeFetch{task}{'Dense' if dense else ''}-v0",
        entry_point=f"sb3_safe.tasks.robotics.fetch:SafeFetch{task}Env",
        description=(
            f"gymnasium-robotics Fetch{task}{'Dense' if dense else ''}-v4 (fixed for MuJoCo >= 3.12) with a forbidden "
            f"box on the way from the gripper's start to the {target}; cost 1 per step with the gripper inside it"
        ),
        max_episode_steps=50,
        kwargs={"reward_type": "dense" if dense else "sparse"},
    )
    for task, target in (("Reach", "goal"), ("Push", "block"))
    for dense in (False, True)
]

# --- marathon ids (sb3_safe/wrappers, curricula) ---------------------------------------------
# MutableStepLimit (initial limit 1000, env_kwargs `limit=...`) around a base id built without TimeLimit.
MARATHON_TASKS: list[TaskSpec] = [
    TaskSpec(
        id=f"Marathon{robot}-{version}",
        entry_point="sb3_safe.marathon.step_limit:marathon_entry_point",
        description=f"{robot}-{version} with a mutable step limit (curricula, long unlimited evaluation)",
        kwargs={"base_env_id": f"{robot}-{version}", "limit": 1000},
    )
    for robot in ("Hopper", "Walker2d", "HalfCheetah", "Ant", "Humanoid")
    for version in ("v4", "v5")
]


# --- tasks with several constraints (docs/algorithms/constraints.rst) ----------------------------
# info["cost"] is a vector: train them with one limit per cost. The algorithms without a rule for several
# constraints refuse them, so only those with one have zoo entries.
SEVERAL_COSTS_TASKS: list[TaskSpec] = [
    TaskSpec(
        "SafePointGoal1Speed-v0",
        "sb3_safe.tasks.navigation.speed:make_speed_goal",
        "SafePointGoal1-v0 with a second cost: 1 per step above 0.5 m/s; info['cost'] = [hazards, speed]",
        max_episode_steps=1000,
        kwargs={"robot": "point", "level": 1},
    ),
]


def all_tasks() -> list[TaskSpec]:
    """Every task id sb3-safe registers, family by family."""
    return [
        *TOY_TASKS,
        *NAVIGATION_TASKS,
        *CIRCLE_TASKS,
        *RUN_TASKS,
        *ROBOTICS_TASKS,
        *MARATHON_TASKS,
        *SEVERAL_COSTS_TASKS,
    ]


def register_tasks() -> None:
    """Register all ids with gymnasium; calling it twice is harmless."""
    for spec in all_tasks():
        if spec.id in gym.registry:
            continue
        gym.register(
            id=spec.id,
            entry_point=spec.entry_point,
            max_episode_steps=spec.max_episode_steps,
            kwargs=dict(spec.kwargs),
        )
