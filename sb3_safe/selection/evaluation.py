"""Evaluation of one checkpoint on fixed seeds: one fresh env per seed, all seeds' episodes run side by side.

Every (checkpoint, seed) pair starts from ``reset(seed=seed)`` of a new env built by
:func:`~sb3_safe.marathon.step_limit.make_marathon_env` (so the eval env never inherits a training limit), and
the policy sees observations normalised with that checkpoint's own ``VecNormalize`` statistics, frozen. All
checkpoints therefore see the same start states. The seeds' episodes run side by side with one batched
``model.predict`` per step (:func:`evaluate_model`).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecNormalize

from sb3_safe.config.algos import load_algorithm_class
from sb3_safe.marathon.step_limit import make_marathon_env

#: Columns of ``episodes.csv``, in order.
EPISODE_COLUMNS = [
    "run",
    "method",
    "checkpoint",
    "alias_of",
    "num_timesteps",
    "seed",
    "steps",
    "speed",
    "distance",
    "displacement_m",
    "return",
    "cost",
    "ctrl_energy",
    "terminated",
    "capped",
]


@dataclass
class CheckpointTask:
    """Everything a worker process needs to evaluate one checkpoint (picklable)."""

    run: str
    method: str
    checkpoint: int
    num_timesteps: int
    model_path: str
    vecnormalize_path: str | None
    algo: str
    env_id: str
    seeds: list[int]
    eval_limit: int | None = None
    safety_cap: int = 100_000
    deterministic: bool = True
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    aliases: list[int] = field(default_factory=list)
    device: str = "cpu"


class EpisodeCollector:
    """Accumulates the per-step quantities of one evaluation episode.

    Used by :func:`evaluate_model` (:meth:`start`, :meth:`record`, :meth:`row`), and usable as an ``evaluate_policy``
    callback for env 0 of a VecEnv (:meth:`__call__`). Reads ``info["x_velocity"]``, ``info["x_position"]``,
    ``info.get("cost", 0)`` and the action; the start position comes from the reset info (gymnasium v5 MuJoCo envs
    give ``x_position`` there) or, failing that, from ``x_1 - v_1 * dt``.
    """

    def __init__(self, dt: float | None = None) -> None:
        self.dt = dt
        self.steps = 0
        self.sum_velocity = 0.0
        self.has_velocity = True
        self.x_start: float | None = None
        self.x_end: float | None = None
        self.cost = 0.0
        self.ctrl_energy = 0.0
        self.episode_return = 0.0
        self.final_info: dict[str, Any] | None = None

    def start(self, reset_info: dict[str, Any] | None) -> None:
        """Take the start position from the reset info, if it has one."""
        if reset_info and "x_position" in reset_info:
            self.x_start = float(reset_info["x_position"])

    def record(self, info: dict[str, Any], action: Any, reward: float = 0.0, done: bool = False) -> None:
        """Add one step (its ``info``, the action taken, the raw reward); ``done`` closes the episode."""
        if self.steps == 0 and self.x_start is None and "x_position" in info and "x_velocity" in info and self.dt:
            self.x_start = float(info["x_position"]) - float(info["x_velocity"]) * self.dt
        self.steps += 1
        if "x_velocity" in info:
            self.sum_velocity += float(info["x_velocity"])
        else:
            self.has_velocity = False
        if "x_position" in info:
            self.x_end = float(info["x_position"])
        self.cost += float(info.get("cost", 0.0))
        self.ctrl_energy += float(np.sum(np.square(np.asarray(action, dtype=np.float64))))
        self.episode_return += float(reward)
        if done:
            self.final_info = info

    def __call__(self, locals_: dict[str, Any], globals_: dict[str, Any]) -> None:
        i = locals_["i"]
        if i != 0 or self.final_info is not None:
            return
        if self.steps == 0:
            reset_infos = getattr(locals_["env"], "reset_infos", None)
            self.start(reset_infos[0] if reset_infos else None)
        self.record(locals_["info"], locals_["actions"][i], float(locals_["rewards"][i]), bool(locals_["done"]))

    def row(self, episode_return: float | None = None) -> dict[str, Any]:
        """Metrics of the finished episode (``speed``/``distance`` NaN if the env gives no ``x_velocity``).

        :param episode_return: the return to report (default: the sum of the recorded rewards)
        """
        if self.final_info is None:
            raise RuntimeError("the evaluation episode did not finish")
        speed = self.sum_velocity / self.steps if self.has_velocity and self.steps > 0 else math.nan
        displacement = self.x_end - self.x_start if self.x_end is not None and self.x_start is not None else math.nan
        step_info = self.final_info.get("step_limit", {})
        terminated = bool(step_info.get("terminated", not self.final_info.get("TimeLimit.truncated", False)))
        return {
            "steps": self.steps,
            "speed": speed,
            "distance": self.steps * speed,
            "displacement_m": displacement,
            "return": float(self.episode_return if episode_return is None else episode_return),
            "cost": self.cost,
            "ctrl_energy": self.ctrl_energy,
            "terminated": terminated,
            "capped": bool(step_info.get("limit_reached", False)),
        }


def make_eval_env(
    env_id: str,
    limit: int,
    vecnormalize_path: str | None = None,
    env_kwargs: dict[str, Any] | None = None,
) -> VecEnv:
    """Fresh ``DummyVecEnv(Monitor(make_marathon_env(env_id, limit)))`` with frozen VecNormalize stats if given."""
    env_kwargs = dict(env_kwargs or {})
    vec_env: VecEnv = DummyVecEnv([lambda: Monitor(make_marathon_env(env_id, limit, **env_kwargs))])
    if vecnormalize_path is not None:
        vec_env = VecNormalize.load(vecnormalize_path, vec_env)
        vec_env.training = False
        vec_env.norm_reward = False
    return vec_env


def _load_normalizer(vecnormalize_path: str | None, env: gym.Env) -> VecNormalize | None:
    """The checkpoint's frozen ``VecNormalize`` (its spaces checked against ``env``; nothing is stepped), or None."""
    if vecnormalize_path is None:
        return None
    normalizer = VecNormalize.load(vecnormalize_path, DummyVecEnv([lambda: env]))
    normalizer.training = False
    normalizer.norm_reward = False
    return normalizer


def evaluate_model(
    model: BaseAlgorithm,
    env_id: str,
    seeds: list[int],
    eval_limit: int | None = None,
    safety_cap: int = 100_000,
    vecnormalize_path: str | None = None,
    deterministic: bool = True,
    env_kwargs: dict[str, Any] | None = None,
) -> list[dict[str, Any]]:
    """Run one episode per seed; return one metrics dict per seed (keys: ``seed`` and the metric columns).

    Every seed gets a fresh env built by ``make_marathon_env`` and ``reset(seed=seed)``, so every checkpoint
    sees the same start states. The episodes of all seeds run side by side: one batched ``model.predict`` per step
    for the envs still running (observations normalised with the frozen statistics of ``vecnormalize_path``), which
    is several times faster than one ``evaluate_policy`` call per seed and gives the same episodes up to float
    rounding of the batched forward pass.

    :param eval_limit: step limit of the evaluation episodes; None = unlimited, stopped at ``safety_cap``
        (the episode is then flagged ``capped`` and its steps are a lower bound)
    """
    limit = eval_limit if eval_limit is not None else safety_cap
    if limit is None or limit < 1:
        raise ValueError(f"eval_limit or safety_cap must be a positive int, got {eval_limit!r} / {safety_cap!r}")
    env_kwargs = dict(env_kwargs or {})
    envs = [make_marathon_env(env_id, limit, **env_kwargs) for _ in seeds]
    if not isinstance(envs[0].observation_space, gym.spaces.Box):
        raise TypeError(f"checkpoint evaluation needs a Box observation space, got {envs[0].observation_space}")
    try:
        normalizer = _load_normalizer(vecnormalize_path, envs[0])
        collectors, observations = [], []
        for env, seed in zip(envs, seeds, strict=True):
            obs, reset_info = env.reset(seed=int(seed))
            collector = EpisodeCollector(getattr(env.unwrapped, "dt", None))
            collector.start(reset_info)
            collectors.append(collector)
            observations.append(obs)
        active = list(range(len(envs)))
        while active:
            batch: np.ndarray | dict[str, np.ndarray] = np.stack([observations[i] for i in active])
            if normalizer is not None:
                batch = normalizer.normalize_obs(batch)
            actions, _ = model.predict(batch, deterministic=deterministic)
            still_running = []
            for action, i in zip(actions, active, strict=True):
                obs, reward, terminated, truncated, info = envs[i].step(action)
                done = bool(terminated or truncated)
                collectors[i].record(info, action, float(reward), done)
                if done:
                    continue
                observations[i] = obs
                still_running.append(i)
            active = still_running
    finally:
        for env in envs:
            env.close()
    if not collectors[0].has_velocity:
        warnings.warn(f"{env_id} gives no info['x_velocity']: speed and distance are NaN")
    return [{"seed": int(seed), **collector.row()} for seed, collector in zip(seeds, collectors, strict=True)]


def evaluate_checkpoint(task: CheckpointTask) -> list[dict[str, Any]]:
    """Evaluate one checkpoint on all its seeds; rows for ``episodes.csv`` (aliases get copies of the rows)."""
    algo_class = load_algorithm_class(task.algo)
    model = algo_class.load(task.model_path, device=task.device)
    rows = evaluate_model(
        model,
        task.env_id,
        task.seeds,
        eval_limit=task.eval_limit,
        safety_cap=task.safety_cap,
        vecnormalize_path=task.vecnormalize_path,
        deterministic=task.deterministic,
        env_kwargs=task.env_kwargs,
    )
    out = []
    for index, alias_of in [(task.checkpoint, None), *[(alias, task.checkpoint) for alias in task.aliases]]:
        for row in rows:
            out.append(
                {
                    "run": task.run,
                    "method": task.method,
                    "checkpoint": index,
                    "alias_of": alias_of,
                    "num_timesteps": task.num_timesteps,
                    **row,
                }
            )
    return out
