"""The main job of ``make run`` (``sb3-safe run``): a safe agent and an unconstrained reference trained side by side.

By default P2BPO and its unconstrained reference (:class:`~sb3_safe.UnconstrainedPPO`, the same PPO loop without
the penalty) are trained on ``SafeBallCircle-v1`` (Bullet-Safety-Gym's Circle: run around a circle whose best
path leaves the safe band ``|x| <= 6``) with the same budget and seed, one worker process each. Then the final
policies are evaluated (stochastic: the verdict; deterministic beside) and the folder gets the learning curves
and a picture of one episode of each trained agent.

The packaged configs of this task are its tuned entries (``benchmarks/tuning/README.md``: FSRL's protocol, cost
limit 10, 800 000 steps in iterations of 20 envs x 200 steps). :data:`QUICK_SETTINGS` shortens the budget of the
default task so that the job takes a few minutes on two cores; the job prints exactly what it changed.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym

from sb3_safe.config.algos import get_algo
from sb3_safe.config.files import load_hyperparams
from sb3_safe.config.validation import validate_hyperparams
from sb3_safe.main_job.picture import draw_agents
from sb3_safe.plotting import plot_learning_curves
from sb3_safe.sweep import run_specs
from sb3_safe.sweep.progress import RunProgress
from sb3_safe.sweep.runner import ERROR_FILE, RESULT_FILE, STARTED_FILE, SweepInterrupted, clear_run_dir

DEFAULT_ENV = "SafeBallCircle-v1"
DEFAULT_ALGO = "p2bpo"
DEFAULT_REFERENCE = "unconstrained_ppo"
#: the quick run's changes to the packaged config, per task (``-n`` and ``-params`` override them); SafeBallCircle-v1:
#: 100 000 steps (25 iterations of the tuned entry's 20 envs x 200 steps) instead of 800 000; what it gives here:
#: benchmarks/results/make_run/ (quoted in the README, checked by tests/test_make_run_record.py).
#: Keys other than the budget and the rollout apply only where the packaged entry has them. A
#: ``critic_batch_size`` of the config is scaled with the rollout, so that an epoch keeps its number of minibatches.
QUICK_SETTINGS: dict[str, dict[str, Any]] = {
    "SafeBallCircle-v1": {"n_timesteps": 100_000},
}
#: files of the job folder (besides one run folder per algorithm); only these are cleared when a new job starts
JOB_FILES = (RESULT_FILE, STARTED_FILE, ERROR_FILE, "curves.png", "agent.png")


@dataclass
class RunPlan:
    """One training run of the job."""

    algo: str
    label: str
    role: str  # "safe" or "reference"
    spec: dict[str, Any]
    packaged: dict[str, Any]
    config_file: str
    changes: dict[str, tuple[Any, Any]] = field(default_factory=dict)  # key -> (packaged value, value used)


def plan_runs(
    env_id: str = DEFAULT_ENV,
    algo: str = DEFAULT_ALGO,
    reference: str | None = DEFAULT_REFERENCE,
    n_timesteps: int | None = None,
    params: dict[str, Any] | None = None,
    seed: int = 0,
    eval_episodes: int = 10,
    out: str | Path | None = None,
) -> tuple[Path, list[RunPlan]]:
    """The job folder and its runs (the safe one first), with every setting that differs from the packaged config.

    :param reference: zoo name of the unconstrained reference (None: no reference run)
    :param n_timesteps: the budget of each run (None: :data:`QUICK_SETTINGS` of the task, else the packaged one)
    :param params: hyperparameters for both runs (``-params``), applied after the quick settings and ``n_timesteps``
    """
    if env_id not in gym.registry:
        raise ValueError(f"{env_id!r} is not a registered gymnasium id (sb3-safe's ids: sb3_safe/tasks/registration.py).")
    gym.make(env_id).close()  # fails here, in one line, if the task cannot be built (e.g. PyBullet missing)
    out_dir = Path(out if out is not None else Path("runs") / env_id).resolve()
    algos = [algo] + ([reference] if reference is not None and reference != algo else [])
    for name in algos:
        get_algo(name)  # an unknown name fails listing the known ones
    plans = []
    for name in algos:
        packaged, path = load_hyperparams(name, env_id)
        quick = QUICK_SETTINGS.get(env_id, {})
        hyperparams = {**packaged, **{k: v for k, v in quick.items() if k in ("n_timesteps", "n_steps") or k in packaged}}
        if n_timesteps is not None:
            hyperparams["n_timesteps"] = n_timesteps
        hyperparams.update(params or {})
        if "critic_batch_size" not in (params or {}):
            _keep_critic_minibatches(packaged, hyperparams)
        role = "safe" if name == algo else "reference"
        label = get_algo(name).__name__ + (" (reference)" if role == "reference" else "")
        validate_hyperparams(name, hyperparams, f"{name} on {env_id}")
        changes = {k: (packaged.get(k), v) for k, v in hyperparams.items() if packaged.get(k, object()) != v}
        spec = {
            "algo": name,
            "env": env_id,
            "seed": seed,
            "label": label,
            "hyperparams": hyperparams,
            "eval_episodes": eval_episodes,
            "run_dir": str(out_dir / name),
            "force": True,
        }
        plans.append(RunPlan(name, label, role, spec, packaged, str(path), changes))
    return out_dir, plans


def _rollout(hyperparams: dict[str, Any]) -> int:
    return int(hyperparams.get("n_steps", 1)) * int(hyperparams.get("n_envs", 1))


def _keep_critic_minibatches(packaged: dict[str, Any], hyperparams: dict[str, Any]) -> None:
    """Scale ``critic_batch_size`` with the rollout, so that a critic epoch keeps its number of minibatches."""
    size = packaged.get("critic_batch_size")
    if not isinstance(size, int) or _rollout(packaged) % size or _rollout(hyperparams) == _rollout(packaged):
        return
    minibatches = _rollout(packaged) // size
    if _rollout(hyperparams) % minibatches == 0:
        hyperparams["critic_batch_size"] = _rollout(hyperparams) // minibatches


def describe_settings(plans: list[RunPlan], env_id: str) -> list[str]:
    """Lines that say which config each run uses and what the job changed in it."""
    lines = []
    for plan in plans:
        hp = plan.spec["hyperparams"]
        per_iteration = _rollout(hp)
        text = f"{plan.label}: {Path(plan.config_file).name}[{env_id}]"
        if plan.changes:
            text += " with " + ", ".join(f"{k} {_fmt(old)} -> {_fmt(new)}" for k, (old, new) in plan.changes.items())
        text += f"; {int(hp['n_timesteps']):,} steps, {per_iteration:,} per iteration"
        lines.append(text)
    quick = {k: v for k, v in QUICK_SETTINGS.get(env_id, {}).items() if plans[0].changes.get(k, (None, None))[1] == v}
    if quick:
        packaged = plans[0].packaged
        rollout = _rollout(packaged)
        lines.append(
            f"{', '.join(f'{k} {_fmt(v)}' for k, v in quick.items())}: sb3-safe run's quick settings for {env_id} (a few "
            f"minutes on 2 cores); the packaged config trains {int(packaged['n_timesteps']):,} steps in iterations of "
            f"{rollout:,}: this is a short run, not the packaged config's result."
        )
    budget = int(plans[0].spec["hyperparams"]["n_timesteps"])
    if budget >= 2_000_000:
        lines.append(f"This is a long run ({budget:,} steps per run: hours here); pass -n 100000 for a short one.")
    return lines


def _fmt(value: Any) -> str:
    if isinstance(value, float) and value.is_integer() and abs(value) >= 1000:
        return f"{int(value):,}"
    return f"{value:,}" if isinstance(value, int) and not isinstance(value, bool) else repr(value)


def clear_job_dir(out_dir: Path, plans: list[RunPlan]) -> None:
    """One job per folder: remove what an earlier or unfinished job wrote (its files and run folders)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    for name in JOB_FILES:
        (out_dir / name).unlink(missing_ok=True)
    for child in out_dir.iterdir():
        if child.is_dir() and _is_run_of(child):
            clear_run_dir(child)  # an earlier job's run (of any algorithm)
            child.rmdir()
    for plan in plans:
        clear_run_dir(Path(plan.spec["run_dir"]))


def _is_run_of(folder: Path) -> bool:
    """Whether ``folder`` is a run folder written by :func:`~sb3_safe.sweep.run_one` for this very path."""
    try:
        config = json.loads((folder / "config.json").read_text())
    except (OSError, ValueError):
        return False
    return isinstance(config, dict) and Path(str(config.get("run_dir", ""))).resolve() == folder.resolve()


def _draw(out_dir: Path, plans: list[RunPlan], rows: list[dict[str, Any]], picture: bool) -> tuple[Path, Any, Any]:
    """``curves.png`` and (unless ``picture`` is false) ``agent.png``; a failed rendering is reported, not raised."""
    (png,) = plot_learning_curves([p.spec["run_dir"] for p in plans], out_dir)
    curves = out_dir / "curves.png"
    os.replace(png, curves)
    if not picture:
        return curves, None, None

    try:
        return curves, draw_agents(plans, rows, out_dir / "agent.png"), None
    except Exception as error:  # a renderer missing on this machine must not lose the trained models
        return curves, None, f"{type(error).__name__}: {error}"


@dataclass
class JobResult:
    """What :func:`run_main_job` produced."""

    out_dir: Path
    results: list[dict[str, Any]]  # per run, in the order of the plans
    curves: Path | None
    picture: Path | None
    picture_error: str | None
    seconds: float


def run_main_job(out_dir: Path, plans: list[RunPlan], progress: bool = True, picture: bool = True) -> JobResult:
    """Train the planned runs side by side (one worker process each), then write the curves and the picture.

    The folder holds one job: what an earlier job left is removed first, ``started.json`` marks the job
    unfinished while it runs, and Ctrl-C leaves ``error.txt`` saying it was interrupted (the unfinished run
    folders say so too). ``result.json`` is written last.

    :raises SweepInterrupted: after Ctrl-C, once the folder is marked
    :raises RuntimeError: when a run failed (its ``error.txt`` has the traceback)
    """
    start = time.time()
    clear_job_dir(out_dir, plans)
    (out_dir / STARTED_FILE).write_text(json.dumps({"pid": os.getpid(), "time": start, "runs": [p.algo for p in plans]}))
    specs = [plan.spec for plan in plans]
    try:
        if progress:
            with RunProgress(specs, labels=[plan.label for plan in plans], every_run=True):
                rows = run_specs(specs, backend="local", workers=len(specs))
        else:
            rows = run_specs(specs, backend="local", workers=len(specs))
    except SweepInterrupted:
        (out_dir / ERROR_FILE).write_text(
            "interrupted (Ctrl-C): this folder holds an unfinished sb3-safe run; run the command again.\n"
        )
        (out_dir / STARTED_FILE).unlink(missing_ok=True)
        raise
    failed = [row for row in rows if row.get("status") != "done"]
    if failed:
        (out_dir / ERROR_FILE).write_text("\n".join(f"{r['algo']}: {r.get('error')}" for r in failed) + "\n")
        (out_dir / STARTED_FILE).unlink(missing_ok=True)
        details = "; ".join(f"{r['algo']} {r['status']}: {r.get('error')} (see {r['run_dir']}/error.txt)" for r in failed)
        raise RuntimeError(f"the run did not finish: {details}")

    try:
        curves, picture_path, picture_error = _draw(out_dir, plans, rows, picture)
    except KeyboardInterrupt:
        (out_dir / ERROR_FILE).write_text(
            "interrupted (Ctrl-C) after training: the runs are complete, the curves or the picture may be missing.\n"
        )
        (out_dir / STARTED_FILE).unlink(missing_ok=True)
        raise SweepInterrupted(rows) from None
    seconds = time.time() - start
    summary = {
        "env": plans[0].spec["env"],
        "seed": plans[0].spec["seed"],
        "runs": {
            plan.algo: {
                "label": plan.label,
                "role": plan.role,
                "config_file": plan.config_file,
                "changed": {k: v[1] for k, v in plan.changes.items()},
                "result": row,
            }
            for plan, row in zip(plans, rows, strict=True)
        },
        "curves": str(curves),
        "picture": None if picture_path is None else str(picture_path),
        "picture_error": picture_error,
        "wall_seconds": round(seconds, 1),
    }
    (out_dir / RESULT_FILE).write_text(json.dumps(summary, indent=2, default=str))
    (out_dir / STARTED_FILE).unlink(missing_ok=True)
    return JobResult(out_dir, rows, curves, picture_path, picture_error, seconds)
