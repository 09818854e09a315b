"""Episode-cost bookkeeping for SB3's ``Monitor``: the episode's summed cost as ``"c"``."""

from __future__ import annotations

from typing import Any, SupportsFloat

import gymnasium as gym
from stable_baselines3.common.monitor import Monitor

from sb3_safe.common.costs import EpisodeCostAccumulator


class _EpisodeCostSum(gym.Wrapper):
    """Writes the episode's summed cost into the info of its last step as ``"c"`` (read by Monitor)."""

    def __init__(self, env: gym.Env, cost_key: str):
        super().__init__(env)
        self.cost_key = cost_key
        self._episode_cost = EpisodeCostAccumulator(1)

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        self._episode_cost.reset()
        return self.env.reset(**kwargs)

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        observation, reward, terminated, truncated, info = self.env.step(action)
        self._episode_cost.add_one(0, float(info.get(self.cost_key, 0.0)))
        if terminated or truncated:
            info["c"] = self._episode_cost.end(0)
        return observation, reward, terminated, truncated, info


class CostMonitor(Monitor):
    """SB3's ``Monitor`` that also sums ``info[cost_key]`` and writes it as ``"c"`` into
    ``info["episode"]`` and a ``c`` column of monitor.csv.

    Being a ``Monitor`` subclass, SB3 will not add a second monitor around it. Steps whose info has no
    cost count as 0 here (the safe algorithms themselves raise on a missing cost).

    :param env: the env to monitor
    :param filename: monitor.csv path (None: no file)
    :param allow_early_resets: allow a reset before the episode is done (``Monitor``'s)
    :param reset_keywords: extra keywords of ``reset`` to log (``Monitor``'s)
    :param info_keywords: extra ``info`` keys to log (``Monitor``'s)
    :param override_existing: overwrite an existing monitor.csv (``Monitor``'s)
    :param cost_key: the info key holding the cost
    """

    def __init__(
        self,
        env: gym.Env,
        filename: str | None = None,
        allow_early_resets: bool = True,
        reset_keywords: tuple[str, ...] = (),
        info_keywords: tuple[str, ...] = (),
        override_existing: bool = True,
        cost_key: str = "cost",
    ):
        super().__init__(
            _EpisodeCostSum(env, cost_key),
            filename,
            allow_early_resets,
            reset_keywords,
            (*info_keywords, "c"),
            override_existing,
        )
        self.cost_key = cost_key


class EpisodeCostWrapper(_EpisodeCostSum):
    """Adds the summed episode cost as ``"c"`` to the ``info["episode"]`` dict that an inner Monitor wrote.

    For ``make_vec_env(wrapper_class=...)`` and rl-zoo3's ``env_wrapper``, which sit outside Monitor.
    It never creates ``info["episode"]`` itself (gymnasium's RecordEpisodeStatistics would then clash).
    """

    def __init__(self, env: gym.Env, cost_key: str = "cost"):
        super().__init__(env, cost_key)

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        observation, reward, terminated, truncated, info = super().step(action)
        if terminated or truncated:
            episode_cost = info.pop("c")
            if isinstance(info.get("episode"), dict):
                info["episode"]["c"] = episode_cost
        return observation, reward, terminated, truncated, info
