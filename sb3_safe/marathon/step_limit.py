"""A step-limit wrapper whose limit can change during training, and the env factory built on it.

Gymnasium's ``TimeLimit`` fixes the limit at construction (and caches it in ``env.spec``), and SB3's
``VecEnv.set_attr`` only reaches the outermost wrapper. :class:`MutableStepLimit` exposes
``set_step_limit``/``get_step_limit`` *methods* so that ``VecEnv.env_method`` (which resolves through
``get_wrapper_attr``) can change the limit of every sub-env, wherever the wrapper sits.

:func:`make_marathon_env` builds an env without gymnasium's ``TimeLimit`` and with
:class:`MutableStepLimit` as the outermost layer, so that ``make_vec_env(lambda: make_marathon_env(...))``
puts ``Monitor`` *outside* the limit and Monitor reports every episode the limit cuts.

For rl-zoo3, use the registered ids ``Marathon{Hopper,Walker2d,HalfCheetah,Ant,Humanoid}-v{4,5}`` (rl-zoo3's
``env_wrapper`` goes through ``make_vec_env(wrapper_class=...)`` and would put the limit outside Monitor)::

    # python -m rl_zoo3.train --algo ppo --env MarathonHopper-v5 --gym-packages sb3_safe -conf marathon.yml
    MarathonHopper-v5:
      n_timesteps: !!float 2e6
      policy: 'MlpPolicy'
      n_steps: 20000          # = N * L of every state of the reference schedule
      normalize: true
      env_kwargs: {limit: 125}
      callback:
        - sb3_safe.callbacks.DynamicLimitCurriculum
        - sb3_safe.callbacks.EvenCheckpointCallback:
            save_path: logs/marathon_hopper_ckpt
"""

from __future__ import annotations

import importlib
import numbers
from typing import Any, Literal, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium.wrappers import TimeLimit
from stable_baselines3.common.monitor import Monitor

WhenLiteral = Literal["now", "next_reset"]
#: Entry point string of the registered ``Marathon...`` ids (see ``sb3_safe.tasks.registration``).
MARATHON_ENTRY_POINT = "sb3_safe.marathon.step_limit:marathon_entry_point"


def _check_limit(limit: int | None) -> int | None:
    """Validate a step limit: ``None`` (no limit) or a positive integer (numpy integers accepted)."""
    if limit is None:
        return None
    if isinstance(limit, bool) or not isinstance(limit, numbers.Integral):
        raise TypeError(f"step limit must be a positive int or None, got {limit!r} ({type(limit).__name__})")
    if limit < 1:
        raise ValueError(f"step limit must be >= 1 or None, got {limit}")
    return int(limit)


class MutableStepLimit(gym.Wrapper):
    """Truncate episodes after ``limit`` steps, with a limit that can be changed while training.

    At the end of every episode, ``info["step_limit"]`` holds
    ``{"limit": L, "length": elapsed, "limit_reached": L is not None and elapsed >= L, "terminated": terminated}``.
    ``limit_reached`` is also true when the agent falls on the ``L``-th step itself (as in the reference
    TRPO code of "Learning to Run a Marathon"), which ``info["TimeLimit.truncated"]`` does not capture.

    :param env: the env to wrap; it should not contain a gymnasium ``TimeLimit`` (see :func:`make_marathon_env`)
    :param limit: maximum number of steps of one episode, ``None`` for no limit
    :param truncation_as_terminal: if True, an episode cut by the limit is reported as
        ``terminated=True, truncated=False`` (the reference TRPO semantics: no bootstrapping at the limit).
        The default False keeps SB3's timeout bootstrapping.
    """

    def __init__(self, env: gym.Env, limit: int | None, truncation_as_terminal: bool = False) -> None:
        super().__init__(env)
        self._limit = _check_limit(limit)
        self._pending_limit: int | None = None
        self._has_pending = False
        self._elapsed_steps = 0
        self.truncation_as_terminal = bool(truncation_as_terminal)
        #: the :func:`make_marathon_env` options that shape observations and episode ends (recorded in checkpoint
        #: sidecars so that checkpoint selection builds the same observations)
        self.marathon_kwargs: dict[str, Any] = {"truncation_as_terminal": self.truncation_as_terminal, "time_feature": None}

    # -- limit access (methods, so that VecEnv.env_method reaches them through any wrapper) --------------------------
    @property
    def step_limit(self) -> int | None:
        """The limit applied to the running episode (read-only: use :meth:`set_step_limit`)."""
        return self._limit

    @property
    def elapsed_steps(self) -> int:
        """Steps taken in the running episode."""
        return self._elapsed_steps

    def get_step_limit(self) -> int | None:
        """Return the limit applied to the running episode (``None``: unlimited)."""
        return self._limit

    def set_step_limit(self, limit: int | None, when: WhenLiteral = "now") -> None:
        """Change the step limit.

        :param limit: new limit (positive int) or ``None`` for no limit
        :param when: ``"now"`` also applies to the running episode (if a lower limit is set and the episode
            has already run ``>= limit`` steps, the next step truncates); ``"next_reset"`` applies from the
            next ``reset()``.
        """
        limit = _check_limit(limit)
        if when == "now":
            self._limit = limit
            self._has_pending = False
            self._pending_limit = None
        elif when == "next_reset":
            self._pending_limit = limit
            self._has_pending = True
        else:
            raise ValueError(f"when must be 'now' or 'next_reset', got {when!r}")

    def get_marathon_kwargs(self) -> dict[str, Any]:
        """The :func:`make_marathon_env` options of this env (``truncation_as_terminal``, ``time_feature``)."""
        return dict(self.marathon_kwargs)

    def wrapping_report(self) -> dict[str, bool]:
        """What lies below this wrapper: a gymnasium ``TimeLimit`` (which would cut episodes behind this limit's
        back) or an SB3 ``Monitor`` (which then never reports the episodes this limit cuts)."""

        report = {"time_limit_below": False, "monitor_below": False}
        current: Any = self.env
        while isinstance(current, gym.Wrapper):
            report["time_limit_below"] |= isinstance(current, TimeLimit)
            report["monitor_below"] |= isinstance(current, Monitor)
            current = current.env
        return report

    # -- gymnasium API ---------------------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        """Reset the env and the step counter; apply a limit scheduled with ``when="next_reset"``."""
        if self._has_pending:
            self._limit = self._pending_limit
            self._has_pending = False
            self._pending_limit = None
        self._elapsed_steps = 0
        return self.env.reset(seed=seed, options=options)

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        """Step the env, truncate at the limit and report ``info["step_limit"]`` at episode end."""
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._elapsed_steps += 1
        limit_reached = self._limit is not None and self._elapsed_steps >= self._limit
        truncated = bool(truncated) or limit_reached
        terminated = bool(terminated)
        if terminated or truncated:
            info = dict(info)
            info["step_limit"] = {
                "limit": self._limit,
                "length": self._elapsed_steps,
                "limit_reached": limit_reached,
                "terminated": terminated,
            }
            if self.truncation_as_terminal and limit_reached and not terminated:
                terminated, truncated = True, False
        return obs, reward, terminated, truncated, info


def find_time_limit(env: gym.Env) -> TimeLimit | None:
    """Return the first gymnasium ``TimeLimit`` in the wrapper chain of ``env``, or ``None``."""
    current: Any = env
    while isinstance(current, gym.Wrapper):
        if isinstance(current, TimeLimit):
            return current
        current = current.env
    return None


def make_marathon_env(
    env_id: str,
    limit: int | None = 1000,
    truncation_as_terminal: bool = False,
    time_feature: float | None = None,
    **kwargs: Any,
) -> MutableStepLimit:
    """Make ``env_id`` without gymnasium's ``TimeLimit`` and wrap it in :class:`MutableStepLimit`.

    Use it as ``make_vec_env(lambda: make_marathon_env("Hopper-v5", 125), n_envs=...)``: SB3 then puts
    ``Monitor`` outside the limit wrapper, so episodes cut by the limit are reported by Monitor.
    (``make_vec_env(wrapper_class=MutableStepLimit)`` would put the wrapper outside Monitor instead.)

    :param env_id: a gymnasium id, e.g. ``"Hopper-v5"``, or ``"module:EnvId"`` (the module is imported first)
    :param limit: initial step limit, ``None`` for no limit
    :param truncation_as_terminal: see :class:`MutableStepLimit`
    :param time_feature: if given, append ``elapsed_steps * time_feature`` to the observation
        (:class:`ElapsedTimeFeature`, inside the limit wrapper; ``1e-3`` in the TRPO code the paper builds on)
    :param kwargs: passed to ``gym.make`` (e.g. ``render_mode``, env kwargs). ``max_episode_steps`` is refused:
        the limit is ``limit``.
    :return: the wrapped env
    """
    if "max_episode_steps" in kwargs:
        raise TypeError("make_marathon_env sets the limit through `limit`; do not pass max_episode_steps")
    if ":" in env_id:
        # gymnasium's "module:EnvId" form: import the module that registers the id (as gym.make does), so worker
        # processes can build envs registered by user code
        module_name, env_id = env_id.split(":", 1)
        importlib.import_module(module_name)
    # A registered Marathon... id already builds a MutableStepLimit: unwrap it to its base id so that the
    # limit asked for here is the only one (a nested limit of 1000 would silently cut an eval episode).
    env_spec = gym.spec(env_id)
    if env_spec.entry_point == MARATHON_ENTRY_POINT:
        registered = dict(env_spec.kwargs)
        env_id = registered.pop("base_env_id")
        registered.pop("limit", None)
        registered.pop("truncation_as_terminal", None)
        registered_time_feature = registered.pop("time_feature", None)
        time_feature = registered_time_feature if time_feature is None else time_feature
        kwargs = {**registered, **kwargs}
    env = gym.make(env_id, max_episode_steps=-1, **kwargs)
    if find_time_limit(env) is not None:
        raise RuntimeError(
            f"gym.make({env_id!r}, max_episode_steps=-1) still contains a TimeLimit wrapper; "
            "MutableStepLimit would be shadowed by it. Build the env without TimeLimit."
        )
    if time_feature is not None:
        env = ElapsedTimeFeature(env, scale=time_feature)
    wrapper = MutableStepLimit(env, limit, truncation_as_terminal=truncation_as_terminal)
    wrapper.marathon_kwargs = {"truncation_as_terminal": bool(truncation_as_terminal), "time_feature": time_feature}
    return wrapper


def marathon_entry_point(
    base_env_id: str,
    limit: int | None = 1000,
    truncation_as_terminal: bool = False,
    time_feature: float | None = None,
    **kwargs: Any,
) -> MutableStepLimit:
    """Gymnasium entry point of the registered ``Marathon...`` ids (``MarathonHopper-v5``, ...).

    Registered with ``max_episode_steps=None`` so that ``gym.make`` adds no ``TimeLimit``; rl-zoo3 YAML can set
    ``env_kwargs: {limit: 125}``. The curriculum callbacks reach the wrapper through ``env_method``.
    """
    return make_marathon_env(
        base_env_id, limit, truncation_as_terminal=truncation_as_terminal, time_feature=time_feature, **kwargs
    )


class ElapsedTimeFeature(gym.Wrapper):
    """Append ``elapsed_steps * scale`` to a 1-D ``Box`` observation (the reference TRPO code's extra input).

    Unlike sb3-contrib's ``TimeFeatureWrapper`` (remaining time ``1 - t / max_steps``, read once from the spec),
    this feature does not depend on the step limit, so it stays valid when a curriculum changes the limit. The
    reference code feeds it unnormalised; SB3's ``VecNormalize`` normalises every ``Box`` dimension, this one included.

    :param env: env with a 1-D ``Box`` observation space
    :param scale: multiplier of the step count (``1e-3`` in the reference code)
    """

    def __init__(self, env: gym.Env, scale: float = 1e-3) -> None:
        super().__init__(env)
        space = env.observation_space
        if not isinstance(space, gym.spaces.Box) or len(space.shape) != 1:
            raise TypeError(f"ElapsedTimeFeature needs a 1-D Box observation space, got {space}")
        if not scale > 0:
            raise ValueError(f"scale must be > 0, got {scale}")
        self.scale = float(scale)
        self._elapsed = 0
        low = np.concatenate([space.low, np.array([0.0], dtype=space.dtype)])
        high = np.concatenate([space.high, np.array([np.inf], dtype=space.dtype)])
        self.observation_space = gym.spaces.Box(low=low, high=high, dtype=space.dtype)

    def _with_feature(self, obs: np.ndarray) -> np.ndarray:
        return np.append(obs, np.array(self._elapsed * self.scale, dtype=self.observation_space.dtype))

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset the env and the step count (feature 0)."""
        obs, info = self.env.reset(seed=seed, options=options)
        self._elapsed = 0
        return self._with_feature(obs), info

    def step(self, action: Any) -> tuple[np.ndarray, SupportsFloat, bool, bool, dict[str, Any]]:
        """Step the env and append the updated step count."""
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._elapsed += 1
        return self._with_feature(obs), reward, terminated, truncated, info
