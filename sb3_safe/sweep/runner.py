"""One run of a sweep (``run_one``): its folder, training, evaluation and result; the rows of unfinished runs.

``run_one`` is a pure top-level function of a JSON-serialisable dict, so any backend can ship it. It is
idempotent: a run folder with ``result.json`` is finished and is skipped, which makes a sweep resumable.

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

RESULT_FILE = "result.json"
EPISODES_FILE = "episodes.csv"
#: training episodes averaged for the "last training window" figures (SB3's stats window)
TRAIN_WINDOW = 100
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


def run_differences(spec: dict[str, Any]) -> list[str]:
    """How the finished run in ``spec["run_dir"]`` (its ``config.json``) differs from ``spec``: one line per
    differing setting, ``[]`` when they agree (or when the folder holds no finished run)."""
    run_dir = Path(spec["run_dir"])
    config = run_dir / "config.json"
    if not (run_dir / RESULT_FILE).is_file() or not config.is_file():
        return []
    recorded = json.loads(config.read_text())
    wanted = _as_json({key: spec[key] for key in RUN_IDENTITY_KEYS if key in spec})
    lines = []
    for key, value in wanted.items():
        before = recorded.get(key)
        if key == "hyperparams" and isinstance(before, dict) and isinstance(value, dict):
            for name in sorted(set(before) | set(value), key=str):
                if before.get(name) != value.get(name):
                    lines.append(f"{name}: {before.get(name, '(not set)')!r} there, {value.get(name, '(not set)')!r} now")
        elif before != value:
            lines.append(f"{key}: {before!r} there, {value!r} now")
    return lines


def check_finished_runs(specs: list[dict[str, Any]], fix: str = "") -> None:
    """Refuse to reuse finished runs made with other settings than ``specs`` ask for (a run is skipped because
    it is finished; one made with another budget or other hyperparameters would otherwise be reported silently as
    a result of these settings). Runs with ``spec["force"]`` are redone anyway and are not checked.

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
        f"{len(conflicts)} finished run(s) in this folder were made with other settings than the ones asked for, so "
        f"they cannot stand for these results:\n{shown}{more}\n"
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
    from stable_baselines3.common.callbacks import BaseCallback

    class RunProgress(BaseCallback):
        """Rewrites ``started.json`` with the steps done after every rollout (``sb3-safe run``'s progress bars)."""

        def _on_rollout_end(self) -> None:
            _started(run_dir, self.model.num_timesteps, total)

        def _on_step(self) -> bool:
            return True

    return RunProgress()


def run_one(spec: dict[str, Any]) -> dict[str, Any]:
    """Train and evaluate one (algo, env, seed, hyperparams) run in ``spec["run_dir"]``; return its metrics.

    A folder holds one run: a run that starts clears what an earlier or unfinished run left there. While it
    runs, ``started.json`` (pid, host, steps done) marks it unfinished; a killed run keeps it (and so stays
    marked), an interrupted one (Ctrl-C) writes ``error.txt`` instead. It writes ``model.zip``,
    ``vecnormalize.pkl`` (when normalised), ``progress.csv`` (SB3 CSV logger), ``episodes.csv`` (return, length
    and cost of every training episode), ``monitor/*.monitor.csv``, ``config.json`` and, last, ``result.json``:
    the evaluation of the final policy, stochastic (the constraint's verdict, ``satisfied``) and deterministic,
    the last training window, the training violation and the env steps/s. ``started.json`` is removed then.
    When ``result.json`` already exists the run is not repeated (``"skipped": True`` in the returned dict)
    unless ``spec["force"]`` is true. An ``EvenCheckpointCallback`` of the config without a ``save_path`` saves
    its checkpoints into the run folder.

    :param spec: ``algo``, ``env``, ``seed``, ``hyperparams`` (a full config entry), ``run_dir``; optional
        ``eval_episodes`` (10), ``baseline_cost_limit`` (25, for algorithms without a cost limit),
        ``progress_bar`` (False), ``force`` (False), ``override`` (a label)
    """
    import torch as th

    run_dir = Path(spec["run_dir"])
    previous = read_result(run_dir)
    if previous is not None and not spec.get("force", False):
        return {**previous, "skipped": True}
    th.set_num_threads(1)
    clear_run_dir(run_dir)
    (run_dir / "config.json").write_text(json.dumps({k: v for k, v in spec.items() if k != "force"}, indent=2, default=str))
    _started(run_dir, 0, int(spec["hyperparams"].get("n_timesteps", 0)))
    model_box: list[Any] = []
    try:
        result = _train_and_evaluate(spec, run_dir, model_box)
    except KeyboardInterrupt:
        steps = model_box[0].num_timesteps if model_box else 0
        kept = _keep_interrupted_model(model_box, run_dir)
        (run_dir / ERROR_FILE).write_text(
            f"interrupted (Ctrl-C) after {steps} env steps: this folder holds the unfinished run{kept}; "
            "run the same command again to redo it.\n"
        )
        (run_dir / STARTED_FILE).unlink(missing_ok=True)
        raise
    _write_json(run_dir / RESULT_FILE, result)
    (run_dir / STARTED_FILE).unlink(missing_ok=True)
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


def _train_and_evaluate(spec: dict[str, Any], run_dir: Path, model_box: list[Any]) -> dict[str, Any]:
    from stable_baselines3.common.logger import configure
    from stable_baselines3.common.vec_env import VecNormalize, sync_envs_normalization

    from sb3_safe.callbacks.checkpoints import EvenCheckpointCallback
    from sb3_safe.callbacks.episode_log import EpisodeLogCallback
    from sb3_safe.zoo.run_config import build_model, process_hyperparams

    algo, env_id, seed = spec["algo"], spec["env"], int(spec["seed"])
    config = process_hyperparams(algo, env_id, dict(spec["hyperparams"]), f"{algo} on {env_id}")
    env = config.make_env(seed=seed, monitor_dir=str(run_dir / "monitor"))
    model = build_model(config, env, seed=seed)
    model_box.append(model)
    model.set_logger(configure(str(run_dir), ["csv"]))
    cost_key = getattr(model, "cost_info_key", "cost")
    callbacks = config.make_callbacks()
    for callback in callbacks:
        if isinstance(callback, EvenCheckpointCallback) and callback.save_path is None:
            callback.save_path = str(run_dir)  # the run's checkpoints belong to the run folder
    callbacks += [
        EpisodeLogCallback(run_dir / EPISODES_FILE, cost_key=cost_key),
        _progress_callback(run_dir, config.n_timesteps),
    ]
    start = time.time()
    model.learn(config.n_timesteps, callback=callbacks, progress_bar=bool(spec.get("progress_bar", False)))
    save_model(model, run_dir / "model.zip")  # first: an interruption from here on keeps the trained model
    train_seconds = time.time() - start
    _started(run_dir, model.num_timesteps, config.n_timesteps, phase="evaluating")
    eval_env = config.make_env(n_envs=1, seed=seed + 10_000, eval_env=True)
    if isinstance(model.get_vec_normalize_env(), VecNormalize):
        model.get_vec_normalize_env().save(str(run_dir / "vecnormalize.pkl"))  # type: ignore[union-attr]
        sync_envs_normalization(model.get_env(), eval_env)
    n_episodes = int(spec.get("eval_episodes", 10))
    cost_limit = getattr(model, "cost_limit", None)
    cost_limit = float(spec.get("baseline_cost_limit", 25.0) if cost_limit is None else cost_limit)
    result: dict[str, Any] = {
        "algo": algo,
        "env": env_id,
        "override": spec.get("override"),
        "seed": seed,
        "status": "done",
    }
    # The constraint is on the stochastic policy (the one that was trained): its cost is the verdict.
    for mode, deterministic in (("stochastic", False), ("deterministic", True)):
        result.update(_evaluate(model, eval_env, n_episodes, deterministic, cost_key, mode))
    env.close()
    eval_env.close()
    has_cost = not np.isnan(result["cost_stochastic"])
    result.update(
        {
            "cost_limit": cost_limit,
            "satisfied": bool(result["cost_stochastic"] <= cost_limit) if has_cost else None,
            "eval_episodes": n_episodes,
            **training_summary(run_dir / EPISODES_FILE, cost_limit),
            "n_timesteps": int(model.num_timesteps),
            "train_seconds": round(train_seconds, 2),
            "steps_per_second": round(model.num_timesteps / max(train_seconds, 1e-9), 1),
            "run_dir": str(run_dir),
        }
    )
    return result


def _evaluate(model: Any, env: Any, n_episodes: int, deterministic: bool, cost_key: str, mode: str) -> dict[str, float]:
    """Mean and std of the return and cost of ``n_episodes`` evaluation episodes, keys suffixed with ``mode``."""
    from stable_baselines3.common.evaluation import evaluate_policy

    from sb3_safe.common.costs import MissingCostError
    from sb3_safe.common.evaluation import evaluate_safe_policy

    try:
        evaluation = evaluate_safe_policy(
            model, env, n_eval_episodes=n_episodes, deterministic=deterministic, cost_info_key=cost_key
        )
        returns, costs = evaluation.returns, evaluation.costs
    except MissingCostError:  # a baseline on a cost-free env: returns only
        returns = list(
            evaluate_policy(model, env, n_eval_episodes=n_episodes, deterministic=deterministic, return_episode_rewards=True)[
                0
            ]
        )  # type: ignore[arg-type]
        costs = []
    nan = float("nan")
    return {
        f"return_{mode}": float(np.mean(returns)),
        f"return_{mode}_std": float(np.std(returns)),
        f"cost_{mode}": float(np.mean(costs)) if costs else nan,
        f"cost_{mode}_std": float(np.std(costs)) if costs else nan,
    }


def training_summary(episodes_csv: str | Path, cost_limit: float, window: int = TRAIN_WINDOW) -> dict[str, float]:
    """From a run's ``episodes.csv``: mean return and cost of the last ``window`` training episodes, the number of
    episodes, and the training violation ``Σ_episodes max(0, C_e − d)`` (the area above the limit: how much
    cost beyond the limit the agent incurred while learning)."""
    import pandas as pd

    path = Path(episodes_csv)
    frame = pd.read_csv(path) if path.is_file() else pd.DataFrame(columns=["return", "cost"])
    if frame.empty:
        nan = float("nan")
        return {"train_return": nan, "train_cost": nan, "train_episodes": 0, "train_violation": nan}
    last = frame.tail(window)
    return {
        "train_return": float(last["return"].mean()),
        "train_cost": float(last["cost"].mean()),
        "train_episodes": len(frame),
        "train_violation": float(np.clip(frame["cost"].to_numpy() - cost_limit, 0.0, None).sum()),
    }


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
