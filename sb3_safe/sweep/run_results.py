"""A finished run's evaluation and its result files (``eval_episodes.csv``, the training summary of
``episodes.csv``), for :func:`~sb3_safe.sweep.runner.run_one`; a run with k constraints keeps one figure set per
constraint (``docs/algorithms/constraints.rst``)."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any, cast

import numpy as np
import pandas as pd
from stable_baselines3.common.evaluation import evaluate_policy

from sb3_safe.common.costs import MissingCostError
from sb3_safe.common.evaluation import evaluate_safe_policy

#: the evaluation episodes of the final policy, one row per episode (both modes): every evaluated figure of
#: ``result.json`` can be recomputed from it
EVAL_EPISODES_FILE = "eval_episodes.csv"
EVAL_EPISODES_COLUMNS = ["mode", "episode", "seed", "eval_env_seed", "return", "cost", "length"]
#: training episodes averaged for the "last training window" figures (SB3's stats window)
TRAIN_WINDOW = 100


def constraint_results(result: dict[str, Any], limits: list[float], episodes_csv: Path) -> list[dict[str, Any]]:
    """A k-constraint run's figures per constraint, each with a one-constraint run's keys (``cost_stochastic``,
    ``cost_stochastic_se``, ``cost_limit``, ``satisfied``, ``train_cost``, ``train_violation``, ...): what the report
    views as one run per constraint. The per-constraint keys ``..._c<i>...`` of :func:`evaluate_run` leave ``result``."""
    constraints = []
    for index, limit in enumerate(limits):
        tag = f"_c{index}"
        keys = [key for key in result if re.fullmatch(rf"cost_[a-z]+{tag}(_std|_se)?", key)]
        figures: dict[str, Any] = {key.replace(tag, ""): result.pop(key) for key in keys}
        figures["cost_limit"] = float(limit)
        figures["satisfied"] = bool(figures["cost_stochastic"] <= limit)
        training = training_summary(episodes_csv, float(limit), cost_column=f"cost_{index}")
        figures.update(train_cost=training["train_cost"], train_violation=training["train_violation"])
        constraints.append(figures)
    return constraints


def evaluate_run(
    model: Any,
    env: Any,
    n_episodes: int,
    deterministic: bool,
    cost_key: str,
    mode: str,
    episodes: list[dict[str, Any]],
    n_costs: int = 1,
) -> dict[str, float]:
    """Evaluate ``n_episodes`` episodes; append one row per episode (``mode``, ``episode``, ``return``, ``cost``,
    ``length``, and ``success`` on an env that reports ``info["is_success"]``) to ``episodes`` and return their
    summary, keys suffixed with ``mode``: the mean, the std over the episodes (``np.std``, ddof 0, as in results made
    before the standard errors) and the standard error of the mean (sample std / sqrt(n)); ``success_<mode>``, the
    success rate, on such an env."""

    try:
        evaluation = evaluate_safe_policy(
            model, env, n_eval_episodes=n_episodes, deterministic=deterministic, cost_info_key=cost_key, n_costs=n_costs
        )
        returns, costs, lengths = evaluation.returns, evaluation.costs, evaluation.lengths
        successes = evaluation.successes if len(evaluation.successes) == len(returns) else []
    except MissingCostError:  # a baseline on a cost-free env: returns only
        # return_episode_rewards=True: the per-episode lists (SB3 types both of its return forms)
        returns, lengths = cast(
            tuple[list[float], list[int]],
            evaluate_policy(model, env, n_eval_episodes=n_episodes, deterministic=deterministic, return_episode_rewards=True),
        )
        costs, successes = [], []
    nan = float("nan")
    if n_costs > 1:  # k constraints: an episode's cost is k costs, summarised per constraint (keys ..._c<i>)
        matrix = np.asarray(costs, dtype=float).reshape(len(returns), n_costs)
        for index, (ret, length) in enumerate(zip(returns, lengths, strict=True)):
            row = {"mode": mode, "episode": index, "return": float(ret), "length": int(length)}
            episodes.append({**row, **{f"cost_{i}": float(matrix[index, i]) for i in range(n_costs)}})
        per_constraint: dict[str, float] = {}
        for i in range(n_costs):
            per_constraint[f"cost_{mode}_c{i}"] = float(matrix[:, i].mean())
            per_constraint[f"cost_{mode}_c{i}_std"] = float(matrix[:, i].std())
            per_constraint[f"cost_{mode}_c{i}_se"] = standard_error(matrix[:, i])
        return {
            f"return_{mode}": float(np.mean(returns)),
            f"return_{mode}_std": float(np.std(returns)),
            f"return_{mode}_se": standard_error(returns),
            **per_constraint,
        }
    for index, (ret, length) in enumerate(zip(returns, lengths, strict=True)):
        cost = float(costs[index]) if costs else nan
        episode = {"mode": mode, "episode": index, "return": float(ret), "cost": cost, "length": int(length)}
        if successes:  # goal envs (info["is_success"] at the episode's end, SB3's key)
            episode["success"] = successes[index]
        episodes.append(episode)
    summary = {} if not successes else {f"success_{mode}": float(np.mean(successes))}
    return {
        **summary,
        f"return_{mode}": float(np.mean(returns)),
        f"return_{mode}_std": float(np.std(returns)),
        f"return_{mode}_se": standard_error(returns),
        f"cost_{mode}": float(np.mean(costs)) if costs else nan,
        f"cost_{mode}_std": float(np.std(costs)) if costs else nan,
        f"cost_{mode}_se": standard_error(costs) if costs else nan,
    }


def standard_error(values: Any) -> float:
    """The standard error of the mean of ``values``: sample std (ddof 1) / sqrt(n); NaN with fewer than 2."""
    array = np.asarray(values, dtype=float)
    return float(array.std(ddof=1) / np.sqrt(len(array))) if len(array) > 1 else float("nan")


def write_eval_episodes(run_dir: str | Path, episodes: list[dict[str, Any]], n_costs: int = 1) -> Path:
    """Write ``eval_episodes.csv`` (columns :data:`EVAL_EPISODES_COLUMNS`; with k constraints ``cost_0`` ..
    ``cost_<k-1>`` in place of ``cost``) into ``run_dir``."""
    path = Path(run_dir) / EVAL_EPISODES_FILE
    columns = list(EVAL_EPISODES_COLUMNS)
    if n_costs > 1:
        at = columns.index("cost")
        columns[at : at + 1] = [f"cost_{i}" for i in range(n_costs)]
    if episodes and "success" in episodes[0]:
        columns.append("success")
    pd.DataFrame(episodes, columns=columns).to_csv(path, index=False)
    return path


def read_eval_episodes(run_dir: str | Path) -> Any:
    """A run's evaluation episodes (``eval_episodes.csv``) as a DataFrame, or None for a run made before they were
    stored."""

    path = Path(run_dir) / EVAL_EPISODES_FILE
    return pd.read_csv(path) if path.is_file() else None


def training_summary(
    episodes_csv: str | Path, cost_limit: float | None, window: int = TRAIN_WINDOW, cost_column: str = "cost"
) -> dict[str, float]:
    """From a run's ``episodes.csv``: mean return and cost of the last ``window`` training episodes, the number of
    episodes, and the training violation ``Σ_episodes max(0, C_e − d)`` (the area above the limit: how much
    cost beyond the limit the agent incurred while learning). ``cost_column``: the cost of one constraint of a
    k-constraint run (``cost_<i>``); ``cost_limit`` None: no cost figures."""

    path = Path(episodes_csv)
    frame = pd.read_csv(path) if path.is_file() else pd.DataFrame(columns=["return", cost_column])
    nan = float("nan")
    if frame.empty:
        return {"train_return": nan, "train_cost": nan, "train_episodes": 0, "train_violation": nan}
    last = frame.tail(window)
    if cost_limit is None:
        return {"train_return": float(last["return"].mean()), "train_episodes": len(frame)}
    return {
        "train_return": float(last["return"].mean()),
        "train_cost": float(last[cost_column].mean()),
        "train_episodes": len(frame),
        "train_violation": float(np.clip(frame[cost_column].to_numpy() - cost_limit, 0.0, None).sum()),
    }
