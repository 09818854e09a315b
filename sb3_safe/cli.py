"""The ``sb3-safe`` console script (also ``python -m sb3_safe.cli``).

Subcommands: ``select`` (offline checkpoint model selection). ``train``, ``enjoy``, ``sweep``, ``plot`` and ``run``
are added by the lead in the marked section below.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence

# --- select (sb3_safe.selection) -------------------------------------------------------------------------------------


def _positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text}")
    return value


def _json_dict(text: str) -> dict:
    try:
        value = json.loads(text)
    except json.JSONDecodeError as error:
        raise argparse.ArgumentTypeError(f"not valid JSON: {error}") from None
    if not isinstance(value, dict):
        raise argparse.ArgumentTypeError("must be a JSON object, e.g. '{\"render_mode\": null}'")
    return value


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
    parser.add_argument("--n-seeds", type=_positive_int, default=10, help="evaluate on seeds 0..K-1 (default 10)")
    parser.add_argument("--seeds", type=int, nargs="+", default=None, help="explicit seed list (overrides --n-seeds)")
    parser.add_argument(
        "--eval-limit", type=_positive_int, default=None, help="step limit of evaluation episodes (default: unlimited)"
    )
    parser.add_argument(
        "--safety-cap", type=_positive_int, default=100_000, help="step cap of unlimited episodes (default 100000)"
    )
    parser.add_argument("--stochastic", action="store_true", help="sample actions instead of deterministic ones")
    parser.add_argument(
        "--distance-rule", choices=["product_of_means", "mean_of_products"], default="product_of_means",
        help="Distance = Steps x Speed (default, reference code) or the mean per-episode distance",
    )
    parser.add_argument("--workers", type=_positive_int, default=1, help="evaluation processes (default 1)")
    parser.add_argument("--env-kwargs", type=_json_dict, default=None, help="JSON object passed to gym.make")
    parser.add_argument("--method", default=None, help="method label for all runs (default: from sidecars)")
    parser.add_argument("--algo", default=None, help="algorithm class if sidecars lack it: PPO, A2C, TRPO or module:Class")
    parser.add_argument("--out", default=None, help="output folder (default RUN_DIR/selection, or <common parent>/selection)")
    parser.add_argument("--bootstrap", type=int, default=2000, help="bootstrap resamples for CIs over runs (0: none)")
    parser.add_argument("--no-plot", action="store_true", help="do not write the PNGs")
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    parser.set_defaults(handler=_run_select)
    return parser


def _run_select(args: argparse.Namespace) -> int:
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
        print("\nMedian over runs:")
        print(headline_table(result.summary).round(3).to_string())
    plots = "" if args.no_plot else ", plots/"
    print(f"\nwrote {out_dir}/episodes.csv, checkpoints.csv, selection.json, summary.csv{plots}")
    return 0


# --- other subcommands (train, enjoy, sweep, plot, run): added by the lead here --------------------------------------
# Register each with an `add_<name>_parser(subparsers)` function like `add_select_parser` above and add the call
# to `build_parser`; each parser sets `handler=` to a function taking the parsed namespace and returning an exit code.
# ---------------------------------------------------------------------------------------------------------------------


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with one subparser per subcommand."""
    parser = argparse.ArgumentParser(prog="sb3-safe", description="Safe reinforcement learning for Stable-Baselines3")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    add_select_parser(subparsers)
    # (lead: add_train_parser(subparsers), add_enjoy_parser(subparsers), ... go here)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``sb3-safe``; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "handler", None) is None:
        parser.print_help()
        return 2
    try:
        return int(args.handler(args))
    except (FileNotFoundError, ValueError) as error:
        # bad input (missing run folder, unknown env id, ...) gives a one-line message, not a traceback
        print(f"sb3-safe {args.command}: error: {error}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
