"""``check_cost_env``: SB3's ``check_env`` plus the cost contract of sb3-safe."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from stable_baselines3.common.env_checker import check_env

from sb3_safe.common.costs import extract_costs


def check_cost_env(env: gym.Env, n_steps: int = 50, cost_info_key: str = "cost", warn: bool = True, seed: int = 0) -> None:
    """Check ``env`` with SB3's ``check_env``, then step it with random actions and check that every step's
    ``info[cost_info_key]`` is a finite number (``MissingCostError`` / ``NonFiniteCostError`` say what to fix).

    :param env: the gymnasium env to check (it is reset and stepped)
    :param n_steps: random steps to take (resetting at episode ends)
    :param cost_info_key: the info key that holds the per-step cost
    :param warn: passed to SB3's ``check_env`` (warnings about spaces and wrappers)
    :param seed: seed of the reset and of the action sampling
    """
    check_env(env, warn=warn)
    env.reset(seed=seed)
    env.action_space.seed(seed)
    for step in range(n_steps):
        _, _, terminated, truncated, info = env.step(env.action_space.sample())
        cost = extract_costs([info], cost_info_key, env_name=f"{env} (step {step})")[0]
        assert np.isfinite(cost)
        if terminated or truncated:
            env.reset()
