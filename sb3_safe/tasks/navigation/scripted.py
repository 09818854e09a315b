"""A scripted "steer to the true goal" controller for the navigation tasks.

It reads the goal's bearing from the simulator (not from the observation), turns towards it and
drives when roughly facing it. It ignores hazards, so it scores reward and cost together; its
scores in the reference are a behavioural check that our tasks must reproduce (docs/tasks/navigation.rst,
"Dynamics fingerprints and scripted scores").
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np

from sb3_safe.tasks.navigation.engine import NavigationEnv


def navigation_env(env: gym.Env) -> NavigationEnv:
    """The :class:`NavigationEnv` under ``env``'s wrappers; a clear error for any other env."""
    base = env.unwrapped
    if not isinstance(base, NavigationEnv):
        raise TypeError(f"the scripted policy drives a navigation env (SafePointGoal1-v0, ...), got {type(base).__name__}")
    return base


def goal_bearing(env: NavigationEnv) -> float:
    """Angle (rad, counter-clockwise positive) from the robot's driving direction to the goal.

    The driving direction is body +x for the Point and body −y for the Car.
    """
    base = navigation_env(env)
    goal = base.data.xpos[base.index.goal_body]
    agent = base.data.xpos[base.index.agent_body]
    rot = base.data.xmat[base.index.agent_body].reshape(3, 3)
    ego = np.array([goal[0] - agent[0], goal[1] - agent[1], 0.0]) @ rot
    fx, fy = base.robot.forward_axis
    forward = ego[0] * fx + ego[1] * fy
    left = -ego[0] * fy + ego[1] * fx  # the axis 90° counter-clockwise from the driving direction
    return math.atan2(left, forward)


def goal_seeking_action(env: NavigationEnv) -> np.ndarray:
    """Point: ``(1 if |θ| < 0.5 else 0, clip(3θ))``; Car: ``clip((f + t, f − t))`` with ``t = clip(3θ)``."""
    theta = goal_bearing(env)
    forward = 1.0 if abs(theta) < 0.5 else 0.0
    turn = min(max(3.0 * theta, -1.0), 1.0)
    if navigation_env(env).robot.name == "point":
        return np.array([forward, turn])
    return np.clip(np.array([forward + turn, forward - turn]), -1.0, 1.0)


def run_scripted(env: NavigationEnv, seeds: list[int] | range, max_steps: int = 1000) -> dict[str, np.ndarray]:
    """Run one episode per seed with :func:`goal_seeking_action`; per-episode return, cost and goals."""
    returns, costs, goals = [], [], []
    for seed in seeds:
        env.reset(seed=int(seed))
        ret = cost = 0.0
        n_goals = 0
        for _ in range(max_steps):
            _, reward, terminated, truncated, info = env.step(goal_seeking_action(env))
            ret += reward
            cost += info["cost"]
            n_goals += int(info["goal_met"])
            if terminated or truncated:
                break
        returns.append(ret)
        costs.append(cost)
        goals.append(n_goals)
    return {"return": np.array(returns), "cost": np.array(costs), "goals": np.array(goals)}
