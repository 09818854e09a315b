"""``sb3-safe sweep GRID.yml``: the command line of the sweeps (the CLI's ``sweep`` subcommand)."""

from __future__ import annotations

import argparse
import os
from typing import Any

from sb3_safe.cli_arguments import CHECKPOINT_EVERY_HELP, checkpoint_period, positive_int
from sb3_safe.plotting import plot_learning_curves
from sb3_safe.sweep import SweepInterrupted, SweepSpec, run_sweep


def add_sweep_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``sb3-safe sweep GRID.yml``."""
    parser = subparsers.add_parser(
        "sweep",
        help="run a grid of algos x envs x seeds x overrides locally or on Ray; resumable; writes summary.csv",
        description=(
            "Run every (algo, env, override, seed) of GRID.yml in its own folder <out>/<algo>/<env>/[<override>/]seed_<s>. "
            "Finished runs (with result.json) are skipped and unfinished ones continue from their last resume checkpoint, "
            "so re-running the command resumes the sweep; a failed or crashed run is reported and the others go on; "
            "Ctrl-C marks the runs in flight as interrupted and writes "
            "the summary of what finished. Writes <out>/summary.csv (per run) and <out>/summary_aggregated.csv (mean "
            "and std over seeds). The verdict is the final policy's stochastic cost (sampled actions, the policy the "
            "constraint is on); the deterministic one is reported beside it. Grid keys: see sb3_safe/sweep/spec.py."
        ),
    )
    parser.add_argument("grid", metavar="GRID.yml", help="the grid file (algos, envs, seeds, overrides, ...)")
    parser.add_argument(
        "--backend",
        choices=["local", "ray", "serial"],
        default="local",
        help="local worker processes (default), Ray, or serial (in this process, for debugging)",
    )
    parser.add_argument("--workers", type=positive_int, default=2, help="local worker processes (default 2)")
    parser.add_argument("--address", default=None, help="Ray cluster address, e.g. auto (default: start a local Ray)")
    parser.add_argument("--num-cpus", type=positive_int, default=None, help="CPUs of a local Ray instance")
    parser.add_argument("--out", default=None, help="sweep folder (default: the grid's out, else sweeps/<grid name>)")
    parser.add_argument("--plot", action="store_true", help="also write the learning curves to <out>/plots/")
    parser.add_argument(
        "--checkpoint-every", type=checkpoint_period, default="default", metavar="PERIOD", help=CHECKPOINT_EVERY_HELP
    )
    parser.add_argument(
        "--dry-run",
        action="store_true",
        help="validate the grid, build every (algo, env, override) once (envs and model), list the runs; train nothing",
    )
    parser.set_defaults(handler=run_sweep_command)
    return parser


def print_run_row(row: dict[str, Any]) -> None:
    """One line per run as it finishes: the stochastic policy's return and cost (the verdict), the deterministic cost."""
    where = f"{row['algo']} {row['env']}" + (f" {row['override']}" if row.get("override") else "") + f" seed {row['seed']}"
    if row.get("status") != "done":
        hint = "" if row.get("status") == "not started" else f"  (see {row['run_dir']}/error.txt)"
        print(f"  {row['status'].upper():8s} {where}: {row.get('error')}{hint}", flush=True)
        return
    tag = "skipped" if row.get("skipped") else "done"
    satisfied = {True: "ok", False: "VIOLATED", None: "no cost"}[row.get("satisfied")]
    print(
        f"  {tag:8s} {where}: stochastic policy return {row['return_stochastic']:.2f}, cost {row['cost_stochastic']:.2f} "
        f"(limit {row['cost_limit']:g}, {satisfied}); deterministic policy cost {row['cost_deterministic']:.2f}",
        flush=True,
    )


def run_sweep_command(args: argparse.Namespace) -> int:
    """The ``sweep`` subcommand; exit code 0 when every run finished, 1 otherwise, 130 after Ctrl-C."""
    import pandas as pd

    spec = SweepSpec.from_yaml(args.grid)
    out = args.out or spec.out
    runs = spec.runs(out)
    print(f"sweep {args.grid}: {len(runs)} runs into {os.path.abspath(out)} ({args.backend} backend)", flush=True)
    if args.dry_run:
        built = spec.check_constructors(str(args.grid))
        print(f"built every (algo, env, override) once ({built}): the algorithms accept the settings. Runs:")
        for run in runs:
            print(f"  {run['run_dir']}")
        return 0
    try:
        per_run, aggregated = run_sweep(
            spec,
            out,
            backend=args.backend,
            workers=args.workers,
            address=args.address,
            num_cpus=args.num_cpus,
            on_result=print_run_row,
            checkpoint_every=args.checkpoint_every,
        )
    except SweepInterrupted as interrupted:
        print("\n" + interrupted.summary(os.path.join(out, "summary.csv")), flush=True)
        return 130
    with pd.option_context("display.width", 160, "display.max_columns", 20):
        print("\nMean and std over seeds (the final policy evaluated stochastically; deterministic cost beside):")
        print(aggregated.drop(columns=["cost_limit"]).round(2).to_string(index=False))
    if args.plot:
        pngs = plot_learning_curves([out], os.path.join(out, "plots"))
        print("curves: " + ", ".join(map(str, pngs)))
    not_done = per_run[per_run["status"] != "done"]
    print(f"\nwrote {os.path.join(out, 'summary.csv')} and summary_aggregated.csv")
    if len(not_done):
        print(f"{len(not_done)} of {len(per_run)} runs did not finish; run the same command again to retry them.")
        return 1
    return 0
