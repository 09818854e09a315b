"""Fake envs and helpers of the marathon tests (no MuJoCo needed).

The module registers ``sb3_safe_test/ConstantVelocity-v0``; worker processes reach it as
``tests.marathon.marathon_helpers:sb3_safe_test/ConstantVelocity-v0`` (gymnasium's "module:id" form imports this module).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from stable_baselines3.common.callbacks import BaseCallback

FAKE_ID = "sb3_safe_test/ConstantVelocity-v0"
FAKE_ID_FOR_WORKERS = f"tests.marathon.marathon_helpers:{FAKE_ID}"


class ConstantVelocityEnv(gym.Env):
    """1-D runner moving at constant speed ``v``: reward 1, ``info = {x_velocity, x_position, cost}``.

    :param fall_at: the episode terminates when ``t == fall_at``; None: never (only a limit ends it). A sequence
        scripts one value per episode (cycled), e.g. ``[10, 10, 2]``.
    """

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(self, v: float = 1.0, dt: float = 0.01, fall_at: int | Sequence[int | None] | None = None) -> None:
        self.v = float(v)
        self.dt = float(dt)
        self.fall_schedule = list(fall_at) if isinstance(fall_at, (list, tuple)) else [fall_at]
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(1,), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self.t = 0
        self.x0 = 0.0
        self.n_resets = 0
        self.fall_at: int | None = None

    def _obs(self) -> np.ndarray:
        return np.array([self.x0 + 0.01 * self.t], dtype=np.float32)

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        self.fall_at = self.fall_schedule[self.n_resets % len(self.fall_schedule)]
        self.n_resets += 1
        self.t = 0
        self.x0 = float(self.np_random.uniform(-0.5, 0.5))
        return self._obs(), {"x_position": self.x0}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        self.t += 1
        info = {"x_velocity": self.v, "x_position": self.x0 + self.v * self.dt * self.t, "cost": 0.0}
        terminated = self.fall_at is not None and self.t == self.fall_at
        return self._obs(), 1.0, terminated, False, info


if FAKE_ID not in gym.registry:
    gym.register(FAKE_ID, entry_point="tests.marathon.marathon_helpers:ConstantVelocityEnv")


class EpisodeRecorder(BaseCallback):
    """Records ``(num_timesteps, Monitor length, step_limit info, TimeLimit.truncated)`` of every finished episode."""

    def __init__(self) -> None:
        super().__init__()
        self.episodes: list[dict[str, Any]] = []

    def _on_step(self) -> bool:
        for done, info in zip(self.locals["dones"], self.locals["infos"], strict=True):
            if done:
                self.episodes.append(
                    {
                        "t": self.num_timesteps,
                        "l": info["episode"]["l"],
                        "limit": info["step_limit"]["limit"],
                        "reached": info["step_limit"]["limit_reached"],
                        "sb3_truncated": info.get("TimeLimit.truncated", False),
                    }
                )
        return True
