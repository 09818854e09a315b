"""Running a sweep: the grid's runs on a backend (local processes, Ray, or this process), then the summaries.

``run_sweep(spec, out_dir, backend="local")`` runs every run of the grid that has no ``result.json`` yet (so a
restarted sweep only does the missing ones), then writes the summaries (:mod:`sb3_safe.sweep.summary`). Ray is
imported only by the ``ray`` backend.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import pandas as pd

from sb3_safe.sweep.local_backend import run_local, run_serial
from sb3_safe.sweep.ray_backend import run_ray
from sb3_safe.sweep.runner import SweepInterrupted, check_finished_runs
from sb3_safe.sweep.spec import SweepSpec
from sb3_safe.sweep.summary import write_summaries

BACKENDS = ("local", "ray", "serial")


def run_sweep(
    spec: SweepSpec,
    out_dir: str | Path | None = None,
    backend: str = "local",
    workers: int = 2,
    address: str | None = None,
    num_cpus: int | None = None,
    on_result: Callable[[dict[str, Any]], None] | None = None,
    checkpoint_every: str | None = "default",
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Run the grid (skipping finished runs) and write the summaries into the sweep folder.

    :param spec: the grid
    :param out_dir: the sweep folder (None: ``spec.out``)
    :param backend: ``"local"`` (spawned worker processes, default), ``"ray"``, or ``"serial"`` (in this process)
    :param workers: local worker processes
    :param address: Ray cluster address (None: a local Ray instance with ``num_cpus`` CPUs)
    :param num_cpus: CPUs of a local Ray instance
    :param on_result: called with each run's row when it is known
    :param checkpoint_every: the runs' resume-checkpoint period (``"default"``: 10 minutes; None: none)
    :return: the per-run and the aggregated tables
    :raises SweepInterrupted: on Ctrl-C, after the runs in flight were marked and the summaries written
    """
    root = Path(out_dir if out_dir is not None else spec.out).resolve()
    try:
        specs = [{**run, "checkpoint_every": checkpoint_every} for run in spec.runs(root)]
        rows = run_specs(specs, backend, workers, address, num_cpus, on_result)
    except SweepInterrupted as interrupted:
        write_summaries(interrupted.rows, root)  # the summary of what finished
        raise
    return write_summaries(rows, root)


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
    :raises RunConflictError: before any run starts, when finished runs in the folders were made with other
        settings (see :func:`~sb3_safe.sweep.runner.check_finished_runs`)
    """
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}: use one of {', '.join(BACKENDS)}.")
    check_finished_runs(specs)
    if backend == "local":
        return run_local(specs, workers=workers, on_result=on_result)
    if backend == "serial":
        return run_serial(specs, on_result=on_result)

    return run_ray(specs, address=address, num_cpus=num_cpus, on_result=on_result)
