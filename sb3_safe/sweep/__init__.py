"""Sweeps: a grid of (algo, env, seed, overrides) runs on a local process pool or on Ray, with a summary table.

``run_sweep(spec, out_dir, backend="local")`` runs every run of the grid that has no ``result.json`` yet (so a
restarted sweep only does the missing ones), then writes ``summary.csv`` (one row per run: the final policy's
return and cost evaluated stochastically (the verdict) and deterministically, the cost limit, whether the
stochastic cost satisfies it, the last training window, status) and ``summary_aggregated.csv`` (mean ± std over
seeds per algo × env × override). Ray is imported only by the ``ray`` backend.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import pandas as pd

from sb3_safe.sweep.runner import SweepInterrupted, read_result, run_local, run_one, run_serial
from sb3_safe.sweep.spec import SweepSpec

BACKENDS = ("local", "ray", "serial")
#: one row per run; ``*_stochastic`` is the final policy evaluated with sampled actions (the constraint's verdict,
#: ``satisfied``), ``*_deterministic`` with its mean action, ``train_*`` the last training window
SUMMARY_COLUMNS = [
    "algo",
    "env",
    "override",
    "seed",
    "status",
    "return_stochastic",
    "return_stochastic_std",
    "cost_stochastic",
    "cost_stochastic_std",
    "return_deterministic",
    "cost_deterministic",
    "cost_limit",
    "satisfied",
    "train_return",
    "train_cost",
    "train_violation",
    "n_timesteps",
    "train_seconds",
    "steps_per_second",
    "error",
    "run_dir",
]
AGGREGATED_COLUMNS = [
    "algo",
    "env",
    "override",
    "n_seeds",
    "return_stochastic_mean",
    "return_stochastic_std",
    "cost_stochastic_mean",
    "cost_stochastic_std",
    "cost_deterministic_mean",
    "cost_limit",
    "satisfied_fraction",
]


def summarize(rows: list[dict[str, Any]], out_dir: str | Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Write ``summary.csv`` (per run) and ``summary_aggregated.csv`` (mean ± std over seeds, stochastic
    evaluation; ``satisfied_fraction``: seeds whose stochastic cost is within the limit); return both."""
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
                "return_stochastic_mean": frame["return_stochastic"].mean(),
                "return_stochastic_std": frame["return_stochastic"].std(ddof=0),
                "cost_stochastic_mean": frame["cost_stochastic"].mean(),
                "cost_stochastic_std": frame["cost_stochastic"].std(ddof=0),
                "cost_deterministic_mean": frame["cost_deterministic"].mean(),
                "cost_limit": frame["cost_limit"].iloc[0],
                "satisfied_fraction": satisfied.mean() if len(satisfied) else float("nan"),
            }
        )
    aggregated = pd.DataFrame(groups, columns=AGGREGATED_COLUMNS)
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
    :raises SweepInterrupted: on Ctrl-C, after the runs in flight were marked and the summaries written
    """
    root = Path(out_dir if out_dir is not None else spec.out).resolve()
    try:
        rows = run_specs(spec.runs(root), backend, workers, address, num_cpus, on_result)
    except SweepInterrupted as interrupted:
        summarize(interrupted.rows, root)  # the summary of what finished
        raise
    return summarize(rows, root)


def run_specs(
    specs: list[dict[str, Any]],
    backend: str = "local",
    workers: int = 2,
    address: str | None = None,
    num_cpus: int | None = None,
    on_result: Callable[[dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """Run run dicts (:func:`run_one`'s) on a backend, skipping finished runs; one row per spec, in order.

    :param specs: the runs
    :param backend: ``"local"``, ``"ray"`` or ``"serial"``
    :param workers: local worker processes
    :param address: Ray cluster address (None: a local Ray instance with ``num_cpus`` CPUs)
    :param num_cpus: CPUs of a local Ray instance
    :param on_result: called with each run's row when it is known
    """
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}: use one of {', '.join(BACKENDS)}.")
    if backend == "local":
        return run_local(specs, workers=workers, on_result=on_result)
    if backend == "serial":
        return run_serial(specs, on_result=on_result)
    from sb3_safe.sweep.ray_backend import run_ray

    return run_ray(specs, address=address, num_cpus=num_cpus, on_result=on_result)


__all__ = [
    "BACKENDS",
    "SweepInterrupted",
    "SweepSpec",
    "read_result",
    "run_local",
    "run_one",
    "run_serial",
    "run_specs",
    "run_sweep",
    "summarize",
]
