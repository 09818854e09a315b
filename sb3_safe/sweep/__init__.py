"""Sweeps: a grid of (algo, env, seed, overrides) runs on a local process pool or on Ray, with a summary table.

``run_sweep(spec, out_dir, backend="local")`` (:mod:`~sb3_safe.sweep.backends`) runs every run of the grid
(:mod:`~sb3_safe.sweep.spec`) that has no ``result.json`` yet, each with :func:`~sb3_safe.sweep.runner.run_one`,
then writes ``summary.csv`` (one row per run: the final policy's return and cost evaluated stochastically (the
verdict) and deterministically, the cost limit, whether the stochastic cost satisfies it, the last training
window, status) and ``summary_aggregated.csv`` (mean ± std over seeds per algo × env × override;
:mod:`~sb3_safe.sweep.summary`). The command line is :mod:`~sb3_safe.sweep.command`.
"""

from sb3_safe.sweep.backends import BACKENDS, run_specs, run_sweep
from sb3_safe.sweep.local_backend import run_local, run_serial
from sb3_safe.sweep.runner import SweepInterrupted, read_result, run_one
from sb3_safe.sweep.spec import SweepSpec
from sb3_safe.sweep.summary import AGGREGATED_COLUMNS, SUMMARY_COLUMNS, write_summaries

__all__ = [
    "AGGREGATED_COLUMNS",
    "BACKENDS",
    "SUMMARY_COLUMNS",
    "SweepInterrupted",
    "SweepSpec",
    "read_result",
    "run_local",
    "run_one",
    "run_serial",
    "run_specs",
    "run_sweep",
    "write_summaries",
]
