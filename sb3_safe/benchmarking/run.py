"""``run_benchmark``: a suite's runs on the sweep runner (resumable, crashes reported, Ray), then the report."""

from __future__ import annotations

import gzip
import json
import shlex
import shutil
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pandas as pd

from sb3_safe.benchmarking.digests import write_digests
from sb3_safe.benchmarking.report import write_report
from sb3_safe.benchmarking.suite import BenchmarkSuite
from sb3_safe.sweep import run_specs
from sb3_safe.sweep.progress import run_budget
from sb3_safe.sweep.runner import check_finished_runs, read_result

#: what a user whose benchmark folder holds runs of other settings can do
CONFLICT_FIX = (
    "Give the same --timesteps (and suite, seeds) as the command that made them (its command.txt), use another "
    "--out, or delete those run folders to redo them."
)


def rollout_size(spec: dict[str, Any]) -> int:
    """Env steps per iteration of a run (``n_steps × n_envs``; 1 for algorithms without rollouts)."""
    hyperparams = spec["hyperparams"]
    return int(hyperparams.get("n_steps", 1)) * int(hyperparams.get("n_envs", 1))


def effective_budget(spec: dict[str, Any]) -> int:
    """The env steps a run really takes: SB3 learns whole rollouts, so the budget is rounded up to one
    (:func:`sb3_safe.sweep.progress.run_budget`)."""
    return run_budget(spec)


#: fewer iterations than this make a benchmark a smoke test rather than a learning result
MIN_ITERATIONS = 2


def few_iterations_warning(specs: list[dict[str, Any]]) -> str:
    """A warning when some runs of a benchmark get fewer than :data:`MIN_ITERATIONS` rollouts: SB3 computes a
    learning-rate schedule from the progress remaining *after* the rollout, so a linear schedule (the paper
    profile's ``lin_3e-4``) is 0 in the last update, and a one-rollout run does not learn at all (every
    algorithm with such a schedule evaluates its initial policy). Empty when every run gets enough."""
    iterations = [effective_budget(spec) // rollout_size(spec) for spec in specs]
    few = sorted({n for n in iterations if n < MIN_ITERATIONS})
    if not few:
        return ""
    rollouts = sorted({rollout_size(s) for s in specs})
    return (
        f"Some runs get only {few[0]} iteration(s) (rollouts of {', '.join(f'{r:,}' for r in rollouts)} env steps): "
        "with a linear learning-rate schedule the last update has learning rate 0, so such runs check that the suite "
        "runs end to end, and the algorithms with such a schedule learn nothing in them (each evaluates its initial "
        "policy); for curves that move give --timesteps of at least 10 rollouts."
    )


def report_notes(suite: BenchmarkSuite, specs: list[dict[str, Any]], n_timesteps: int | None, command: str) -> list[str]:
    """The lines above the table: budget, seeds, evaluation, what each column is, and the command."""
    budgets = sorted({effective_budget(s) for s in specs})
    budget = ", ".join(f"{b:,}" for b in budgets)
    if n_timesteps:
        scaled = f" (the suite's budget is {suite.budget_text()}; scaled with --timesteps {n_timesteps:,})"
    elif len(budgets) > 1:
        scaled = f" (the suite's budget: {suite.budget_text()})"
    else:
        scaled = ""
    warning = few_iterations_warning(specs)
    return [
        suite.description.strip(),
        "",
        f"**Budget**: {budget} env steps per run{scaled}; seeds {suite.seeds}; envs {', '.join(suite.envs)}."
        + (f" **{warning}**" if warning else ""),
        f"**Evaluation**: the final policy, stochastic (sampled actions: the constraint is on this policy), "
        f"{suite.eval_episodes} episodes per seed; the deterministic evaluation (mean actions) of the same policy is "
        "in the per-run table.",
        "**Columns**: *return/cost (stochastic eval)*: the final policy with sampled actions; *return / reference*: "
        "the mean eval return over the reference's on the same env (a ratio of means, no interval); *return/cost "
        "(train)*: the last 100 training episodes; *violation while training*: Σ over training episodes of "
        "max(0, episode cost − limit), the area above the limit of the training cost curve; *env steps/s*: training "
        "steps per second of wall time (one run per worker process, one torch thread).",
        f"**Command**: `{command}`",
    ]


def run_benchmark(
    suite: BenchmarkSuite,
    out_dir: str | Path,
    n_timesteps: int | None = None,
    backend: str = "local",
    workers: int = 2,
    address: str | None = None,
    num_cpus: int | None = None,
    on_result: Callable[[dict[str, Any]], None] | None = None,
    command: str | None = None,
    checkpoint_every: str | None = "default",
) -> tuple[pd.DataFrame, list[Path]]:
    """Run every run of ``suite`` that has not finished yet, then write ``table.md``, ``table.csv`` and
    ``curves/<env>.png`` into ``out_dir``; also ``suite.json`` (the suite as run) and ``command.txt``.

    :param suite: the suite (see :class:`BenchmarkSuite`; ``select`` narrows it)
    :param out_dir: the benchmark folder (runs in ``out_dir/runs/<env>/<label>/seed_<s>``)
    :param n_timesteps: the budget per run instead of the suite's (a quick look)
    :param backend: ``"local"``, ``"ray"`` or ``"serial"``
    :param workers: local worker processes
    :param address: Ray cluster address
    :param num_cpus: CPUs of a local Ray instance
    :param on_result: called with each run's row when it is known
    :param command: the command line to record (default: this process's)
    :param checkpoint_every: the runs' resume-checkpoint period (``"default"``: 10 minutes; None: none)
    :return: the table and the curve PNGs
    :raises RunConflictError: before anything runs or is written, when finished runs in ``out_dir`` were made with
        other settings (another budget, seeds or hyperparameters)
    """
    out_dir = Path(out_dir).resolve()
    specs = suite.runs(out_dir, n_timesteps)
    check_finished_runs(specs, CONFLICT_FIX)  # before command.txt and suite.json are rewritten
    out_dir.mkdir(parents=True, exist_ok=True)
    command = command or " ".join(["sb3-safe", *map(shlex.quote, sys.argv[1:])])
    (out_dir / "command.txt").write_text(command + "\n")
    record = {**suite_record(suite, n_timesteps), "started": time.strftime("%Y-%m-%d %H:%M:%S")}
    (out_dir / "suite.json").write_text(json.dumps(record, indent=2, default=str))
    run_specs(
        [{**spec, "checkpoint_every": checkpoint_every} for spec in specs], backend, workers, address, num_cpus, on_result
    )
    return report(suite, out_dir, n_timesteps, command)


def suite_record(suite: BenchmarkSuite, n_timesteps: int | None = None) -> dict[str, Any]:
    """``suite.json``'s record of ``suite``: its name, description, envs, seeds, budget, reference, configurations
    and (when it has them) the peers' figures."""
    record: dict[str, Any] = {
        "suite": suite.name,
        "description": suite.description,
        "envs": suite.envs,
        "seeds": suite.seeds,
        "n_timesteps": n_timesteps or suite.n_timesteps,
        "reference": suite.reference,
        "configs": [
            {"label": c.label, "algo": c.algo, "source": c.source, "profile": c.profile, "hyperparams": c.hyperparams}
            for c in suite.configs
        ],
    }
    if suite.peers is not None:
        record["peers"] = suite.peers.to_dict()
    return record


def report(
    suite: BenchmarkSuite, out_dir: str | Path, n_timesteps: int | None = None, command: str = ""
) -> tuple[pd.DataFrame, list[Path]]:
    """(Re)write the table and curves of a benchmark folder from its per-run files (finished runs only).

    :raises RunConflictError: when a finished run was made with other settings than ``suite`` and ``n_timesteps``
        give (the table would report it under the wrong budget or configuration)
    """
    specs = suite.runs(out_dir, n_timesteps)
    check_finished_runs(specs, CONFLICT_FIX)
    title = f"Benchmark `{suite.name}`"
    notes = report_notes(suite, specs, n_timesteps, command) + resume_notes(specs)
    suite_file = Path(out_dir) / "suite.json"
    if suite_file.is_file():  # the suite the report covers (its configs and peers' figures), for its readers
        as_run = json.loads(suite_file.read_text())
        suite_file.write_text(json.dumps({**as_run, **suite_record(suite, n_timesteps)}, indent=2, default=str))
    return write_report(specs, out_dir, title, notes, suite.reference, peers=suite.peers)


def resume_notes(specs: list[dict[str, Any]]) -> list[str]:
    """The line under the notes that names every finished run that continued from a resume checkpoint (empty when
    none did): a resumed run counts like any other, and the table says which ones were."""
    resumed = []
    for spec in specs:
        result = read_result(spec["run_dir"]) or {}
        if result.get("resumed"):
            steps = ", ".join(f"{int(s):,}" for s in result.get("resumed_from", []))
            resumed.append(f"{spec['env']} {spec['label']} seed {spec['seed']} (from {steps} env steps)")
    if not resumed:
        return []
    return [
        f"**Resumed runs** ({len(resumed)}; each continued from its last resume checkpoint after an interruption and "
        f"counts like the others): {'; '.join(resumed)}."
    ]


#: what ``export_results`` copies of every run: small text files, no model zips or monitor folders
RUN_FILES = ("result.json", "config.json", "episodes.csv", "progress.csv", "eval_episodes.csv")
REPORT_FILES = ("table.md", "table.csv", "runs.csv", "comparisons.csv", "peers.csv", "command.txt", "suite.json")


def export_results(out_dir: str | Path, dest: str | Path) -> list[Path]:
    """Copy a benchmark folder's report (table, curves, command, suite) and each run's small files (result.json,
    config.json, progress.csv, eval_episodes.csv, and episodes.csv gzipped as episodes.csv.gz; not the model zips)
    to ``dest``, for committing them, and ``files.sha256``, the digests of the runs' files
    (:mod:`sb3_safe.benchmarking.digests`)."""

    out_dir, dest = Path(out_dir), Path(dest)
    if dest.resolve() == out_dir.resolve() or out_dir.resolve() in dest.resolve().parents:
        raise ValueError(f"--export {dest}: give a folder outside the benchmark folder {out_dir} (it copies from there).")
    copied = []
    for name in REPORT_FILES:
        if (out_dir / name).is_file():
            dest.mkdir(parents=True, exist_ok=True)
            copied.append(Path(shutil.copy2(out_dir / name, dest / name)))
    for png in sorted((out_dir / "curves").glob("*.png")):
        (dest / "curves").mkdir(parents=True, exist_ok=True)
        copied.append(Path(shutil.copy2(png, dest / "curves" / png.name)))
    for result in sorted((out_dir / "runs").rglob("result.json")):
        run = result.parent
        target = dest / run.relative_to(out_dir)
        target.mkdir(parents=True, exist_ok=True)
        for name in RUN_FILES:
            if name == "episodes.csv" and not (run / name).is_file() and (run / f"{name}.gz").is_file():
                # a run folder restored from an earlier export holds the compressed file only: keep it
                copied.append(Path(shutil.copy2(run / f"{name}.gz", target / f"{name}.gz")))
                continue
            if not (run / name).is_file():
                continue
            if name == "episodes.csv":  # one row per training episode: thousands of rows, stored compressed
                with (run / name).open("rb") as source, gzip.GzipFile(target / f"{name}.gz", "wb", mtime=0) as sink:
                    shutil.copyfileobj(source, sink)
                copied.append(target / f"{name}.gz")
            else:
                copied.append(Path(shutil.copy2(run / name, target / name)))
    if copied:
        copied.append(write_digests(dest))
    return copied
