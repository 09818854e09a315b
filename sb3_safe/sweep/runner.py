"""One run of a sweep (``run_one``): its folder, training, evaluation and result; the rows of unfinished runs.

``run_one`` is a pure top-level function of a JSON-serialisable dict, so any backend can ship it. It is
idempotent: a run folder with ``result.json`` is finished and is skipped, and an unfinished one continues from its
last resume checkpoint (``sb3_safe.common.resume``), which makes a sweep resumable.

Ctrl-C (SIGINT) stops a sweep cleanly on every backend: the runs in flight are marked ``interrupted`` (their
``error.txt`` says so), the finished ones are kept, and :class:`SweepInterrupted` carries the rows of all runs so
that the caller can write the summary of what finished. Running the same sweep again resumes it.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import Logger, make_output_format
from stable_baselines3.common.vec_env import VecNormalize, sync_envs_normalization

from sb3_safe.callbacks.episode_log import EpisodeLogCallback
from sb3_safe.callbacks.even_checkpoints import EvenCheckpointCallback
from sb3_safe.callbacks.resume import ResumeSession
from sb3_safe.common.files import ContinuingCSVOutputFormat
from sb3_safe.common.resume import checkpoint_settings, setting_differences
from sb3_safe.config.algos import get_algo
from sb3_safe.config.build import build_model, process_hyperparams
from sb3_safe.sweep.run_results import (  # noqa: F401  (re-exported: the run's result files were defined here)
    EVAL_EPISODES_COLUMNS,
    EVAL_EPISODES_FILE,
    TRAIN_WINDOW,
    constraint_results,
    evaluate_run,
    read_eval_episodes,
    standard_error,
    training_summary,
    write_eval_episodes,
)

RESULT_FILE = "result.json"
EPISODES_FILE = "episodes.csv"
#: the eval env's seed is the run's seed plus this (its first reset; later episodes continue its random stream)
EVAL_SEED_OFFSET = 10_000
ERROR_FILE = "error.txt"
STARTED_FILE = "started.json"


def _write_json(path: Path, data: dict[str, Any]) -> None:
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(data, indent=2))
    os.replace(tmp, path)  # atomic: a killed run never leaves a half-written result.json


def read_result(run_dir: str | Path) -> dict[str, Any] | None:
    """The ``result.json`` of a finished run, or None."""
    path = Path(run_dir) / RESULT_FILE
    return json.loads(path.read_text()) if path.is_file() else None


#: the keys of a run dict that define the run: a finished run stands for a run dict only when they are equal
RUN_IDENTITY_KEYS = ("algo", "env", "seed", "hyperparams", "eval_episodes", "baseline_cost_limit")


class RunConflictError(ValueError):
    """Finished runs in a folder were made with other settings than the ones asked for now."""


def _as_json(value: Any) -> Any:
    return json.loads(json.dumps(value, default=str))


def run_settings(spec: dict[str, Any]) -> dict[str, Any]:
    """The settings that define a run (:data:`RUN_IDENTITY_KEYS` of its dict), as JSON would give them back."""
    return _as_json({key: spec[key] for key in RUN_IDENTITY_KEYS if key in spec})


def run_differences(spec: dict[str, Any]) -> list[str]:
    """How the finished run in ``spec["run_dir"]`` (its ``config.json``), or the unfinished one that would resume
    there (its newest resume checkpoint), differs from ``spec``: one line per differing setting, ``[]`` when they
    agree (or when the folder holds neither)."""

    run_dir = Path(spec["run_dir"])
    config = run_dir / "config.json"
    wanted = run_settings(spec)
    if (run_dir / RESULT_FILE).is_file() and config.is_file():
        recorded = json.loads(config.read_text())
    else:
        recorded = checkpoint_settings(run_dir)
        if recorded is None:
            return []
    return setting_differences({key: recorded.get(key) for key in wanted}, wanted)


def check_finished_runs(specs: list[dict[str, Any]], fix: str = "") -> None:
    """Refuse to reuse finished runs, or to continue unfinished ones (from their resume checkpoints), made with other
    settings than ``specs`` ask for (a run is skipped because it is finished; one made with another budget or other
    hyperparameters would otherwise be reported silently as a result of these settings, or continued with settings
    it did not start with). Runs with ``spec["force"]`` are redone anyway and are not checked.

    :param specs: run dicts (see :func:`run_one`)
    :param fix: what the caller's user can do, appended to the message
    :raises RunConflictError: naming each conflicting run folder and the settings that differ
    """
    conflicts = [(spec, diff) for spec in specs if not spec.get("force") for diff in [run_differences(spec)] if diff]
    if not conflicts:
        return
    shown = "\n".join(f"  {spec['run_dir']}: " + "; ".join(diff) for spec, diff in conflicts[:5])
    more = f"\n  ... and {len(conflicts) - 5} more" if len(conflicts) > 5 else ""
    raise RunConflictError(
        f"{len(conflicts)} finished run(s) (or unfinished ones to resume) in this folder were made with other settings "
        f"than the ones asked for, so they can neither stand for these results nor continue with them:\n{shown}{more}\n"
        + (fix or "Use another output folder, ask for the settings they were made with, or delete those run folders.")
    )


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C during a sweep: ``rows`` holds one row per run (finished, ``interrupted`` or ``not started``)."""

    def __init__(self, rows: list[dict[str, Any]]):
        super().__init__("interrupted")
        self.rows = rows

    def summary(self, wrote: str) -> str:
        """What the command prints after Ctrl-C: the runs per status, the file written of what finished (``wrote``)
        and how to resume."""
        statuses = [row.get("status") for row in self.rows]
        return (
            f"interrupted (Ctrl-C): {statuses.count('done')} runs finished (kept), {statuses.count('interrupted')} "
            f"interrupted (marked in their error.txt), {statuses.count('not started')} not started. Wrote {wrote} "
            "of what finished; run the same command again to resume."
        )


#: files that mark a folder as a run folder of :func:`run_one` (only such a folder is cleared for a new run)
_RUN_MARKERS = (RESULT_FILE, STARTED_FILE, ERROR_FILE, "config.json", "progress.csv")


def clear_run_dir(run_dir: Path) -> None:
    """Make ``run_dir`` an empty folder for a new run: one folder holds one run, never two runs' files mixed.

    The earlier run's folder is renamed away first (atomic), then deleted, so an interruption in between never
    leaves a half-deleted folder in place. A non-empty folder that is not a run folder is not touched.
    """
    if run_dir.is_dir() and any(run_dir.iterdir()):
        if not any((run_dir / name).exists() for name in _RUN_MARKERS):
            raise FileExistsError(
                f"{run_dir} is not empty and is not a run folder (none of {', '.join(_RUN_MARKERS)}); "
                "refusing to delete it: choose another output folder."
            )
        trash = run_dir.with_name(f".{run_dir.name}.old-{os.getpid()}")
        os.replace(run_dir, trash)
        shutil.rmtree(trash, ignore_errors=True)
    run_dir.mkdir(parents=True, exist_ok=True)


def _started(run_dir: Path, num_timesteps: int, total: int, phase: str = "training") -> None:
    """``started.json``: which process holds the run, how far it got (updated after every rollout) and what it does
    (``phase``: ``"training"``, then ``"evaluating"`` once the model is trained and saved)."""
    _write_json(
        run_dir / STARTED_FILE,
        {
            "pid": os.getpid(),
            "host": os.uname().nodename,
            "time": time.time(),
            "num_timesteps": int(num_timesteps),
            "total_timesteps": int(total),
            "phase": phase,
        },
    )


def _progress_callback(run_dir: Path, total: int) -> Any:

    class RunProgress(BaseCallback):
        """Rewrites ``started.json`` with the steps done after every rollout (``sb3-safe run``'s progress bars)."""

        def _on_rollout_end(self) -> None:
            _started(run_dir, self.model.num_timesteps, total)

        def _on_step(self) -> bool:
            return True

    return RunProgress()


def run_one(spec: dict[str, Any]) -> dict[str, Any]:
    """Train and evaluate one (algo, env, seed, hyperparams) run in ``spec["run_dir"]``; return its metrics.

    A folder holds one run. A run that starts clears what an earlier run left there, unless that run is unfinished
    and has a resume checkpoint of the same settings (written every ``spec["checkpoint_every"]``, default 10
    minutes of training, into ``resume/``): then it continues from the newest valid one, its log files cut back to
    the checkpoint (``docs/tools/runs.rst``, "Resuming a run"). While it runs, ``started.json`` (pid, host, steps
    done) marks it unfinished; a killed run keeps it (and so stays marked), an interrupted one (Ctrl-C) writes
    ``error.txt`` instead. It writes ``model.zip``, ``vecnormalize.pkl`` (when normalised), ``progress.csv`` (SB3
    CSV logger), ``episodes.csv`` (return, length and cost of every training episode), ``monitor/*.monitor.csv``,
    ``config.json``, ``eval_episodes.csv`` (every evaluation episode of the final policy: mode, return, cost,
    length) and, last, ``result.json``: the evaluation of the final policy, stochastic (the constraint's verdict,
    ``satisfied``) and deterministic, the last training window, the training violation, the env steps/s and how
    often the run was resumed (``resumed``, ``resumed_from``). ``started.json`` and the resume checkpoints are
    removed then. When ``result.json`` already exists the run is not repeated (``"skipped": True`` in the
    returned dict) unless ``spec["force"]`` is true (which also starts anew instead of resuming). An
    ``EvenCheckpointCallback`` of the config without a ``save_path`` saves its checkpoints into the run folder.

    :param spec: ``algo``, ``env``, ``seed``, ``hyperparams`` (a full config entry), ``run_dir``; optional
        ``eval_episodes`` (10), ``baseline_cost_limit`` (25, for algorithms without a cost limit),
        ``progress_bar`` (False), ``force`` (False), ``override`` (a label), ``checkpoint_every`` (a period as
        :func:`sb3_safe.common.resume.parse_period` reads it, or None for none; default 10 minutes)
    """
    run_dir = Path(spec["run_dir"])
    previous = read_result(run_dir)
    if previous is not None and not spec.get("force", False):
        return {**previous, "skipped": True}
    th.set_num_threads(1)

    resume = ResumeSession(
        run_dir, run_settings(spec), spec.get("checkpoint_every", "default"), fresh=spec.get("force", False)
    )
    if resume.point is None:
        clear_run_dir(run_dir)
        (run_dir / "config.json").write_text(
            json.dumps({k: v for k, v in spec.items() if k != "force"}, indent=2, default=str)
        )
    else:
        (run_dir / ERROR_FILE).unlink(missing_ok=True)
        (run_dir / "model.zip").unlink(missing_ok=True)  # an interrupted attempt's model: the resumed run replaces it
    _started(run_dir, resume.steps, int(spec["hyperparams"].get("n_timesteps", 0)))
    model_box: list[Any] = []
    try:
        result = _train_and_evaluate(spec, run_dir, model_box, resume)
    except KeyboardInterrupt:
        steps = model_box[0].num_timesteps if model_box else resume.steps
        kept = _keep_interrupted_model(model_box, run_dir)
        (run_dir / ERROR_FILE).write_text(
            f"interrupted (Ctrl-C) after {steps} env steps: this folder holds the unfinished run{kept}; "
            f"run the same command again to {resume.how_to_continue()}.\n"
        )
        (run_dir / STARTED_FILE).unlink(missing_ok=True)
        raise
    _write_json(run_dir / RESULT_FILE, result)
    (run_dir / STARTED_FILE).unlink(missing_ok=True)
    resume.finish()
    return result


def save_model(model: Any, path: Path) -> None:
    """``model.save(path)`` through a temporary file: an interrupted save never leaves a damaged zip."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with tmp.open("wb") as handle:
            model.save(handle)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def _keep_interrupted_model(model_box: list[Any], run_dir: Path) -> str:
    """After Ctrl-C: save the model as far as it was trained (``model.zip``, unless the finished model is there
    already), so that an interruption never loses training; the text for ``error.txt``."""
    path = run_dir / "model.zip"
    if path.is_file():
        return "; model.zip is the trained model (saved before the interruption, not evaluated)"
    if not model_box:
        return ""
    try:
        save_model(model_box[0], path)
    except Exception as error:  # an interruption in the middle of a step may leave the model unsaveable
        return f"; the model could not be saved ({type(error).__name__}: {error})"
    return f"; model.zip is the model after {model_box[0].num_timesteps} env steps (not evaluated)"


def _train_and_evaluate(spec: dict[str, Any], run_dir: Path, model_box: list[Any], resume: Any) -> dict[str, Any]:

    algo, env_id, seed = spec["algo"], spec["env"], int(spec["seed"])
    config = process_hyperparams(algo, env_id, dict(spec["hyperparams"]), f"{algo} on {env_id}")
    point = resume.point
    if point is not None:
        point.truncate_logs()  # before the Monitor files and progress.csv are opened again
    env = config.make_env(seed=seed, monitor_dir=str(run_dir / "monitor"), append_monitor=point is not None)
    model = build_model(config, env, seed=seed) if point is None else point.load_model(get_algo(algo), env)
    model_box.append(model)
    csv = (
        make_output_format("csv", str(run_dir)) if point is None else ContinuingCSVOutputFormat(str(run_dir / "progress.csv"))
    )
    model.set_logger(Logger(str(run_dir), [csv]))
    cost_key = getattr(model, "cost_info_key", "cost")
    callbacks = config.make_callbacks()
    for callback in callbacks:
        if isinstance(callback, EvenCheckpointCallback) and callback.save_path is None:
            callback.save_path = str(run_dir)  # the run's checkpoints belong to the run folder
    callbacks = [
        resume.make_callback(seed),  # first: a resumed run restores the other callbacks before they start
        *callbacks,
        EpisodeLogCallback(run_dir / EPISODES_FILE, cost_key=cost_key),
        _progress_callback(run_dir, config.n_timesteps),
    ]
    model.learn(
        config.n_timesteps - model.num_timesteps,
        callback=callbacks,
        progress_bar=bool(spec.get("progress_bar", False)),
        reset_num_timesteps=point is None,
    )
    save_model(model, run_dir / "model.zip")  # first: an interruption from here on keeps the trained model
    train_seconds = resume.callback.train_seconds()
    _started(run_dir, model.num_timesteps, config.n_timesteps, phase="evaluating")
    eval_env = config.make_env(n_envs=1, seed=seed + EVAL_SEED_OFFSET, eval_env=True)
    if isinstance(model.get_vec_normalize_env(), VecNormalize):
        model.get_vec_normalize_env().save(str(run_dir / "vecnormalize.pkl"))  # type: ignore[union-attr]
        sync_envs_normalization(model.get_env(), eval_env)
    n_episodes = int(spec.get("eval_episodes", 10))
    n_costs = int(getattr(model, "n_costs", 1))
    cost_limit: Any = getattr(model, "cost_limit", None)  # k limits: a list
    if n_costs == 1:
        cost_limit = float(spec.get("baseline_cost_limit", 25.0) if cost_limit is None else cost_limit)
    result: dict[str, Any] = {
        "algo": algo,
        "env": env_id,
        "override": spec.get("override"),
        "seed": seed,
        "status": "done",
    }
    # The constraint is on the stochastic policy (the one that was trained): its cost is the verdict.
    episodes: list[dict[str, Any]] = []
    for mode, deterministic in (("stochastic", False), ("deterministic", True)):
        result.update(evaluate_run(model, eval_env, n_episodes, deterministic, cost_key, mode, episodes, n_costs))
    write_eval_episodes(run_dir, [{**e, "seed": seed, "eval_env_seed": seed + EVAL_SEED_OFFSET} for e in episodes], n_costs)
    env.close()
    eval_env.close()
    if n_costs > 1:  # one figure set per constraint (docs/algorithms/constraints.rst): the report views each
        result["constraints"] = constraint_results(result, list(cost_limit), run_dir / EPISODES_FILE)
        satisfied: bool | None = all(c["satisfied"] for c in result["constraints"])
        summary = {k: v for k, v in training_summary(run_dir / EPISODES_FILE, None).items() if "cost" not in k}
    else:
        has_cost = not np.isnan(result["cost_stochastic"])
        satisfied = bool(result["cost_stochastic"] <= cost_limit) if has_cost else None
        summary = training_summary(run_dir / EPISODES_FILE, cost_limit)
    result.update(
        {
            "cost_limit": cost_limit,
            "satisfied": satisfied,
            "eval_episodes": n_episodes,
            **summary,
            "n_timesteps": int(model.num_timesteps),
            "train_seconds": round(train_seconds, 2),
            "steps_per_second": round(model.num_timesteps / max(train_seconds, 1e-9), 1),
            **resume.summary(),
            "run_dir": str(run_dir),
        }
    )
    return result


def failed_result(spec: dict[str, Any], status: str, error: str) -> dict[str, Any]:
    """The row of a run that did not finish; the error is also written to the run's ``error.txt``."""
    run_dir = Path(spec["run_dir"])
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / ERROR_FILE).write_text(error)
    last_line = error.strip().splitlines()[-1] if error.strip() else status
    return {
        "algo": spec["algo"],
        "env": spec["env"],
        "override": spec.get("override"),
        "seed": spec["seed"],
        "status": status,
        "error": last_line,
        "run_dir": str(run_dir),
    }


def interrupted_result(spec: dict[str, Any]) -> dict[str, Any]:
    """The row of a run stopped by Ctrl-C; its folder is marked (``error.txt``), ``started.json`` removed."""
    run_dir = Path(spec["run_dir"])
    error_file = run_dir / ERROR_FILE
    if not error_file.is_file():  # the run could not mark its folder itself (killed after the grace period)
        run_dir.mkdir(parents=True, exist_ok=True)
        error_file.write_text("interrupted (Ctrl-C): this folder holds the unfinished run; run the same command again.\n")
    (run_dir / STARTED_FILE).unlink(missing_ok=True)
    return {**failed_result(spec, "interrupted", error_file.read_text()), "error": "interrupted (Ctrl-C)"}


def not_started_result(spec: dict[str, Any]) -> dict[str, Any]:
    """The row of a run that a Ctrl-C stopped before it started (nothing is written)."""
    keys = ("algo", "env", "override", "seed", "run_dir")
    return {**{k: spec.get(k) for k in keys}, "status": "not started", "error": "interrupted before it started"}
