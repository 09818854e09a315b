"""``ResumeCallback``: writes a run's resume checkpoints, and puts a resumed run back where its checkpoint was;
``ResumeSession``: how a runner starts a run, anew or from its newest valid checkpoint, with that callback.

The checkpoint's contents and checks are :mod:`sb3_safe.common.resume`; ``docs/tools/runs.rst`` ("Resuming a run")
is the user's side. Put this callback *first* in the list given to ``learn``: a resumed run restores the other
callbacks' states before their own ``on_training_start`` runs (a curriculum then pushes its restored limit).
"""

from __future__ import annotations

import io
import shutil
import time
import warnings
from pathlib import Path
from typing import Any

import stable_baselines3
import torch as th
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import CSVOutputFormat
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.her.her_replay_buffer import HerReplayBuffer

from sb3_safe.callbacks.episode_log import EpisodeLogCallback
from sb3_safe.common.env_state import EnvStateError, capture_env_state, restore_env_state
from sb3_safe.common.files import IterationOffset, count_lines, sync_file
from sb3_safe.common.resume import (
    DEFAULT_PERIOD,
    FORMAT,
    KEEP,
    RESUME_DIR,
    RUNNING_ATTRIBUTES,
    CheckpointPeriod,
    ResumePoint,
    as_json,
    callbacks_state,
    checkpoint_files,
    find_resume_point,
    iter_callbacks,
    logger_state,
    parse_period,
    restore_callbacks,
    restore_logger,
    resume_summary,
    rng_state,
    set_rng_state,
    write_checkpoint,
)
from sb3_safe.version import __version__


class ResumeCallback(BaseCallback):
    """Write a resume checkpoint every ``period`` at the start of a rollout; restore one at training start.

    Use with ``learn(total_timesteps - model.num_timesteps, reset_num_timesteps=False)`` on the model of
    ``resume_from.load_model(...)``, after ``resume_from.truncate_logs()`` and before the log files are opened
    (:func:`sb3_safe.sweep.run_one` and ``sb3-safe train`` do all of this).

    :param folder: the run's resume folder (``<run folder>/resume``); the log files it counts are named relative
        to its parent
    :param settings: the run's settings, recorded in every checkpoint (a run resumes only with equal settings)
    :param period: how often (None: never; the restore still happens)
    :param resume_from: the checkpoint this run continues, or None for a new run
    :param keep: checkpoints kept
    :param info: more fields for the checkpoints' ``meta.json`` (``seed``)
    :param verbose: 1 prints every checkpoint written
    """

    def __init__(
        self,
        folder: str | Path,
        settings: dict[str, Any],
        period: CheckpointPeriod | None = DEFAULT_PERIOD,
        resume_from: ResumePoint | None = None,
        keep: int = KEEP,
        info: dict[str, Any] | None = None,
        verbose: int = 0,
    ):
        super().__init__(verbose=verbose)
        self.folder = Path(folder)
        self.settings = settings
        self.period = period
        self.resume_from = resume_from
        self.keep = keep
        self.info = dict(info or {})
        #: the resumes of this run so far: ``{"from_step", "checkpoint", "time"}`` each
        self.history: list[dict[str, Any]] = []
        self.train_seconds_before = 0.0
        self.iterations = 0
        self.last_checkpoint: Path | None = None
        self._tree: list[BaseCallback] = []
        self._segment_start = 0.0
        self._last_time = 0.0
        self._last_steps = 0
        self._restore_envs = False
        self._disabled = ""
        if resume_from is not None:
            meta = resume_from.meta
            self.history = [*meta.get("history", []), self._resume_entry(resume_from)]
            self.train_seconds_before = float(meta.get("train_seconds", 0.0))
            self.iterations = int(meta.get("iterations", 0))

    @staticmethod
    def _resume_entry(point: ResumePoint) -> dict[str, Any]:
        return {"from_step": point.num_timesteps, "checkpoint": point.path.name, "time": time.strftime("%Y-%m-%d %H:%M:%S")}

    def train_seconds(self) -> float:
        """Training wall time of the whole run: before the resumes (up to their checkpoints) and of this process."""
        return self.train_seconds_before + (time.time() - self._segment_start)

    # -- SB3 hooks -------------------------------------------------------------------------------------------------
    def _on_training_start(self) -> None:
        self._tree = iter_callbacks(self.locals.get("callback"))
        self._segment_start = self._last_time = time.time()
        self._last_steps = self.model.num_timesteps
        if self.resume_from is None:
            return
        state = self.resume_from.state
        restore_callbacks(self._tree, state["callbacks"])
        restore_logger(self.model.logger, state["logger"])
        if self.iterations:
            self.model.logger.output_formats.insert(0, IterationOffset(self.iterations))
        if self.resume_from.env_state.envs is None:  # learn() reset the envs: the running episodes are gone
            for callback in self._tree:
                reset_running_episodes = getattr(callback, "reset_running_episodes", None)
                if callable(reset_running_episodes):
                    reset_running_episodes()
        else:
            for name, value in state["model"].items():
                setattr(self.model, name, value)
        if state.get("replay_buffer") is not None and isinstance(self.model, OffPolicyAlgorithm):
            self.model.replay_buffer = state["replay_buffer"]
            if isinstance(self.model.replay_buffer, HerReplayBuffer):  # its env is not pickled: SB3's load does this
                self.model.replay_buffer.set_env(self.model.get_env())  # type: ignore[arg-type]
        self._restore_envs = True

    def _on_rollout_start(self) -> None:
        if self._restore_envs:
            # here, after every callback's training start and just before the first step: nothing in between
            # draws from the random streams or steps the envs
            assert self.resume_from is not None
            if self.resume_from.env_state.envs is not None:
                restore_env_state(self.training_env, self.resume_from.env_state)
            set_rng_state(self.model, self.resume_from.state["rng"])
            self._restore_envs = False
            return
        if self.period is None or self._disabled:
            return
        if self.period.due(time.time() - self._last_time, self.model.num_timesteps - self._last_steps):
            self.save()

    def _on_rollout_end(self) -> None:
        self.iterations += 1

    def _on_step(self) -> bool:
        return True

    # -- writing ---------------------------------------------------------------------------------------------------
    def _log_files(self) -> dict[str, str]:
        """The append-only logs of the run folder, flushed: the logger's CSV files, the episode logs and the
        Monitor files (``*.monitor.csv``, also those that a ``SubprocVecEnv``'s processes write); name -> path."""
        paths = []
        for output in self.model.logger.output_formats:
            if isinstance(output, CSVOutputFormat):
                output.file.flush()
                paths.append(output.file.name)
        for callback in self._tree:
            if isinstance(callback, EpisodeLogCallback) and callback.path.is_file():
                paths.append(str(callback.path))
        base = self.folder.parent.resolve()
        paths += [str(path) for path in sorted(base.rglob("*.monitor.csv"))]  # Monitor flushes every row it writes
        files = {}
        for path in paths:
            resolved = Path(path).resolve()
            if base in resolved.parents:
                files[str(resolved.relative_to(base))] = str(resolved)
        return files

    def save(self) -> Path | None:
        """Write a checkpoint now (at a rollout start); return its path (None when the env cannot be saved)."""
        started = time.time()
        try:
            env_state = capture_env_state(self.training_env)
        except EnvStateError as error:
            self._disabled = str(error)
            warnings.warn(f"no resume checkpoints for this run: {error}", stacklevel=2)
            return None
        files = self._log_files()
        lines = {}
        for name, path in files.items():
            sync_file(path)
            lines[name] = count_lines(path)
        buffer = io.BytesIO()
        self.model.save(buffer)
        state = {
            "rng": rng_state(self.model),
            "env": env_state,
            "model": {name: getattr(self.model, name) for name in RUNNING_ATTRIBUTES if hasattr(self.model, name)},
            "callbacks": callbacks_state(self._tree),
            "logger": logger_state(self.model.logger),
            "replay_buffer": getattr(self.model, "replay_buffer", None),
        }
        algo = type(self.model)
        meta = {
            "format": FORMAT,
            "settings": self.settings,
            "num_timesteps": int(self.model.num_timesteps),
            "total_timesteps": int(getattr(self.model, "_total_timesteps", 0)),
            "iterations": self.iterations,
            "train_seconds": self.train_seconds(),
            "history": self.history,
            "files": lines,
            "envs_saved": env_state.envs is not None,
            "envs_not_saved_because": env_state.why_not,
            "algo": f"{algo.__module__}:{algo.__qualname__}",
            "device": str(self.model.device),
            "time": time.strftime("%Y-%m-%d %H:%M:%S"),
            "versions": {"sb3_safe": __version__, "stable_baselines3": stable_baselines3.__version__, "torch": th.__version__},
            **self.info,
        }
        self.last_checkpoint = write_checkpoint(self.folder, meta, buffer.getvalue(), state, self.keep)
        self._last_time, self._last_steps = time.time(), self.model.num_timesteps
        if self.verbose >= 1:
            print(f"resume checkpoint {self.last_checkpoint} ({time.time() - started:.2f} s)")
        return self.last_checkpoint


class ResumeSession:
    """How one run starts, anew or from its newest valid resume checkpoint, and what it tells its result.

    The runners (:func:`sb3_safe.sweep.run_one`, ``sb3-safe train``) make one per run: ``point`` is the checkpoint
    to continue (None: a new run), :meth:`make_callback` the :class:`~sb3_safe.callbacks.ResumeCallback` to put
    first in the run's callbacks, :meth:`summary` the ``result.json`` fields, :meth:`finish` removes the
    checkpoints of a finished run.

    :param run_dir: the run folder (checkpoints in ``run_dir/resume``)
    :param settings: the run's settings
    :param period: the checkpoints' period: a :class:`CheckpointPeriod`, a string for :func:`parse_period`,
        ``"default"`` (:data:`DEFAULT_PERIOD`) or None (none written)
    :param fresh: start anew, ignoring the checkpoints
    :param point: the checkpoint to continue, when the caller has found it already (``fresh`` is then ignored)
    :param log: called with the messages (refused checkpoints, the resume)
    """

    def __init__(
        self,
        run_dir: str | Path,
        settings: dict[str, Any],
        period: CheckpointPeriod | str | None = "default",
        fresh: bool = False,
        point: ResumePoint | None = None,
        log: Any = None,
    ):
        self.log = log or (lambda message: print(message, flush=True))
        if isinstance(period, str):
            period = parse_period(period)
        self.period: CheckpointPeriod | None = period
        self.run_dir = Path(run_dir)
        self.folder = self.run_dir / RESUME_DIR
        self.settings = as_json(settings)
        self.refused: list[str] = []
        self.point = point
        if point is None and not fresh:
            self.point, self.refused = find_resume_point(self.folder, self.settings, log=self.log)
        if self.point is not None:
            self.log(
                f"{self.run_dir}: resuming from the checkpoint at {self.point.num_timesteps:,} env steps "
                f"({self.point.path.name})"
            )
        self.callback: Any = None

    @property
    def steps(self) -> int:
        """The env steps the run starts at."""
        return 0 if self.point is None else self.point.num_timesteps

    def make_callback(self, seed: int | None = None) -> BaseCallback:
        """The run's :class:`~sb3_safe.callbacks.ResumeCallback` (put it first in the callbacks of ``learn``)."""
        self.callback = ResumeCallback(self.folder, self.settings, self.period, self.point, info={"seed": seed})
        return self.callback

    def how_to_continue(self) -> str:
        """What running the same command again does (for the messages of an interrupted run)."""
        newest = checkpoint_files(self.folder)
        if newest:
            return f"resume it from its checkpoint {newest[0].name}"
        return "redo it (it had no resume checkpoint yet)"

    def summary(self) -> dict[str, Any]:
        """The ``result.json`` fields: ``resumed``, ``resumed_from`` and the refused checkpoints, if any."""
        history = self.callback.history if self.callback is not None else []
        return {**resume_summary(history), **({"resume_refused": self.refused} if self.refused else {})}

    def finish(self) -> None:
        """The run finished: its checkpoints are not needed any more."""
        shutil.rmtree(self.folder, ignore_errors=True)
