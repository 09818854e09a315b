"""One run of a sweep (``run_one``), the local process backend, and the summary tables.

``run_one`` is a pure top-level function of a JSON-serialisable dict, so any backend can ship it. It is
idempotent: a run folder with ``result.json`` is finished and is skipped, which makes a sweep resumable.

The local backend keeps ``workers`` long-lived worker processes (``spawn`` context, one torch thread each) fed
through pipes. It does not use ``concurrent.futures.ProcessPoolExecutor`` (sb3-integration §11 suggests it):
when one of its workers dies (killed, out of memory, a segfault in a simulator) the whole executor breaks and
every pending run fails with ``BrokenProcessPool``. Here the parent knows which run each worker holds, reports
that run as crashed, starts a fresh worker and goes on with the others.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import time
import traceback
from collections.abc import Callable, Sequence
from multiprocessing.connection import Connection, wait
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


def run_one(spec: dict[str, Any]) -> dict[str, Any]:
    """Train and evaluate one (algo, env, seed, hyperparams) run in ``spec["run_dir"]``; return its metrics.

    Writes ``model.zip``, ``vecnormalize.pkl`` (when normalised), ``progress.csv`` (SB3 CSV logger),
    ``episodes.csv`` (return, length and cost of every training episode), ``monitor/*.monitor.csv``,
    ``config.json``, ``started.json`` (pid of the process running it; removed at the
    end) and, last, ``result.json``: the evaluation of the final policy, stochastic (the constraint's verdict,
    ``satisfied``) and deterministic, the last training window, the training violation and the env steps/s.
    When ``result.json`` already exists
    the run is not repeated (``"skipped": True`` in the returned dict) unless ``spec["force"]`` is true.

    :param spec: ``algo``, ``env``, ``seed``, ``hyperparams`` (a full config entry), ``run_dir``; optional
        ``eval_episodes`` (10), ``baseline_cost_limit`` (25, for algorithms without a cost limit),
        ``progress_bar`` (False), ``force`` (False), ``override`` (a label)
    """
    import torch as th
    from stable_baselines3.common.logger import configure
    from stable_baselines3.common.vec_env import VecNormalize, sync_envs_normalization

    from sb3_safe.callbacks.episode_log import EpisodeLogCallback
    from sb3_safe.zoo.config import build_model, process_hyperparams

    run_dir = Path(spec["run_dir"])
    previous = read_result(run_dir)
    if previous is not None and not spec.get("force", False):
        return {**previous, "skipped": True}
    th.set_num_threads(1)
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / ERROR_FILE).unlink(missing_ok=True)
    algo, env_id, seed = spec["algo"], spec["env"], int(spec["seed"])
    config = process_hyperparams(algo, env_id, dict(spec["hyperparams"]), f"{algo} on {env_id}")
    (run_dir / "config.json").write_text(json.dumps({k: v for k, v in spec.items() if k != "force"}, indent=2, default=str))
    # which process holds the run (for users watching a sweep, and to find a hung run to kill)
    _write_json(run_dir / STARTED_FILE, {"pid": os.getpid(), "host": os.uname().nodename, "time": time.time()})

    env = config.make_env(seed=seed, monitor_dir=str(run_dir / "monitor"))
    model = build_model(config, env, seed=seed)
    model.set_logger(configure(str(run_dir), ["csv"]))
    cost_key = getattr(model, "cost_info_key", "cost")
    callbacks = [*config.make_callbacks(), EpisodeLogCallback(run_dir / EPISODES_FILE, cost_key=cost_key)]
    start = time.time()
    model.learn(config.n_timesteps, callback=callbacks, progress_bar=bool(spec.get("progress_bar", False)))
    train_seconds = time.time() - start
    model.save(run_dir / "model.zip")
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
    _write_json(run_dir / RESULT_FILE, result)
    (run_dir / STARTED_FILE).unlink(missing_ok=True)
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


# ---------------------------------------------------------------------------------------------------------------------
# Local backend
# ---------------------------------------------------------------------------------------------------------------------
def _worker_loop(conn: Connection) -> None:
    """Worker process: receive run specs, answer ``("done", result)`` or ``("error", traceback)``; None stops."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import torch as th

    th.set_num_threads(1)
    while True:
        spec = conn.recv()
        if spec is None:
            return
        try:
            conn.send(("done", run_one(spec)))
        except Exception:
            conn.send(("error", traceback.format_exc()))


def run_serial(
    specs: Sequence[dict[str, Any]], on_result: Callable[[dict[str, Any]], None] | None = None
) -> list[dict[str, Any]]:
    """Run ``specs`` one after the other in this process (debugging: no spawn; a hard crash ends the sweep).

    A run that raises is reported as failed and the next one starts, as in the other backends.
    """
    rows = []
    for spec in specs:
        try:
            row = run_one(spec)
        except Exception:
            row = failed_result(spec, "failed", traceback.format_exc())
        rows.append(row)
        if on_result is not None:
            on_result(row)
    return rows


class _WorkerPool:
    """Long-lived spawned workers, each holding at most one run; a dead worker's run is reported as crashed."""

    def __init__(self, specs: Sequence[dict[str, Any]], pending: list[int], report: Callable[[int, dict[str, Any]], None]):
        self.specs = specs
        self.pending = pending
        self.report = report
        self.ctx = mp.get_context("spawn")
        self.busy: dict[Connection, tuple[Any, int | None]] = {}  # parent end -> (process, index of its run)

    def start_worker(self) -> None:
        parent_end, child_end = self.ctx.Pipe()
        process = self.ctx.Process(target=_worker_loop, args=(child_end,), daemon=True)
        process.start()
        child_end.close()
        self.busy[parent_end] = (process, None)
        self.assign(parent_end)

    def assign(self, conn: Connection) -> None:
        """Give the worker the next pending run, or stop it when none is left."""
        process, _ = self.busy[conn]
        if self.pending:
            index = self.pending.pop()
            conn.send(self.specs[index])
            self.busy[conn] = (process, index)
        else:
            conn.send(None)
            process.join(timeout=10)
            del self.busy[conn]

    def handle(self, conn: Connection) -> None:
        """A message or the death of the worker behind ``conn``."""
        process, index = self.busy[conn]
        try:
            kind, payload = conn.recv()
        except (EOFError, OSError):  # the worker died while holding a run
            process.join(timeout=5)
            del self.busy[conn]
            if index is not None:
                code = process.exitcode
                why = f"killed by signal {-code}" if code is not None and code < 0 else f"exit code {code}"
                self.report(index, failed_result(self.specs[index], "crashed", f"worker process died ({why})"))
            if self.pending:
                self.start_worker()
            return
        assert index is not None
        if kind == "done":
            self.report(index, payload)
        else:
            self.report(index, failed_result(self.specs[index], "failed", payload))
        self.assign(conn)

    def run(self, workers: int) -> None:
        try:
            for _ in range(min(workers, len(self.pending))):
                self.start_worker()
            while self.busy:
                sentinels = {self.busy[conn][0].sentinel: conn for conn in self.busy}
                for item in wait([*self.busy, *sentinels]):
                    conn = sentinels.get(item, item)  # type: ignore[call-overload]
                    if conn in self.busy:
                        self.handle(conn)
        finally:
            for conn, (process, _) in list(self.busy.items()):
                process.kill()
                conn.close()


def run_local(
    specs: Sequence[dict[str, Any]], workers: int = 2, on_result: Callable[[dict[str, Any]], None] | None = None
) -> list[dict[str, Any]]:
    """Run ``specs`` on ``workers`` spawned processes; finished runs are skipped, failed ones reported.

    :param specs: run dicts (see :func:`run_one`)
    :param workers: number of worker processes
    :param on_result: called with each run's row as soon as it is known (progress output)
    :return: one row per spec, in the order of ``specs``
    """
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}.")
    results: dict[int, dict[str, Any]] = {}

    def report(index: int, row: dict[str, Any]) -> None:
        results[index] = row
        if on_result is not None:
            on_result(row)

    pending = []
    for index, spec in enumerate(specs):
        previous = read_result(spec["run_dir"])
        if previous is not None and not spec.get("force", False):
            report(index, {**previous, "skipped": True})
        else:
            pending.append(index)
    pending.reverse()  # pop() from the end keeps the grid order
    _WorkerPool(specs, pending, report).run(workers)
    return [results[i] for i in range(len(specs))]
