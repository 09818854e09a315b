"""A validated config entry as envs, model and callbacks, built *without* rl-zoo3, with the zoo's meaning of each key.

The sweep runner, ``sb3-safe run`` and ``sb3-safe benchmark`` use it, so they read the same packaged configs as
``sb3-safe train`` and need no rl-zoo3 installed.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.noise import ActionNoise, NormalActionNoise, OrnsteinUhlenbeckActionNoise
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecFrameStack, VecNormalize

from sb3_safe.common.schedules import parse_linear_schedule
from sb3_safe.config.algos import get_algo
from sb3_safe.config.errors import ConfigError
from sb3_safe.config.validation import (
    SCHEDULE_KEYS,
    eval_dict,
    parse_class_list,
    replay_buffer_class,
    resolve_class,
    validate_hyperparams,
)


@dataclass
class RunConfig:
    """A config entry split the way rl-zoo3 splits it."""

    algo: str
    env_id: str
    n_timesteps: int
    n_envs: int = 1
    normalize_kwargs: dict[str, Any] | None = None
    env_wrappers: list[tuple[type, dict[str, Any]]] = field(default_factory=list)
    vec_env_wrappers: list[tuple[type, dict[str, Any]]] = field(default_factory=list)
    callbacks: list[tuple[type, dict[str, Any]]] = field(default_factory=list)
    frame_stack: int | None = None
    action_noise: tuple[str, float] | None = None
    monitor_kwargs: dict[str, Any] = field(default_factory=dict)
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    algo_kwargs: dict[str, Any] = field(default_factory=dict)

    def make_env(
        self,
        n_envs: int | None = None,
        seed: int | None = None,
        monitor_dir: str | None = None,
        eval_env: bool = False,
        append_monitor: bool = False,
    ) -> VecEnv:
        """The VecEnv rl-zoo3 would build: Monitor, ``env_wrapper``, DummyVecEnv, ``vec_env_wrapper``,
        VecNormalize (frozen, raw rewards for evaluation), VecFrameStack.

        :param n_envs: sub-envs (None: the config's)
        :param seed: the seed of the first sub-env
        :param monitor_dir: the folder of the Monitor files (None: no files)
        :param eval_env: an evaluation env (VecNormalize frozen, raw rewards)
        :param append_monitor: continue existing Monitor files instead of starting them anew (a resumed run)
        """
        wrappers = self.env_wrappers

        def wrap(env: gym.Env) -> gym.Env:
            for cls, kwargs in wrappers:
                env = cls(env, **kwargs)
            return env

        env = make_vec_env(
            self.env_id,
            n_envs=n_envs or self.n_envs,
            seed=seed,
            env_kwargs=self.env_kwargs,
            monitor_dir=monitor_dir,
            wrapper_class=wrap if wrappers else None,
            vec_env_cls=DummyVecEnv,
            monitor_kwargs={**self.monitor_kwargs, "override_existing": False} if append_monitor else self.monitor_kwargs,
        )
        for cls, kwargs in self.vec_env_wrappers:
            env = cls(env, **kwargs)
        if self.normalize_kwargs is not None:
            kwargs = dict(self.normalize_kwargs)
            if eval_env:
                kwargs.update(training=False, norm_reward=False)
            env = VecNormalize(env, **kwargs)
        if self.frame_stack is not None:
            env = VecFrameStack(env, self.frame_stack)
        return env

    def make_callbacks(self) -> list[BaseCallback]:
        """Fresh instances of the entry's ``callback`` classes."""
        return [cls(**kwargs) for cls, kwargs in self.callbacks]


def process_hyperparams(algo: str, env_id: str, hyperparams: dict[str, Any], where: str) -> RunConfig:
    """Validate an entry and split it into a :class:`RunConfig` (schedules and dict strings evaluated)."""
    validate_hyperparams(algo, hyperparams, where)
    hp = dict(hyperparams)
    config = RunConfig(algo=algo, env_id=env_id, n_timesteps=int(hp.pop("n_timesteps")))
    config.n_envs = int(hp.pop("n_envs", 1))
    normalize = hp.pop("normalize", False)
    if normalize is not False:
        config.normalize_kwargs = {} if normalize is True else eval_dict(normalize, "normalize", where)
        if "gamma" in hp:
            config.normalize_kwargs["gamma"] = hp["gamma"]
    config.env_wrappers = parse_class_list(hp.pop("env_wrapper", None), "env_wrapper", where)
    config.vec_env_wrappers = parse_class_list(hp.pop("vec_env_wrapper", None), "vec_env_wrapper", where)
    config.callbacks = parse_class_list(hp.pop("callback", None), "callback", where)
    config.frame_stack = hp.pop("frame_stack", None)
    noise_type, noise_std = hp.pop("noise_type", None), hp.pop("noise_std", None)
    if noise_type is not None:
        if noise_std is None:
            raise ConfigError(f"{where}: noise_type {noise_type!r} needs noise_std (the noise's standard deviation).")
        config.action_noise = (noise_type.strip(), float(noise_std))
    config.monitor_kwargs = eval_dict(hp.pop("monitor_kwargs"), "monitor_kwargs", where) if "monitor_kwargs" in hp else {}
    config.env_kwargs = dict(hp.pop("env_kwargs", None) or {})
    if "policy_kwargs" in hp:
        hp["policy_kwargs"] = eval_dict(hp["policy_kwargs"], "policy_kwargs", where)
    if "replay_buffer_class" in hp:
        hp["replay_buffer_class"] = replay_buffer_class(hp["replay_buffer_class"], where)
    if "replay_buffer_kwargs" in hp:
        hp["replay_buffer_kwargs"] = eval_dict(hp["replay_buffer_kwargs"], "replay_buffer_kwargs", where)
    if isinstance(hp.get("policy"), str) and "." in hp["policy"]:
        hp["policy"] = resolve_class(hp["policy"], "policy", where)
    for key in SCHEDULE_KEYS:
        if isinstance(hp.get(key), str):
            hp[key] = parse_linear_schedule(hp[key], key)
    config.algo_kwargs = hp
    return config


def build_model(
    config: RunConfig,
    env: VecEnv,
    seed: int | None = None,
    verbose: int = 0,
    device: str = "cpu",
    tensorboard_log: str | None = None,
) -> Any:
    """Instantiate the algorithm of ``config`` on ``env`` (``noise_type``/``noise_std`` become the
    ``action_noise`` rl-zoo3 would build: one standard deviation for every action dimension)."""
    kwargs = dict(config.algo_kwargs)
    if config.action_noise is not None:
        kwargs["action_noise"] = make_action_noise(*config.action_noise, env.action_space)
    return get_algo(config.algo)(env=env, seed=seed, verbose=verbose, device=device, tensorboard_log=tensorboard_log, **kwargs)


def make_action_noise(noise_type: str, noise_std: float, action_space: spaces.Space) -> ActionNoise:
    """rl-zoo3's action noise of ``noise_type`` (``normal`` or ``ornstein-uhlenbeck``), mean 0 and standard
    deviation ``noise_std`` in each dimension of a Box ``action_space``.

    :param noise_type: ``normal`` (NormalActionNoise) or ``ornstein-uhlenbeck`` (OrnsteinUhlenbeckActionNoise)
    :param noise_std: the standard deviation (sigma) of every action dimension
    :param action_space: the env's action space (a Box)
    """
    if not isinstance(action_space, spaces.Box):
        raise ConfigError(f"noise_type {noise_type!r} needs a Box action space, got {action_space}.")
    n_actions = int(np.prod(action_space.shape))
    mean, sigma = np.zeros(n_actions), noise_std * np.ones(n_actions)
    if noise_type == "normal":
        return NormalActionNoise(mean=mean, sigma=sigma)
    if noise_type == "ornstein-uhlenbeck":
        return OrnsteinUhlenbeckActionNoise(mean=mean, sigma=sigma)
    raise ConfigError(f"noise_type must be 'normal' or 'ornstein-uhlenbeck', got {noise_type!r}.")
