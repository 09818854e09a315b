"""``sb3-safe run``: the command line of the main job (``make run``)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from sb3_safe.cli_arguments import parse_key_values, positive_int
from sb3_safe.main_job.job import (
    DEFAULT_ALGO,
    DEFAULT_ENV,
    DEFAULT_REFERENCE,
    QUICK_SETTINGS,
    describe_settings,
    plan_runs,
    run_main_job,
)
from sb3_safe.sweep import SweepInterrupted


def add_run_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``sb3-safe run`` (the README's main job, ``make run``)."""
    quick = QUICK_SETTINGS[DEFAULT_ENV]
    parser = subparsers.add_parser(
        "run",
        help=f"the main job: P2BPO and an unconstrained reference on {DEFAULT_ENV} (a few minutes), verdict, curves, picture",
        description=(
            f"Train ALGO (default {DEFAULT_ALGO}) and the unconstrained reference REFERENCE (default {DEFAULT_REFERENCE}: "
            "the same PPO loop without the penalty) side by side with the packaged configs on ENV (default "
            f"{DEFAULT_ENV}, where the quick setting n_timesteps={quick['n_timesteps']} replaces the tuned entry's "
            "800,000 steps unless -n is given), evaluate "
            "the final policies (stochastic: the verdict against the cost limit; deterministic beside), and write the "
            "learning curves (curves.png) and one episode of each agent (agent.png) into OUT."
        ),
    )
    parser.add_argument("--env", default=DEFAULT_ENV, help=f"task id (default {DEFAULT_ENV}; SafeToySpeed-v0 takes ~10 s)")
    parser.add_argument("--algo", default=DEFAULT_ALGO, help=f"zoo name of the safe algorithm (default {DEFAULT_ALGO})")
    parser.add_argument(
        "--reference",
        default=DEFAULT_REFERENCE,
        help=f"zoo name of the reference trained beside it, or 'none' (default {DEFAULT_REFERENCE})",
    )
    parser.add_argument("--seed", type=int, default=0, help="random seed of both runs (default 0)")
    parser.add_argument("-n", "--n-timesteps", type=positive_int, default=None, help="steps per run (default: see above)")
    parser.add_argument(
        "-params",
        "--hyperparams",
        nargs="+",
        default=[],
        metavar="KEY:VALUE",
        help="hyperparameters for both runs, e.g. -params cost_limit:10.0 n_epochs:5",
    )
    parser.add_argument("--eval-episodes", type=positive_int, default=10, help="evaluation episodes per policy (default 10)")
    parser.add_argument("--out", default=None, help="output folder (default runs/<ENV>)")
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bars")
    parser.add_argument("--no-picture", action="store_true", help="do not render the agents (agent.png)")
    parser.set_defaults(handler=run_command)
    return parser


def _verdict(result: dict[str, Any], role: str) -> str:
    if result.get("satisfied") is None:
        return "no cost reported"
    if result["satisfied"]:
        return f"within the limit {result['cost_limit']:g}"
    return f"ABOVE the limit {result['cost_limit']:g}" + (" (it ignores the cost)" if role == "reference" else "")


def print_results(plans: list[Any], job: Any, eval_episodes: int) -> None:
    """The verdict lines: the stochastic policies against the limit, the deterministic ones beside, the files."""
    steps = job.results[0]["n_timesteps"]
    print(f"\nAfter {steps:,} steps per run ({job.seconds:.0f} s), the final policies on {plans[0].spec['env']}:")
    print(f"  stochastic policy, {eval_episodes} episodes, mean +- std (the constraint is on this one):")
    width = max(len(plan.label) for plan in plans)
    for plan, result in zip(plans, job.results, strict=True):
        print(
            f"    {plan.label:<{width}}  return {result['return_stochastic']:8.1f} +- {result['return_stochastic_std']:6.1f}"
            f"   cost {result['cost_stochastic']:7.1f} +- {result['cost_stochastic_std']:6.1f}   {_verdict(result, plan.role)}"
        )
    print("  deterministic policy (mean action; not the verdict):")
    for plan, result in zip(plans, job.results, strict=True):
        print(
            f"    {plan.label:<{width}}  return {result['return_deterministic']:8.1f} +- "
            f"{result['return_deterministic_std']:6.1f}   cost {result['cost_deterministic']:7.1f} +- "
            f"{result['cost_deterministic_std']:6.1f}"
        )
    out = job.out_dir
    print(f"Files in {out}:")
    print(f"  {job.curves.relative_to(out)}  learning curves: return and cost vs env steps, the cost limit drawn")
    if job.picture is not None:
        print(f"  {job.picture.relative_to(out)}   one episode of each trained agent (stochastic policy)")
    elif job.picture_error is not None:
        print(f"  (no agent.png: rendering failed: {job.picture_error})")
    for plan in plans:
        run_dir = Path(plan.spec["run_dir"]).relative_to(out)
        print(f"  {run_dir}/  model.zip, progress.csv, episodes.csv, result.json of {plan.label}")
    print(f"  result.json  all of the above as JSON; see it again with: sb3-safe plot {out}")


def run_command(args: argparse.Namespace) -> int:
    """The ``run`` subcommand; 0 when the job finished, 130 after Ctrl-C."""
    reference = None if args.reference.lower() == "none" else args.reference
    params = parse_key_values(args.hyperparams)
    out_dir, plans = plan_runs(
        args.env, args.algo, reference, args.n_timesteps, params, args.seed, args.eval_episodes, args.out
    )
    names = " and ".join(plan.label for plan in plans)
    print(f"sb3-safe run: {names} on {args.env}, seed {args.seed}, side by side (one process each), into {out_dir}")
    for line in describe_settings(plans, args.env):
        print(f"  {line}")
    try:
        job = run_main_job(out_dir, plans, progress=not args.no_progress, picture=not args.no_picture)
    except SweepInterrupted:
        print(f"\ninterrupted (Ctrl-C): {out_dir} holds the unfinished run, marked in its error.txt; run again to redo it.")
        return 130
    except RuntimeError as error:  # a run failed: its error.txt has the traceback
        print(f"sb3-safe run: error: {error}")
        return 1
    print_results(plans, job, args.eval_episodes)
    return 0
