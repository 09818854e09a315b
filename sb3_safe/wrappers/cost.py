"""Wrappers that give an env a per-step cost in ``info["cost"]``, or adapt Safety-Gymnasium's 6-tuple API."""

from __future__ import annotations

import inspect
from collections.abc import Callable
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np

CostFn = Callable[[Any, Any, Any, dict[str, Any]], SupportsFloat]


class CostWrapper(gym.Wrapper):
    """Turn any gymnasium env into a cost env: ``info[cost_key] = cost_fn(obs, action, next_obs, info)``.

    ``obs`` is the observation the action was taken in, ``next_obs`` the one the step returned, and
    ``info`` the step's info dict (MuJoCo envs put ``x_velocity`` there, for example). The wrapper
    raises at once if ``cost_fn`` returns something that is not a finite number.

    Example: a speed cost on Hopper::

        env = CostWrapper(gym.make("Hopper-v5"), lambda obs, act, next_obs, info: abs(info["x_velocity"]))

    :param env: the env to wrap
    :param cost_fn: the per-step cost
    :param cost_key: the info key to write (the algorithms read ``cost_info_key``, default ``"cost"``)
    """

    def __init__(self, env: gym.Env, cost_fn: CostFn, cost_key: str = "cost"):
        super().__init__(env)
        if not callable(cost_fn):
            raise TypeError(f"cost_fn must be callable as cost_fn(obs, action, next_obs, info) -> float, got {cost_fn!r}.")
        _check_arity(cost_fn)
        self.cost_fn = cost_fn
        self.cost_key = cost_key
        self._last_obs: Any = None

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self._last_obs = obs
        return obs, info

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        value = self.cost_fn(self._last_obs, action, obs, info)
        cost = _as_cost(value)
        if not np.isfinite(cost):
            raise ValueError(
                f"CostWrapper: cost_fn returned a non-finite cost {cost} (obs={obs!r}, info keys={sorted(info)})."
            )
        info[self.cost_key] = cost
        self._last_obs = obs
        return obs, reward, terminated, truncated, info


def _check_arity(cost_fn: Callable[..., Any]) -> None:
    """Refuse, when the wrapper is built, a ``cost_fn`` that cannot be called with the four arguments
    ``(obs, action, next_obs, info)`` (instead of a confusing error at the first step)."""
    try:
        signature = inspect.signature(cost_fn)
    except (TypeError, ValueError):  # a builtin or C callable without a signature: checked at the first step
        return
    try:
        signature.bind(None, None, None, {})
    except TypeError:
        raise TypeError(
            f"CostWrapper: cost_fn{signature} cannot be called as cost_fn(obs, action, next_obs, info): it must take "
            "four arguments, the observation the action was taken in, the action, the observation the step returned "
            "and the step's info dict, e.g. lambda obs, action, next_obs, info: abs(info['x_velocity'])."
        ) from None


def _as_cost(value: Any) -> float:
    """A cost function's value as a float: a number, a bool, or an array holding one number (``np.array([c])``, as
    the algorithms accept in ``info["cost"]``); anything else is a TypeError."""
    if isinstance(value, np.ndarray) and value.size == 1 and (np.issubdtype(value.dtype, np.number) or value.dtype == bool):
        value = value.item()
    if isinstance(value, (bool, np.bool_)):
        value = float(value)
    if not isinstance(value, (int, float, np.integer, np.floating)):
        shape = f" of shape {value.shape}" if isinstance(value, np.ndarray) else ""
        raise TypeError(
            f"CostWrapper: cost_fn must return one number per step (a float, a bool or an array of one number), got "
            f"{value!r} ({type(value).__name__}{shape})."
        )
    return float(value)


class SafetyGymnasiumToGymnasium(gym.Wrapper):
    """Adapt an env with Safety-Gymnasium's step ``(obs, reward, cost, terminated, truncated, info)`` to
    gymnasium's 5-tuple, with the cost in ``info[cost_key]``."""

    def __init__(self, env: Any, cost_key: str = "cost"):
        super().__init__(env)
        self.cost_key = cost_key

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        result = self.env.step(action)
        if len(result) != 6:
            raise ValueError(
                f"SafetyGymnasiumToGymnasium expects a 6-tuple (obs, reward, cost, terminated, truncated, info) "
                f"from step(), got {len(result)} values. A gymnasium 5-tuple env needs CostWrapper instead."
            )
        obs, reward, cost, terminated, truncated, info = result
        info = dict(info)
        info[self.cost_key] = float(cost)
        return obs, reward, terminated, truncated, info


class GymnasiumToSafetyGymnasium(gym.Wrapper):
    """The reverse adapter: a gymnasium cost env (``info[cost_key]``) with Safety-Gymnasium's 6-tuple step,
    for code written against Safety-Gymnasium's API."""

    def __init__(self, env: gym.Env, cost_key: str = "cost"):
        super().__init__(env)
        self.cost_key = cost_key

    def step(self, action: Any) -> tuple[Any, SupportsFloat, float, bool, bool, dict[str, Any]]:  # type: ignore[override]
        obs, reward, terminated, truncated, info = self.env.step(action)
        if self.cost_key not in info:
            raise KeyError(
                f"GymnasiumToSafetyGymnasium: the wrapped env's info has no {self.cost_key!r}; wrap it with CostWrapper first."
            )
        return obs, reward, float(info[self.cost_key]), terminated, truncated, info
