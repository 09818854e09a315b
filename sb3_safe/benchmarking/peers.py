"""A peer library's published figures beside ours, and the time each run takes to reach them.

A suite's ``peers`` block (:class:`~sb3_safe.benchmarking.suite.PeerFigures`) gives, per env and config label, the
peer's figure (FSRL publishes training curves: the training-episode return at the budget). For every finished run
of a label with a figure, :func:`time_to_target` finds where our training curve first reaches it within the cost
limit; ``peers.csv`` holds one row per run, and ``table.md`` a section per env
(:func:`sb3_safe.benchmarking.markdown.peer_section`; ``docs/tools/benchmark.rst``).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from sb3_safe.sweep.runner import EPISODES_FILE

#: training episodes in the curve's window: the same as the table's "return (train)" (the last 100 episodes)
WINDOW = 100
PEER_RUN_COLUMNS = [
    "env",
    "label",
    "seed",
    "peer",
    "peer_return",
    "peer_cost",
    "train_return",
    "train_cost",
    "cost_limit",
    "steps_to_peer",
    "minutes_to_peer",
    "steps_per_second",
]


def time_to_target(episodes: pd.DataFrame, target: float, cost_limit: float, window: int = WINDOW) -> int | None:
    """The env steps at which the training curve first reaches ``target`` with its cost within ``cost_limit``.

    The curve is the mean over the last ``window`` training episodes (return and cost, as SB3's
    ``rollout/ep_rew_mean``), from the first full window on; the step of an episode is the ``timesteps`` column of
    ``episodes.csv`` (the env steps done when it was logged). None when the curve never gets there.
    """
    if len(episodes) < window:
        return None
    returns = episodes["return"].astype(float).rolling(window).mean()
    costs = episodes["cost"].astype(float).rolling(window).mean()
    reached = np.flatnonzero(((returns >= target) & (costs <= cost_limit)).to_numpy())
    return int(episodes["timesteps"].iloc[reached[0]]) if len(reached) else None


def read_training_episodes(path: Path) -> pd.DataFrame:
    """A run's ``episodes.csv``, or the ``episodes.csv.gz`` an export wrote beside it; empty when neither exists."""
    for candidate in (path, path.with_name(path.name + ".gz")):
        if candidate.is_file():
            return pd.read_csv(candidate)
    return pd.DataFrame(columns=["timesteps", "return", "length", "cost"])


def peer_runs(specs: list[dict[str, Any]], rows: list[dict[str, Any]], peers: Any) -> pd.DataFrame:
    """One row per finished run whose (env, label) has a figure of ``peers`` (:data:`PEER_RUN_COLUMNS`):
    the figure, the run's final training window, the env steps to the figure and the wall minutes of one core to
    get there (the steps over the run's training steps/s: one run per worker process, one torch thread)."""

    records = []
    for spec, row in zip(specs, rows, strict=True):
        value = peers.value(spec["env"], spec["label"]) if peers is not None else None
        if value is None or row.get("status") != "done":
            continue
        episodes = read_training_episodes(Path(spec["run_dir"]) / EPISODES_FILE)
        limit = float(row["cost_limit"])
        steps = time_to_target(episodes, value[0], limit)
        speed = float(row.get("steps_per_second", math.nan))
        records.append(
            {
                "env": spec["env"],
                "label": spec["label"],
                "seed": spec["seed"],
                "peer": peers.name,
                "peer_return": value[0],
                "peer_cost": math.nan if value[1] is None else value[1],
                "train_return": row.get("train_return", math.nan),
                "train_cost": row.get("train_cost", math.nan),
                "cost_limit": limit,
                "steps_to_peer": math.nan if steps is None else steps,
                "minutes_to_peer": math.nan if steps is None or not speed > 0 else steps / speed / 60.0,
                "steps_per_second": speed,
            }
        )
    return pd.DataFrame(records, columns=PEER_RUN_COLUMNS)
