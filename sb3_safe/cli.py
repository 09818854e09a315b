"""The ``sb3-safe`` console script (also ``python -m sb3_safe.cli``).

Subcommands: ``select`` (offline checkpoint model selection), ``train`` and ``enjoy`` (rl-zoo3 with sb3-safe's
algorithms and packaged configs), ``sweep`` (grids on local processes or Ray), ``plot`` (learning curves) and
``run`` (the main job of ``make run``) and ``benchmark`` (learning benchmark suites, tables and curves).
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

from sb3_safe.benchmarking.command import add_benchmark_parser
from sb3_safe.cli_arguments import json_dict, positive_int
from sb3_safe.config.errors import run_reporting_errors
from sb3_safe.main_job.command import add_run_parser
from sb3_safe.plotting import plot_learning_curves
from sb3_safe.sweep.command import add_sweep_parser
from sb3_safe.version import __version__
from sb3_safe.zoo.enjoy import main as zoo_enjoy_main
from sb3_safe.zoo.train import main as zoo_train_main

# --- select (sb3_safe.selection) -------------------------------------------------------------------------------------


def add_select_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``sb3-safe select RUN_DIR... --env ID``."""
    parser = subparsers.add_parser(
        "select",
        help="evaluate every checkpoint of training runs on fixed seeds and pick Last/BestSteps/BestSpeed/BestDistance",
        description=(
            "Evaluate every checkpoint (EvenCheckpointCallback sidecars) of each RUN_DIR on K seeds with a fresh env "
            "per (checkpoint, seed), then write episodes.csv, checkpoints.csv, selection.json, summary.csv and "
            "plots/<run>.png."
        ),
    )
    parser.add_argument("run_dirs", nargs="+", metavar="RUN_DIR", help="folders holding the checkpoints of one run each")
    parser.add_argument("--env", dest="env_id", default=None, help="gymnasium id to evaluate on (default: from sidecars)")
    parser.add_argument("--n-seeds", type=positive_int, default=10, help="evaluate on seeds 0..K-1 (default 10)")
    parser.add_argument("--seeds", type=int, nargs="+", default=None, help="explicit seed list (overrides --n-seeds)")
    parser.add_argument(
        "--eval-limit", type=positive_int, default=None, help="step limit of evaluation episodes (default: unlimited)"
    )
    parser.add_argument(
        "--safety-cap", type=positive_int, default=100_000, help="step cap of unlimited episodes (default 100000)"
    )
    parser.add_argument("--stochastic", action="store_true", help="sample actions instead of deterministic ones")
    parser.add_argument(
        "--distance-rule",
        choices=["product_of_means", "mean_of_products"],
        default="product_of_means",
        help="Distance = Steps x Speed (default, reference code) or the mean per-episode distance",
    )
    parser.add_argument("--workers", type=positive_int, default=1, help="evaluation processes (default 1)")
    parser.add_argument("--env-kwargs", type=json_dict, default=None, help="JSON object passed to gym.make")
    parser.add_argument("--method", default=None, help="method label for all runs (default: from sidecars)")
    parser.add_argument("--algo", default=None, help="algorithm class if sidecars lack it: PPO, A2C, TRPO or module:Class")
    parser.add_argument("--out", default=None, help="output folder (default RUN_DIR/selection, or <common parent>/selection)")
    parser.add_argument("--bootstrap", type=int, default=2000, help="bootstrap resamples for CIs over runs (0: none)")
    parser.add_argument("--no-plot", action="store_true", help="do not write the PNGs")
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    parser.set_defaults(handler=_run_select)
    return parser


def _run_select(args: argparse.Namespace) -> int:
    # the selection draws with matplotlib and tabulates with pandas: loaded when the command runs, not for --help
    import pandas as pd

    from sb3_safe.selection import CheckpointSelection, default_out_dir, headline_table

    seeds = args.seeds if args.seeds is not None else range(args.n_seeds)
    selection = CheckpointSelection(
        args.run_dirs,
        env_id=args.env_id,
        seeds=seeds,
        eval_limit=args.eval_limit,
        safety_cap=args.safety_cap,
        deterministic=not args.stochastic,
        distance_rule=args.distance_rule,
        n_workers=args.workers,
        env_kwargs=args.env_kwargs,
        method=args.method,
        algo=args.algo,
        n_bootstrap=args.bootstrap,
        progress_bar=not args.no_progress,
    )
    out_dir = args.out or default_out_dir(args.run_dirs)
    result = selection.run(out_dir, plot=not args.no_plot)
    with pd.option_context("display.width", 160, "display.max_columns", 20):
        for run, run_selection in result.selection.items():
            picks = ", ".join(f"{rule}=k{p['checkpoint']}" for rule, p in run_selection["rules"].items() if p is not None)
            flag = "" if run_selection["complete"] else f"  (missing checkpoints {run_selection['missing']})"
            print(f"{run} [{run_selection['method']}]: {picks}{flag}")
            for k in sorted({p["checkpoint"] for p in run_selection["rules"].values() if p is not None}):
                pick = next(p for p in run_selection["rules"].values() if p is not None and p["checkpoint"] == k)
                also = f" (also stands for k{', k'.join(map(str, pick['aliases']))})" if pick.get("aliases") else ""
                print(f"  k{k}{also}: {pick.get('model_path')}")
        print("\nMedian over runs:")
        print(headline_table(result.summary).round(3).to_string())
    plots = "" if args.no_plot else ", plots/"
    print(f"\nwrote {out_dir}/episodes.csv, checkpoints.csv, selection.json (with each pick's model_path), summary.csv{plots}")
    return 0


# --- train, enjoy (rl-zoo3), sweep, plot, run ------------------------------------------------------------------------
#: subcommands whose flags are rl-zoo3's own: their arguments are handed to the zoo unparsed
ZOO_COMMANDS = ("train", "enjoy")


def add_zoo_parsers(subparsers: argparse._SubParsersAction) -> None:
    """Register ``train`` and ``enjoy`` for the help text; :func:`main` hands their arguments to rl-zoo3."""
    subparsers.add_parser(
        "train",
        add_help=False,
        help="rl-zoo3 training with sb3-safe's algorithms and packaged configs (all rl-zoo3 train flags; see train -h)",
    )
    subparsers.add_parser(
        "enjoy",
        add_help=False,
        help="rl-zoo3 enjoy of a trained agent, printing episode costs too (all rl-zoo3 enjoy flags; see enjoy -h)",
    )


def _run_zoo(command: str, argv: Sequence[str]) -> int:

    zoo_main = zoo_train_main if command == "train" else zoo_enjoy_main
    return run_reporting_errors(command, zoo_main, argv)


def add_plot_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``sb3-safe plot RUN_DIR...``."""
    parser = subparsers.add_parser(
        "plot",
        help="learning curves (episode return and cost vs env steps, cost limit drawn), mean +- std over seeds",
        description="Write one PNG per env from the progress.csv of each run folder (train, run or sweep folders).",
    )
    parser.add_argument("run_dirs", nargs="+", metavar="RUN_DIR", help="run folders or folders that contain them")
    parser.add_argument(
        "--out", default=None, help="output folder (default: RUN_DIR/plots for one folder, <their common parent>/plots)"
    )
    parser.add_argument("--cost-limit", type=float, default=None, help="limit to draw (default: from the runs' logs)")
    parser.set_defaults(handler=_run_plot)
    return parser


def _run_plot(args: argparse.Namespace) -> int:

    if args.out is None:  # into the run, not the folder the command happens to run in
        paths = [os.path.abspath(path) for path in args.run_dirs]
        base = paths[0] if len(paths) == 1 else os.path.commonpath(paths)
        args.out = os.path.join(base if os.path.isdir(base) else os.path.dirname(base), "plots")
    for path in plot_learning_curves(args.run_dirs, args.out, cost_limit=args.cost_limit):
        print(f"wrote {path}")
    return 0


# ---------------------------------------------------------------------------------------------------------------------


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with one subparser per subcommand."""
    parser = argparse.ArgumentParser(prog="sb3-safe", description="Safe reinforcement learning for Stable-Baselines3")
    parser.add_argument("--version", action="version", version=f"sb3-safe {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    add_select_parser(subparsers)
    add_zoo_parsers(subparsers)
    add_sweep_parser(subparsers)
    add_plot_parser(subparsers)
    add_run_parser(subparsers)
    add_benchmark_parser(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``sb3-safe``; returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in ZOO_COMMANDS:  # rl-zoo3 parses these flags itself (every zoo flag works unchanged)
        return _run_zoo(argv[0], argv[1:])
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "handler", None) is None:
        parser.print_help()
        return 2
    try:
        return int(args.handler(args))
    except (FileNotFoundError, FileExistsError, ValueError, ImportError) as error:
        # bad input (missing run folder, unknown env id, ...) gives a one-line message, not a traceback
        print(f"sb3-safe {args.command}: error: {error}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"\nsb3-safe {args.command}: interrupted (Ctrl-C)", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
