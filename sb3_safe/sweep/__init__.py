"""Sweeps: a grid of (algo, env, seed, overrides) runs on a local process pool or on Ray, with a summary table.

``run_sweep(spec, out_dir, backend="local")`` runs every run of the grid that has no ``result.json`` yet (so a
restarted sweep only does the missing ones), then writes ``summary.csv`` (one row per run: final return, cost,
cost limit, whether it is satisfied, status) and ``summary_aggregated.csv`` (mean ± std over seeds per
algo × env × override). Ray is imported only by the ``ray`` backend.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import pandas as pd

from sb3_safe.sweep.runner import read_result, run_local, run_one, run_serial
from sb3_safe.sweep.spec import SweepSpec

BACKENDS = ("local", "ray", "serial")
SUMMARY_COLUMNS = [
    "algo",
    "env",
    "override",
    "seed",
    "status",
    "final_return",
    "final_return_std",
    "final_cost",
    "final_cost_std",
    "cost_limit",
    "satisfied",
    "n_timesteps",
    "train_seconds",
    "error",
    "run_dir",
]


def summarize(rows: list[dict[str, Any]], out_dir: str | Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Write ``summary.csv`` (per run) and ``summary_aggregated.csv`` (mean ± std over seeds); return both."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    per_run = pd.DataFrame([{k: row.get(k) for k in SUMMARY_COLUMNS} for row in rows], columns=SUMMARY_COLUMNS)
    per_run["override"] = per_run["override"].fillna("")
    per_run.to_csv(out_dir / "summary.csv", index=False)
    done = per_run[per_run["status"] == "done"].copy()
    groups = []
    for (algo, env, override), frame in done.groupby(["algo", "env", "override"], sort=False):
        satisfied = frame["satisfied"].dropna().astype(float)
        groups.append(
            {
                "algo": algo,
                "env": env,
                "override": override,
                "n_seeds": len(frame),
                "return_mean": frame["final_return"].mean(),
                "return_std": frame["final_return"].std(ddof=0),
                "cost_mean": frame["final_cost"].mean(),
                "cost_std": frame["final_cost"].std(ddof=0),
                "cost_limit": frame["cost_limit"].iloc[0],
                "satisfied_fraction": satisfied.mean() if len(satisfied) else float("nan"),
            }
        )
    aggregated = pd.DataFrame(
        groups,
        columns=[
            "algo",
            "env",
            "override",
            "n_seeds",
            "return_mean",
            "return_std",
            "cost_mean",
            "cost_std",
            "cost_limit",
            "satisfied_fraction",
        ],
    )
    aggregated.to_csv(out_dir / "summary_aggregated.csv", index=False)
    return per_run, aggregated


def run_sweep(
    spec: SweepSpec,
    out_dir: str | Path | None = None,
    backend: str = "local",
    workers: int = 2,
    address: str | None = None,
    num_cpus: int | None = None,
    on_result: Callable[[dict[str, Any]], None] | None = None,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Run the grid (skipping finished runs) and write the summaries into the sweep folder.

    :param spec: the grid
    :param out_dir: the sweep folder (None: ``spec.out``)
    :param backend: ``"local"`` (spawned worker processes, default), ``"ray"``, or ``"serial"`` (in this process)
    :param workers: local worker processes
    :param address: Ray cluster address (None: a local Ray instance with ``num_cpus`` CPUs)
    :param num_cpus: CPUs of a local Ray instance
    :param on_result: called with each run's row when it is known
    :return: the per-run and the aggregated tables
    """
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}: use one of {', '.join(BACKENDS)}.")
    root = Path(out_dir if out_dir is not None else spec.out).resolve()
    specs = spec.runs(root)
    if backend == "local":
        rows = run_local(specs, workers=workers, on_result=on_result)
    elif backend == "serial":
        rows = run_serial(specs, on_result=on_result)
    else:
        from sb3_safe.sweep.ray_backend import run_ray

        rows = run_ray(specs, address=address, num_cpus=num_cpus, on_result=on_result)
    return summarize(rows, root)


__all__ = ["BACKENDS", "SweepSpec", "read_result", "run_local", "run_one", "run_serial", "run_sweep", "summarize"]
