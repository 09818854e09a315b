"""Evaluation of one checkpoint on fixed seeds: one fresh env and one ``evaluate_policy`` call per seed.

Every (checkpoint, seed) pair starts from ``reset(seed=seed)`` of a new env built by
:func:`~sb3_safe.wrappers.step_limit.make_marathon_env` (so the eval env never inherits a training limit),
wrapped in ``Monitor`` and ``DummyVecEnv``, with that checkpoint's own ``VecNormalize`` statistics frozen
(``training=False, norm_reward=False``). All checkpoints therefore see the same start states.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecNormalize

from sb3_safe.callbacks.checkpoints import load_algorithm_class
from sb3_safe.wrappers.step_limit import make_marathon_env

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
    """``evaluate_policy`` callback that accumulates the per-step quantities of one episode of env 0.

    Reads ``info["x_velocity"]``, ``info["x_position"]``, ``info.get("cost", 0)`` and the action from the
    callback's locals; the start position comes from the reset info (gymnasium v5 MuJoCo envs give
    ``x_position`` there) or, failing that, from ``x_1 - v_1 * dt``.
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
        self.final_info: dict[str, Any] | None = None

    def __call__(self, locals_: dict[str, Any], globals_: dict[str, Any]) -> None:
        i = locals_["i"]
        if i != 0 or self.final_info is not None:
            return
        info = locals_["info"]
        action = np.asarray(locals_["actions"][i], dtype=np.float64)
        if self.steps == 0:
            self.x_start = self._start_position(locals_["env"], info)
        self.steps += 1
        if "x_velocity" in info:
            self.sum_velocity += float(info["x_velocity"])
        else:
            self.has_velocity = False
        if "x_position" in info:
            self.x_end = float(info["x_position"])
        self.cost += float(info.get("cost", 0.0))
        self.ctrl_energy += float(np.sum(np.square(action)))
        if locals_["done"]:
            self.final_info = info

    def _start_position(self, env: VecEnv, info: dict[str, Any]) -> float | None:
        reset_infos = getattr(env, "reset_infos", None)
        if reset_infos and "x_position" in reset_infos[0]:
            return float(reset_infos[0]["x_position"])
        if "x_position" in info and "x_velocity" in info and self.dt is not None:
            return float(info["x_position"]) - float(info["x_velocity"]) * self.dt
        return None

    def row(self, episode_return: float) -> dict[str, Any]:
        """Metrics of the finished episode (``speed``/``distance`` NaN if the env gives no ``x_velocity``)."""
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
            "return": float(episode_return),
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

    :param eval_limit: step limit of the evaluation episodes; None = unlimited, stopped at ``safety_cap``
        (the episode is then flagged ``capped`` and its steps are a lower bound)
    """
    limit = eval_limit if eval_limit is not None else safety_cap
    if limit is None or limit < 1:
        raise ValueError(f"eval_limit or safety_cap must be a positive int, got {eval_limit!r} / {safety_cap!r}")
    rows = []
    for seed in seeds:
        vec_env = make_eval_env(env_id, limit, vecnormalize_path, env_kwargs)
        try:
            try:
                dt = float(vec_env.get_attr("dt")[0])
            except AttributeError:
                dt = None
            vec_env.seed(int(seed))
            collector = EpisodeCollector(dt)
            returns, _ = evaluate_policy(
                model,
                vec_env,
                n_eval_episodes=1,
                deterministic=deterministic,
                callback=collector,
                return_episode_rewards=True,
                warn=False,
            )
            row = collector.row(returns[0])
            if not collector.has_velocity:
                warnings.warn(f"{env_id} gives no info['x_velocity']: speed and distance are NaN")
        finally:
            vec_env.close()
        rows.append({"seed": int(seed), **row})
    return rows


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
