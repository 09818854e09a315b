"""The ``sb3-safe`` console script (also ``python -m sb3_safe.cli``).

Subcommands: ``select`` (offline checkpoint model selection), ``train`` and ``enjoy`` (rl-zoo3 with sb3-safe's
algorithms and packaged configs), ``sweep`` (grids on local processes or Ray), ``plot`` (learning curves) and
``run`` (the main job of ``make run``) and ``benchmark`` (learning benchmark suites, tables and curves).
"""

from __future__ import annotations

import argparse
import json
import os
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
        "--distance-rule",
        choices=["product_of_means", "mean_of_products"],
        default="product_of_means",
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
    if command == "train":
        from sb3_safe.zoo.train import main as zoo_main
    else:
        from sb3_safe.zoo.enjoy import main as zoo_main
    return zoo_main(argv)


def add_sweep_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``sb3-safe sweep GRID.yml``."""
    parser = subparsers.add_parser(
        "sweep",
        help="run a grid of algos x envs x seeds x overrides locally or on Ray; resumable; writes summary.csv",
        description=(
            "Run every (algo, env, override, seed) of GRID.yml in its own folder <out>/<algo>/<env>/[<override>/]seed_<s>. "
            "Finished runs (with result.json) are skipped, so re-running the command resumes the sweep; a failed or "
            "crashed run is reported and the others go on. Writes <out>/summary.csv (per run) and "
            "<out>/summary_aggregated.csv (mean and std over seeds). Grid keys: see sb3_safe/sweep/spec.py."
        ),
    )
    parser.add_argument("grid", metavar="GRID.yml", help="the grid file (algos, envs, seeds, overrides, ...)")
    parser.add_argument(
        "--backend",
        choices=["local", "ray", "serial"],
        default="local",
        help="local worker processes (default), Ray, or serial (in this process, for debugging)",
    )
    parser.add_argument("--workers", type=_positive_int, default=2, help="local worker processes (default 2)")
    parser.add_argument("--address", default=None, help="Ray cluster address, e.g. auto (default: start a local Ray)")
    parser.add_argument("--num-cpus", type=_positive_int, default=None, help="CPUs of a local Ray instance")
    parser.add_argument("--out", default=None, help="sweep folder (default: the grid's out, else sweeps/<grid name>)")
    parser.add_argument("--plot", action="store_true", help="also write the learning curves to <out>/plots/")
    parser.add_argument("--dry-run", action="store_true", help="validate the grid and list the runs without running")
    parser.set_defaults(handler=_run_sweep)
    return parser


def _print_run_row(row: dict) -> None:
    where = f"{row['algo']} {row['env']}" + (f" {row['override']}" if row.get("override") else "") + f" seed {row['seed']}"
    if row.get("status") != "done":
        print(f"  {row['status'].upper():8s} {where}: {row.get('error')}  (see {row['run_dir']}/error.txt)", flush=True)
        return
    tag = "skipped" if row.get("skipped") else "done"
    satisfied = {True: "ok", False: "VIOLATED", None: "no cost"}[row.get("satisfied")]
    print(
        f"  {tag:8s} {where}: stochastic policy return {row['return_stochastic']:.2f}, cost {row['cost_stochastic']:.2f} "
        f"(limit {row['cost_limit']:g}, {satisfied}); deterministic cost {row['cost_deterministic']:.2f}",
        flush=True,
    )


def _run_sweep(args: argparse.Namespace) -> int:
    import pandas as pd

    from sb3_safe.sweep import SweepSpec, run_sweep

    spec = SweepSpec.from_yaml(args.grid)
    out = args.out or spec.out
    runs = spec.runs(out)
    print(f"sweep {args.grid}: {len(runs)} runs into {os.path.abspath(out)} ({args.backend} backend)", flush=True)
    if args.dry_run:
        for run in runs:
            print(f"  {run['run_dir']}")
        return 0
    per_run, aggregated = run_sweep(
        spec,
        out,
        backend=args.backend,
        workers=args.workers,
        address=args.address,
        num_cpus=args.num_cpus,
        on_result=_print_run_row,
    )
    with pd.option_context("display.width", 160, "display.max_columns", 20):
        print("\nMean and std over seeds:")
        print(aggregated.drop(columns=["cost_limit"]).round(2).to_string(index=False))
    if args.plot:
        from sb3_safe.plotting import plot_learning_curves

        pngs = plot_learning_curves([out], os.path.join(out, "plots"))
        print("curves: " + ", ".join(map(str, pngs)))
    not_done = per_run[per_run["status"] != "done"]
    print(f"\nwrote {os.path.join(out, 'summary.csv')} and summary_aggregated.csv")
    if len(not_done):
        print(f"{len(not_done)} of {len(per_run)} runs did not finish; run the same command again to retry them.")
        return 1
    return 0


def add_plot_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``sb3-safe plot RUN_DIR...``."""
    parser = subparsers.add_parser(
        "plot",
        help="learning curves (episode return and cost vs env steps, cost limit drawn), mean +- std over seeds",
        description="Write one PNG per env from the progress.csv of each run folder (train, run or sweep folders).",
    )
    parser.add_argument("run_dirs", nargs="+", metavar="RUN_DIR", help="run folders or folders that contain them")
    parser.add_argument("--out", default="plots", help="output folder (default plots)")
    parser.add_argument("--cost-limit", type=float, default=None, help="limit to draw (default: from the runs' logs)")
    parser.set_defaults(handler=_run_plot)
    return parser


def _run_plot(args: argparse.Namespace) -> int:
    from sb3_safe.plotting import plot_learning_curves

    for path in plot_learning_curves(args.run_dirs, args.out, cost_limit=args.cost_limit):
        print(f"wrote {path}")
    return 0


def add_run_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``sb3-safe run`` (the README's main job, ``make run``)."""
    parser = subparsers.add_parser(
        "run",
        help="the main job: a short P2BPO run on a task with a progress bar, then return/cost vs the limit and the curve",
        description=(
            "Train with the packaged config of ALGO on ENV (default: P2BPO on SafeToySpeed-v0, about 30k steps), "
            "evaluate, print the return and the cost against the cost limit, and write the learning-curve PNG."
        ),
    )
    parser.add_argument("--algo", default=None, help="zoo name of the algorithm (default p2bpo)")
    parser.add_argument("--env", default="SafeToySpeed-v0", help="task id (default SafeToySpeed-v0)")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    parser.add_argument("-n", "--n-timesteps", type=_positive_int, default=None, help="override the config's n_timesteps")
    parser.add_argument("--eval-episodes", type=_positive_int, default=20, help="evaluation episodes (default 20)")
    parser.add_argument("--out", default="runs", help="output folder (default runs)")
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    parser.set_defaults(handler=_run_main_job)
    return parser


def _run_main_job(args: argparse.Namespace) -> int:
    from sb3_safe.plotting import plot_learning_curves
    from sb3_safe.sweep import run_one
    from sb3_safe.zoo import ALGOS, get_algo
    from sb3_safe.zoo.config import load_hyperparams

    algo = args.algo or ("p2bpo" if "p2bpo" in ALGOS else "ppo_lag")
    algo_class = get_algo(algo)
    hyperparams, path = load_hyperparams(algo, args.env)
    if args.n_timesteps is not None:
        hyperparams["n_timesteps"] = args.n_timesteps
    run_dir = os.path.abspath(os.path.join(args.out, algo, args.env, f"seed_{args.seed}"))
    print(f"{algo_class.__name__} on {args.env}: {int(hyperparams['n_timesteps'])} steps, config {path}", flush=True)
    result = run_one(
        {
            "algo": algo,
            "env": args.env,
            "seed": args.seed,
            "hyperparams": hyperparams,
            "eval_episodes": args.eval_episodes,
            "run_dir": run_dir,
            "progress_bar": not args.no_progress,
            "force": True,
        }
    )
    (png,) = plot_learning_curves([run_dir], run_dir)
    print(f"\n{algo_class.__name__} on {args.env} after {result['n_timesteps']} steps ({result['train_seconds']:.0f} s):")
    print(f"  stochastic policy ({args.eval_episodes} episodes; the constraint is on this one):")
    print(f"    return {result['return_stochastic']:8.2f} +- {result['return_stochastic_std']:.2f}")
    if result["satisfied"] is None:
        print("    cost   not reported by this env")
    else:
        verdict = "satisfied" if result["satisfied"] else "VIOLATED"
        print(
            f"    cost   {result['cost_stochastic']:8.2f} +- {result['cost_stochastic_std']:.2f}  vs limit "
            f"{result['cost_limit']:g}: {verdict}"
        )
        print(f"  deterministic policy: return {result['return_deterministic']:.2f}, cost {result['cost_deterministic']:.2f}")
    print(f"  model  {run_dir}/model.zip\n  curve  {png}")
    return 0


# ---------------------------------------------------------------------------------------------------------------------


def add_benchmark_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``sb3-safe benchmark SUITE`` (``sb3_safe.benchmark.command``)."""
    from sb3_safe.benchmark.command import add_benchmark_parser as add

    return add(subparsers)


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with one subparser per subcommand."""
    parser = argparse.ArgumentParser(prog="sb3-safe", description="Safe reinforcement learning for Stable-Baselines3")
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
    if argv and argv[0] in ZOO_COMMANDS:
        # rl-zoo3 parses these flags itself (every zoo flag works unchanged)
        try:
            return int(_run_zoo(argv[0], argv[1:]))
        except (ImportError, FileNotFoundError, ValueError, AssertionError) as error:
            # rl-zoo3 reports bad paths with assertions ("The logs/p3o folder was not found")
            print(f"sb3-safe {argv[0]}: error: {error}", file=sys.stderr)
            return 1
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "handler", None) is None:
        parser.print_help()
        return 2
    try:
        return int(args.handler(args))
    except (FileNotFoundError, ValueError, ImportError) as error:
        # bad input (missing run folder, unknown env id, ...) gives a one-line message, not a traceback
        print(f"sb3-safe {args.command}: error: {error}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
