"""``CheckpointSelection``: evaluate every checkpoint of one or more runs and pick Last / Best* (the model selection
of "Learning to Run a Marathon" §4.4-4.6; see ``docs/marathon.rst``).

Outputs in ``out_dir``: ``episodes.csv`` (one row per run x checkpoint x seed), ``checkpoints.csv`` (aggregates),
``selection.json`` (the four rules per run, plus the settings), ``summary.csv`` (per method x rule x metric over
runs) and ``plots/<run>.png``.
"""

from __future__ import annotations

import importlib
import json
import multiprocessing
import os
import warnings
from collections.abc import Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import pandas as pd
import torch
from tqdm.auto import tqdm

from sb3_safe.callbacks.even_checkpoints import load_sidecars
from sb3_safe.selection.evaluation import EPISODE_COLUMNS, CheckpointTask, evaluate_checkpoint
from sb3_safe.selection.metrics import (
    DISTANCE_RULES,
    DistanceRule,
    aggregate_checkpoints,
    select_checkpoints,
    summarize,
)
from sb3_safe.selection.plots import plot_run


@dataclass
class SelectionResult:
    """Tables of a selection (also written to disk by :meth:`CheckpointSelection.run`)."""

    episodes: pd.DataFrame
    checkpoints: pd.DataFrame
    selection: dict[str, Any]
    summary: pd.DataFrame
    out_dir: str | None = None
    plots: list[str] | None = None


def _worker_init() -> None:
    """One torch thread per worker (the pool provides the parallelism). The worker knows the sb3-safe ids
    (MarathonHopper-v5, ...): unpickling this function imports this module, and so the package."""
    torch.set_num_threads(1)


def expand_run_dirs(run_dirs: Sequence[str]) -> list[str]:
    """Each folder with checkpoints is a run; a folder without any but with run subfolders stands for those.

    So ``sb3-safe select logs/`` evaluates every run under ``logs/`` (one level deep). Missing folders are kept
    and reported by :meth:`CheckpointSelection.tasks`.
    """
    expanded: list[str] = []
    for run_dir in run_dirs:
        if not os.path.isdir(run_dir) or load_sidecars(run_dir):
            expanded.append(run_dir)
            continue
        children = [
            os.path.join(run_dir, name)
            for name in sorted(os.listdir(run_dir))
            if os.path.isdir(os.path.join(run_dir, name)) and load_sidecars(os.path.join(run_dir, name))
        ]
        expanded.extend(children or [run_dir])
    return expanded


def check_env_id(env_id: str) -> None:
    """Raise ``ValueError`` with gymnasium's message if ``env_id`` (or ``"module:EnvId"``) cannot be made."""
    try:
        if ":" in env_id:
            module_name, env_id = env_id.split(":", 1)
            importlib.import_module(module_name)
        gym.spec(env_id)
    except (gym.error.Error, ImportError) as error:
        raise ValueError(f"cannot evaluate on {env_id!r}: {error}") from None


def _run_names(run_dirs: Sequence[str]) -> list[str]:
    """Short unique names: folder base names, or paths relative to the common parent when base names clash."""
    paths = [os.path.normpath(os.path.abspath(d)) for d in run_dirs]
    if len(set(paths)) != len(paths):
        raise ValueError("the same run directory was given twice")
    names = [os.path.basename(p) for p in paths]
    if len(set(names)) == len(names):
        return names
    common = os.path.commonpath(paths)
    return [os.path.relpath(p, common).replace(os.sep, "__") for p in paths]


class CheckpointSelection:
    """Offline checkpoint evaluation and selection.

    :param run_dirs: run folders, each holding the checkpoints and sidecars of :class:`EvenCheckpointCallback`,
        or parent folders of such run folders (see :func:`expand_run_dirs`)
    :param env_id: gymnasium id to evaluate on (built by ``make_marathon_env``); default: the ``env_id`` recorded
        in the sidecars. For an env registered by a module of your own, use gymnasium's ``"module:EnvId"`` form
        so that worker processes can import it.
    :param seeds: evaluation seeds; every checkpoint is evaluated once per seed from ``reset(seed=seed)``
    :param eval_limit: step limit of evaluation episodes; None (default) = unlimited, stopped at ``safety_cap``
    :param safety_cap: step cap of unlimited evaluation episodes (such episodes are flagged ``capped``)
    :param deterministic: deterministic actions
    :param distance_rule: ``"product_of_means"`` (default, reference code) or ``"mean_of_products"``
    :param n_workers: evaluation processes; 1 evaluates in this process
    :param env_kwargs: passed to ``make_marathon_env`` (``time_feature``) and ``gym.make``; by default the
        ``time_feature`` recorded in the sidecars (``marathon_env``) is used, so the eval env gives the policy the
        observations it was trained on
    :param method: method label for all runs; default: the sidecar's (``baseline``/``dynamic``/``static``)
    :param algo: algorithm class (``"module:Class"`` or ``PPO``/``A2C``/``TRPO``) if the sidecars do not say
    :param n_bootstrap: bootstrap resamples for the CI of the median over runs (0: no CI)
    :param progress_bar: show a progress bar over the evaluation episodes
    """

    def __init__(
        self,
        run_dirs: Sequence[str],
        env_id: str | None = None,
        seeds: Iterable[int] = range(10),
        eval_limit: int | None = None,
        safety_cap: int = 100_000,
        deterministic: bool = True,
        distance_rule: DistanceRule = "product_of_means",
        n_workers: int = 1,
        env_kwargs: dict[str, Any] | None = None,
        method: str | None = None,
        algo: str | None = None,
        n_bootstrap: int = 2000,
        progress_bar: bool = True,
    ) -> None:
        if isinstance(run_dirs, str):
            run_dirs = [run_dirs]
        if len(run_dirs) == 0:
            raise ValueError("give at least one run directory")
        self.seeds = [int(s) for s in seeds]
        if not self.seeds:
            raise ValueError("give at least one evaluation seed")
        if len(set(self.seeds)) != len(self.seeds):
            raise ValueError(f"evaluation seeds must be distinct, got {self.seeds}")
        if eval_limit is not None and eval_limit < 1:
            raise ValueError(f"eval_limit must be >= 1 or None, got {eval_limit}")
        if safety_cap < 1:
            raise ValueError(f"safety_cap must be >= 1, got {safety_cap}")
        if distance_rule not in DISTANCE_RULES:
            raise ValueError(f"distance_rule must be one of {DISTANCE_RULES}, got {distance_rule!r}")
        if n_workers < 1:
            raise ValueError(f"n_workers must be >= 1, got {n_workers}")
        self.run_dirs = expand_run_dirs(run_dirs)
        self.run_names = _run_names(self.run_dirs)
        self.env_id = env_id
        self.eval_limit = eval_limit
        self.safety_cap = int(safety_cap)
        self.deterministic = deterministic
        self.distance_rule: DistanceRule = distance_rule
        self.n_workers = int(n_workers)
        self.env_kwargs = dict(env_kwargs or {})
        self.method = method
        self.algo = algo
        self.n_bootstrap = int(n_bootstrap)
        self.progress_bar = progress_bar
        self.n_expected: dict[str, int] = {}

    # -- discovery -------------------------------------------------------------------------------------------------
    def tasks(self) -> list[CheckpointTask]:
        """One task per saved checkpoint of every run (aliases are evaluated with the checkpoint they point to)."""
        tasks = []
        for run, run_dir in zip(self.run_names, self.run_dirs, strict=True):
            sidecars = load_sidecars(run_dir)
            if not sidecars:
                raise FileNotFoundError(f"no checkpoints (sidecar .json + model .zip) found in {run_dir}")
            ks = [int(s["k"]) for s in sidecars]
            if len(set(ks)) != len(ks):
                raise ValueError(f"{run_dir} holds several checkpoints with the same index (two name prefixes?)")
            self.n_expected[run] = max(int(s.get("n_checkpoints", max(ks))) for s in sidecars)
            run_tasks = []
            for sidecar in sidecars:
                env_id = self.env_id or sidecar.get("env_id")
                if not env_id:
                    raise ValueError(f"{sidecar['sidecar_path']} records no env id; pass env_id (--env)")
                env_kwargs = {**self._recorded_env_kwargs(sidecar), **self.env_kwargs}
                algo = self.algo or sidecar.get("algo")
                if not algo:
                    raise ValueError(f"{sidecar['sidecar_path']} records no algorithm; pass algo (--algo)")
                run_tasks.append(
                    CheckpointTask(
                        run=run,
                        method=self.method or sidecar.get("method") or "unknown",
                        checkpoint=int(sidecar["k"]),
                        num_timesteps=int(sidecar["num_timesteps"]),
                        model_path=sidecar["model_path"],
                        vecnormalize_path=sidecar["vecnormalize_path"],
                        algo=algo,
                        env_id=env_id,
                        seeds=self.seeds,
                        eval_limit=self.eval_limit,
                        safety_cap=self.safety_cap,
                        deterministic=self.deterministic,
                        env_kwargs=env_kwargs,
                        aliases=[int(a) for a in sidecar.get("aliases", [])],
                    )
                )
            for env_id in sorted({t.env_id for t in run_tasks}):
                check_env_id(env_id)
            tasks.extend(run_tasks)
            aliases = {a for t in run_tasks for a in t.aliases}
            missing = sorted(set(range(1, self.n_expected[run] + 1)) - set(ks) - aliases)
            if missing:
                warnings.warn(f"run {run} ({run_dir}) misses checkpoints {missing}: selecting among the present ones")
        return tasks

    @staticmethod
    def _recorded_env_kwargs(sidecar: dict[str, Any]) -> dict[str, Any]:
        """Observation options the run was trained with (the sidecar's ``marathon_env``), for the eval env.

        Only ``time_feature`` changes what the policy sees; a training limit or ``truncation_as_terminal`` is never
        carried over to evaluation. ``env_kwargs`` given to the selection override it.
        """
        recorded = sidecar.get("marathon_env") or {}
        time_feature = recorded.get("time_feature")
        return {"time_feature": time_feature} if time_feature is not None else {}

    # -- evaluation ------------------------------------------------------------------------------------------------
    def evaluate(self, tasks: list[CheckpointTask] | None = None) -> pd.DataFrame:
        """Evaluate all tasks (over a process pool if ``n_workers > 1``); the ``episodes.csv`` table."""
        tasks = self.tasks() if tasks is None else tasks
        rows: list[dict[str, Any]] = []
        total = len(tasks) * len(self.seeds)
        with tqdm(total=total, desc="evaluating checkpoints", unit="episode", disable=not self.progress_bar) as bar:
            if self.n_workers == 1:
                for task in tasks:
                    rows.extend(evaluate_checkpoint(task))
                    bar.update(len(task.seeds))
            else:
                # spawn: a clean interpreter per worker (forking a process with torch threads can deadlock)
                context = multiprocessing.get_context("spawn")
                with ProcessPoolExecutor(max_workers=self.n_workers, mp_context=context, initializer=_worker_init) as pool:
                    futures = {pool.submit(evaluate_checkpoint, task): task for task in tasks}
                    for future in as_completed(futures):
                        rows.extend(future.result())
                        bar.update(len(futures[future].seeds))
        episodes = pd.DataFrame(rows, columns=EPISODE_COLUMNS)
        episodes["alias_of"] = episodes["alias_of"].astype("Int64")
        return episodes.sort_values(["run", "checkpoint", "seed"], kind="stable").reset_index(drop=True)

    def checkpoint_files(self) -> dict[tuple[str, int], tuple[str, str | None]]:
        """``(run, k) -> (model zip, VecNormalize file or None)`` of every saved checkpoint, absolute paths."""
        files = {}
        for run, run_dir in zip(self.run_names, self.run_dirs, strict=True):
            if os.path.isdir(run_dir):
                for sidecar in load_sidecars(run_dir):
                    vecnormalize = sidecar["vecnormalize_path"]
                    files[(run, int(sidecar["k"]))] = (
                        os.path.abspath(sidecar["model_path"]),
                        os.path.abspath(vecnormalize) if vecnormalize else None,
                    )
        return files

    def select(self, episodes: pd.DataFrame) -> SelectionResult:
        """Aggregate ``episodes`` and apply the selection rules (no evaluation, no files); every pick gets the path
        of its model zip (``model_path``) and VecNormalize statistics (``vecnormalize_path``)."""
        checkpoints = aggregate_checkpoints(episodes, self.distance_rule)
        selection = select_checkpoints(checkpoints, self.n_expected or None)
        files = self.checkpoint_files()
        for run, run_selection in selection.items():
            for pick in run_selection["rules"].values():
                if pick is not None:
                    pick["model_path"], pick["vecnormalize_path"] = files.get((run, pick["checkpoint"]), (None, None))
        summary = summarize(selection, n_bootstrap=self.n_bootstrap)
        return SelectionResult(episodes=episodes, checkpoints=checkpoints, selection=selection, summary=summary)

    def settings(self) -> dict[str, Any]:
        """The evaluation settings recorded in ``selection.json``."""
        return {
            "env_id": self.env_id,
            "seeds": self.seeds,
            "eval_limit": self.eval_limit,
            "safety_cap": self.safety_cap,
            "deterministic": self.deterministic,
            "distance_rule": self.distance_rule,
            "env_kwargs": self.env_kwargs,
            "run_dirs": {name: os.path.abspath(d) for name, d in zip(self.run_names, self.run_dirs, strict=True)},
        }

    def run(self, out_dir: str, plot: bool = True) -> SelectionResult:
        """Evaluate, select and write ``episodes.csv``, ``checkpoints.csv``, ``selection.json``, ``summary.csv`` and
        (if ``plot``) ``plots/<run>.png`` into ``out_dir``."""
        result = self.select(self.evaluate())
        os.makedirs(out_dir, exist_ok=True)
        result.episodes.to_csv(os.path.join(out_dir, "episodes.csv"), index=False)
        result.checkpoints.to_csv(os.path.join(out_dir, "checkpoints.csv"), index=False)
        result.summary.to_csv(os.path.join(out_dir, "summary.csv"), index=False)
        with open(os.path.join(out_dir, "selection.json"), "w") as file_handler:
            json.dump({"settings": self.settings(), "runs": result.selection}, file_handler, indent=2)
        result.plots = []
        if plot:
            os.makedirs(os.path.join(out_dir, "plots"), exist_ok=True)
            for run, run_selection in result.selection.items():
                table = result.checkpoints[result.checkpoints["run"] == run]
                result.plots.append(plot_run(table, run_selection, os.path.join(out_dir, "plots", f"{run}.png")))
        result.out_dir = out_dir
        return result


def default_out_dir(run_dirs: Sequence[str]) -> str:
    """``RUN_DIR/selection`` for one run, else ``<common parent>/selection``."""
    paths = [os.path.abspath(d) for d in run_dirs]
    base = paths[0] if len(paths) == 1 else os.path.commonpath(paths)
    return os.path.join(base, "selection")
