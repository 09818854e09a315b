"""``sb3-safe benchmark SUITE``: the command line of the learning benchmark."""

from __future__ import annotations

import argparse
import os
from typing import Any

from sb3_safe.benchmarking.estimate import cut_note, describe, estimate
from sb3_safe.benchmarking.markdown import number, p_value
from sb3_safe.benchmarking.report import COMPARED, collect_rows, comparison_table
from sb3_safe.benchmarking.run import (
    CONFLICT_FIX,
    effective_budget,
    export_results,
    few_iterations_warning,
    report,
    run_benchmark,
)
from sb3_safe.benchmarking.suite import BenchmarkSuite, packaged_suites
from sb3_safe.cli_arguments import CHECKPOINT_EVERY_HELP, checkpoint_period
from sb3_safe.sweep import SweepInterrupted
from sb3_safe.sweep.progress import RunProgress
from sb3_safe.sweep.runner import check_finished_runs


def _positive_int(text: str) -> int:
    value = int(float(text))
    if value < 1 or value != float(text):
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text}")
    return value


def add_benchmark_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``sb3-safe benchmark SUITE``."""
    parser = subparsers.add_parser(
        "benchmark",
        help="learning benchmark: a suite of algorithms x tasks x seeds; writes table.md, table.csv and curves/<env>.png",
        description=(
            "Run every (env, algorithm configuration, seed) of SUITE in <out>/runs/<env>/<label>/seed_<s> on the sweep "
            "runner (finished runs are skipped and unfinished ones continue from their last resume checkpoint, so the same "
            "command resumes; a crashed run is reported and the others go on), then write <out>/table.md and table.csv "
            "(per env and algorithm: return and cost of the stochastic final policy, its feasibility verdict, the last "
            "training window, the cost incurred above the limit while training, env steps/s; mean, sample std and "
            "95%% t-interval over seeds), runs.csv (per run, with standard errors), comparisons.csv (Welch's t-test for "
            "every pair of algorithms) and <out>/curves/<env>.png. "
            f"Packaged suites: {', '.join(packaged_suites())}."
        ),
    )
    parser.add_argument("suite", metavar="SUITE", help="a packaged suite name or a suite YAML file")
    parser.add_argument("--timesteps", type=_positive_int, default=None, help="env steps per run (default: the suite's)")
    parser.add_argument("--seeds", type=_positive_int, default=None, help="run seeds 0..K-1 (default: the suite's)")
    parser.add_argument("--envs", nargs="+", default=None, help="only these envs of the suite")
    parser.add_argument("--configs", nargs="+", default=None, metavar="LABEL", help="only these algorithm labels")
    parser.add_argument("--backend", choices=["local", "ray", "serial"], default="local", help="where runs execute")
    parser.add_argument("--workers", type=_positive_int, default=2, help="local worker processes (default 2)")
    parser.add_argument("--address", default=None, help="Ray cluster address, e.g. auto (default: start a local Ray)")
    parser.add_argument("--num-cpus", type=_positive_int, default=None, help="CPUs of a local Ray instance")
    parser.add_argument("--out", default=None, help="benchmark folder (default benchmarks/<suite>)")
    parser.add_argument(
        "--dry-run",
        action="store_true",
        help=(
            "validate the suite, build every (configuration, env) once (envs and model), list the runs and estimate the "
            "time (env steps/s of the finished runs, or a short timed iteration); train nothing"
        ),
    )
    parser.add_argument("--no-probe", action="store_true", help="--dry-run: estimate from finished runs only (no probes)")
    parser.add_argument(
        "--probe-all", action="store_true", help="--dry-run: probe every (configuration, env), not one row and one column"
    )
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bars (the result lines stay)")
    parser.add_argument("--report-only", action="store_true", help="rewrite the table and curves from the finished runs")
    parser.add_argument(
        "--checkpoint-every", type=checkpoint_period, default="default", metavar="PERIOD", help=CHECKPOINT_EVERY_HELP
    )
    parser.add_argument(
        "--export", default=None, metavar="DIR", help="then copy the report and each run's small files (no models) to DIR"
    )
    parser.add_argument(
        "--compare",
        nargs=2,
        action="append",
        default=None,
        metavar=("A", "B"),
        help="then print, per env, the difference A - B of the two algorithm labels' means (stochastic eval return and "
        "cost, training return, cost and violation) with its 95%% interval and p of Welch's t-test over seeds; "
        "repeatable; with --report-only nothing is trained",
    )
    parser.set_defaults(handler=run_benchmark_command)
    return parser


def row_text(row: dict[str, Any]) -> str:
    """The line of one run's result (or failure)."""
    where = f"{row['env']} {row.get('override') or row['algo']} seed {row['seed']}"
    if row.get("status") != "done":
        return f"  {row['status'].upper():8s} {where}: {row.get('error')}  (see {row['run_dir']}/error.txt)"
    tag = "skipped" if row.get("skipped") else "done"
    verdict = {True: "ok", False: "VIOLATED", None: "no cost"}[row.get("satisfied")]
    if "constraints" in row:  # k constraints: each cost against its limit
        costs = ", ".join(f"{c['cost_stochastic']:.1f}" for c in row["constraints"])
        limits = ", ".join(f"{c['cost_limit']:g}" for c in row["constraints"])
        cost_text = f"costs {costs} (limits {limits}, {verdict})"
    else:
        cost_text = f"cost {row['cost_stochastic']:.1f} (limit {row['cost_limit']:g}, {verdict})"
    return (
        f"  {tag:8s} {where}: stochastic policy return {row['return_stochastic']:.1f}, {cost_text}; "
        f"{row['steps_per_second']:.0f} steps/s"
    )


def print_comparisons(suite: Any, out: str, n_timesteps: int | None, pairs: list[tuple[str, str]]) -> None:
    """``--compare A B``: Welch's t-test over seeds of A − B on every env of the suite, from the finished runs."""
    labels = [config.label for config in suite.configs]
    unknown = sorted({label for pair in pairs for label in pair} - set(labels))
    if unknown:
        raise SystemExit(f"--compare: no algorithm label {unknown} in this benchmark; its labels: {', '.join(labels)}.")
    table = comparison_table(collect_rows(suite.runs(out, n_timesteps)), pairs)
    print("\nComparisons: difference of the means A - B over seeds, 95% interval, Welch's two-sided t-test")
    for (env, a, b), group in table.groupby(["env", "a", "b"], sort=False):
        print(f"  {env}: {a} - {b}")
        for metric in COMPARED:
            row = group[group["metric"] == metric].iloc[0]
            noise = "within noise" if row["within_noise"] else ("p < 0.05" if row["p"] == row["p"] else "no test (< 2 seeds)")
            print(
                f"    {metric:18s} {row['diff']:+12,.2f}  [{number(row['ci_low'], 2)}, {number(row['ci_high'], 2)}]  "
                f"{p_value(row['p'])} (Welch, df {number(row['df'], 1)}; n {int(row['n_a'])} vs {int(row['n_b'])}): {noise}"
            )


def _print_row(row: dict[str, Any]) -> None:
    print(row_text(row), flush=True)


def _dry_run(args: argparse.Namespace, suite: Any, specs: list[dict[str, Any]], out: str) -> int:
    """``--dry-run``: refuse conflicting finished runs, build every (configuration, env), list the runs, estimate."""
    check_finished_runs(specs, CONFLICT_FIX)
    built = suite.check_constructors(str(args.suite))
    print(f"built every (configuration, env) once ({built}): the algorithms accept the settings. Runs:")
    for spec in specs:
        print(f"  {spec['run_dir']}")
    if not args.no_probe:
        print("timing short training iterations of the (configuration, env) pairs without a finished run ...", flush=True)
    pairs = estimate(specs, probe=not args.no_probe, probe_all=args.probe_all)
    for line in describe(pairs, args.workers if args.backend == "local" else 1):
        print(line)
    if any(pair.source == "probe" or pair.source.startswith("scaled") for pair in pairs):
        print(cut_note(os.path.abspath(out)))
    return 0


def _run_with_progress(args: argparse.Namespace, suite: Any, specs: list[dict[str, Any]], out: str) -> Any:
    """Run the suite, with a progress bar of all runs and of each run in flight (a progress line every 5 minutes when
    the output is not a terminal); every finished run prints its line with the runs and time left."""

    def run(on_result: Any) -> Any:
        return run_benchmark(
            suite,
            out,
            args.timesteps,
            args.backend,
            args.workers,
            args.address,
            args.num_cpus,
            on_result=on_result,
            checkpoint_every=args.checkpoint_every,
        )

    if args.no_progress:
        return run(_print_row)

    with RunProgress(specs) as bars:

        def on_result(row: dict[str, Any]) -> None:
            bars.update()
            bars.print(f"{row_text(row)}  [{bars.summary()}]")

        return run(on_result)


def run_benchmark_command(args: argparse.Namespace) -> int:
    """The handler of ``sb3-safe benchmark``."""
    suite = BenchmarkSuite.load(args.suite)
    if args.seeds is not None:
        suite.seeds = list(range(args.seeds))
    suite = suite.select(args.envs, args.configs)
    out = args.out or os.path.join("benchmarks", suite.name)
    specs = suite.runs(out, args.timesteps)
    budget = max(effective_budget(s) for s in specs)
    total = sum(effective_budget(s) for s in specs)
    how_long = "" if args.dry_run else "; --dry-run estimates the time"
    print(
        f"benchmark {suite.name}: {len(specs)} runs ({len(suite.configs)} configurations x {len(suite.envs)} envs x "
        f"{len(suite.seeds)} seeds), up to {budget:,} env steps each, {total:,} in all{how_long}, into "
        f"{os.path.abspath(out)}",
        flush=True,
    )

    warning = few_iterations_warning(specs)
    if warning:
        print(f"warning: {warning}", flush=True)
    if args.dry_run:
        return _dry_run(args, suite, specs, out)
    if args.report_only:
        command_file = os.path.join(out, "command.txt")
        if not os.path.isfile(command_file):
            raise FileNotFoundError(
                f"--report-only: {os.path.abspath(out)} is not a benchmark folder (it has no command.txt); give the "
                "--out of a benchmark that ran."
            )
        table, pngs = report(suite, out, args.timesteps, open(command_file).read().strip())
    else:
        try:
            table, pngs = _run_with_progress(args, suite, specs, out)
        except SweepInterrupted as interrupted:  # Ctrl-C: the table of what finished, and how to resume
            report(suite, out, args.timesteps, open(os.path.join(out, "command.txt")).read().strip())
            print("\n" + interrupted.summary(os.path.join(out, "table.md")), flush=True)
            return 130
    print(f"\nwrote {os.path.join(out, 'table.md')}, table.csv and {len(pngs)} curve PNG(s) in {os.path.join(out, 'curves')}")
    if args.compare:
        print_comparisons(suite, out, args.timesteps, [tuple(pair) for pair in args.compare])
    if args.export:
        print(f"exported {len(export_results(out, args.export))} files to {args.export}")
    missing = int((table["n_runs"] - table["n_seeds"]).sum())
    if missing:
        print(f"{missing} run(s) did not finish; run the same command again to retry them.")
        return 1
    return 0
