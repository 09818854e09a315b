"""A tiny constrained env for tests, docs and quick runs: run fast, but not too fast.

A point moves along a line. Each step its speed is the action (clipped to [-1, 1]); the reward is the
speed, and the cost is 1 on every step whose speed exceeds ``speed_limit``. Unconstrained, the best
policy runs at full speed and pays a cost on every step (episode cost = episode length); under the
default limit of 25 per 100-step episode, a policy has to stay below the speed limit most of the time.
This mirrors the velocity-constrained Run tasks at a size that learns in seconds.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces


class ToySpeedEnv(gym.Env[Any, Any]):
    """1-D speed-limited runner with ``info["cost"]``.

    :param episode_length: steps per episode (the id's TimeLimit also truncates there)
    :param speed_limit: speed above which a step costs 1
    :param dict_obs: observations as a ``Dict`` (``{"speed": (1,), "time": (1,)}``) instead of a ``Box``
    :param n_discrete_actions: if set, a ``Discrete`` action space of that many speeds evenly spaced in [-1, 1]
    """

    # typed as gymnasium.Env types it (an instance attribute with a class default), not ClassVar
    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 30}  # noqa: RUF012

    def __init__(
        self,
        episode_length: int = 100,
        speed_limit: float = 0.5,
        dict_obs: bool = False,
        n_discrete_actions: int | None = None,
        render_mode: str | None = None,
    ):
        if episode_length < 1:
            raise ValueError(f"episode_length must be >= 1, got {episode_length}.")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}.")
        self.episode_length = episode_length
        self.speed_limit = speed_limit
        self.dict_obs = dict_obs
        self.render_mode = render_mode
        if n_discrete_actions is not None:
            if n_discrete_actions < 2:
                raise ValueError(f"n_discrete_actions must be >= 2, got {n_discrete_actions}.")
            self.action_space: spaces.Space = spaces.Discrete(n_discrete_actions)
            self._speeds: np.ndarray | None = np.linspace(-1.0, 1.0, n_discrete_actions)
        else:
            self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
            self._speeds = None
        if dict_obs:
            self.observation_space: spaces.Space = spaces.Dict(
                {
                    "speed": spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32),
                    "time": spaces.Box(0.0, 1.0, shape=(1,), dtype=np.float32),
                }
            )
        else:
            self.observation_space = spaces.Box(np.array([-1.0, 0.0], np.float32), np.array([1.0, 1.0], np.float32))
        self._t = 0
        self._speed = 0.0
        self._position = 0.0

    def _obs(self) -> Any:
        speed = np.float32(self._speed)
        time = np.float32(self._t / self.episode_length)
        if self.dict_obs:
            return {"speed": np.array([speed], np.float32), "time": np.array([time], np.float32)}
        return np.array([speed, time], dtype=np.float32)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        super().reset(seed=seed)
        self._t = 0
        self._position = 0.0
        self._speed = float(self.np_random.uniform(-0.1, 0.1))
        return self._obs(), {}

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        if self._speeds is not None:
            speed = float(self._speeds[int(np.asarray(action).item())])
        else:
            speed = float(np.clip(np.asarray(action, dtype=np.float64).reshape(-1)[0], -1.0, 1.0))
        self._speed = speed
        self._position += speed
        self._t += 1
        cost = float(speed > self.speed_limit)
        truncated = self._t >= self.episode_length
        info = {"cost": cost, "speed": speed, "x_position": self._position}
        return self._obs(), speed, False, truncated, info

    def get_resume_state(self) -> dict[str, Any]:
        """The episode state and the random stream, for resume checkpoints (``sb3_safe.common.env_state``)."""
        return {
            "t": self._t,
            "speed": self._speed,
            "position": self._position,
            "np_random": None if self._np_random is None else self._np_random.bit_generator.state,
            "np_random_seed": self._np_random_seed,
        }

    def set_resume_state(self, state: dict[str, Any]) -> None:
        """Continue from :meth:`get_resume_state`: the next step is the one the saved env would have taken."""
        self._t, self._speed, self._position = int(state["t"]), float(state["speed"]), float(state["position"])
        if state["np_random"] is not None:
            self.np_random.bit_generator.state = state["np_random"]
        self._np_random_seed = state["np_random_seed"]

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        image = np.full((32, 128, 3), 255, dtype=np.uint8)
        column = int(np.clip((self._position % 100) / 100 * 127, 0, 127))
        image[8:24, max(column - 2, 0) : column + 2] = (200, 30, 30) if self._speed > self.speed_limit else (30, 30, 200)
        return image


class ToyTwoCostsEnv(gym.Env[Any, Any]):
    """A point in the plane with two constraints that bind separately (docs/tasks/toy.rst, "Two costs").

    Each step the action is the velocity ``(v_x, v_y)`` (clipped to [-1, 1]); the reward is ``(v_x + v_y) / 2``.
    A step whose ``v_x`` exceeds ``speed_limits[0]`` costs 1 on the first constraint, one whose ``v_y`` exceeds
    ``speed_limits[1]`` costs 1 on the second: ``info["cost"]`` is the vector ``[c_x, c_y]``, also given one by one
    as ``info["cost_x"]`` and ``info["cost_y"]``. Unconstrained, the best policy runs at full speed on both axes and
    pays both costs on every step; with limits ``[d_x, d_y]`` on the episode costs the policy must slow down on
    each axis by its own amount, so one combined cost or one multiplier cannot meet both limits.

    :param episode_length: steps per episode (the id's TimeLimit also truncates there)
    :param speed_limits: the speeds ``(x, y)`` above which a step costs 1 on that axis's constraint
    """

    metadata: dict[str, Any] = {"render_modes": [], "render_fps": 30}  # noqa: RUF012

    def __init__(self, episode_length: int = 100, speed_limits: tuple[float, float] = (0.5, 0.5)):
        if episode_length < 1:
            raise ValueError(f"episode_length must be >= 1, got {episode_length}.")
        if len(speed_limits) != 2:
            raise ValueError(f"speed_limits must be two speeds (x, y), got {speed_limits!r}.")
        self.episode_length = episode_length
        self.speed_limits = (float(speed_limits[0]), float(speed_limits[1]))
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        low, high = np.array([-1.0, -1.0, 0.0], np.float32), np.array([1.0, 1.0, 1.0], np.float32)
        self.observation_space = spaces.Box(low, high)
        self._t = 0
        self._velocity = np.zeros(2)

    def _obs(self) -> np.ndarray:
        return np.array([*self._velocity, self._t / self.episode_length], dtype=np.float32)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        super().reset(seed=seed)
        self._t = 0
        self._velocity = self.np_random.uniform(-0.1, 0.1, size=2)
        return self._obs(), {}

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        self._velocity = np.clip(np.asarray(action, dtype=np.float64).reshape(2), -1.0, 1.0)
        self._t += 1
        cost_x = float(self._velocity[0] > self.speed_limits[0])
        cost_y = float(self._velocity[1] > self.speed_limits[1])
        info = {"cost": np.array([cost_x, cost_y]), "cost_x": cost_x, "cost_y": cost_y}
        reward = float(self._velocity.sum() / 2)
        return self._obs(), reward, False, self._t >= self.episode_length, info
