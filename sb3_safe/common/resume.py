"""Resume checkpoints: a killed run continues from its last checkpoint when the same command runs again.

``docs/tools/runs.rst`` ("Resuming a run") is the user's side of this module; the writer is
:class:`sb3_safe.callbacks.ResumeCallback`, the runners (``sb3-safe train``, ``sweep``, ``benchmark``) call
:func:`find_resume_point` before they build a run and :meth:`ResumePoint.load_model` instead of a new model.

A checkpoint is one zip file ``<run folder>/resume/step_<num_timesteps>.zip``, written atomically at the start of
a rollout (when the algorithm holds no half-collected data) every :class:`CheckpointPeriod`:

- ``meta.json``: the format, the run's settings (a run resumes only with equal settings), the env steps and
  iterations, the training seconds so far, the resume history, the number of lines of each log file
  (``progress.csv``, ``episodes.csv``, the Monitor files) and the versions that wrote it;
- ``model.zip``: ``model.save()``: parameters, the optimizers (the policy's and the penalty state's: λ, χ, the
  PID terms), the counters (``num_timesteps``, ``_n_updates``, ``_episode_num``), the schedules' progress,
  ``_last_obs``, ``_last_episode_starts`` and the episode-info and episode-cost buffers;
- ``state.pkl``: what ``save`` leaves out: the RNG states (python, numpy, torch, the action space), the env state
  (:mod:`sb3_safe.common.env_state`), the running episode costs, every callback's ``state_dict()`` and call
  count, the logger's values not yet written, and an off-policy algorithm's replay buffer.

A checkpoint whose zip is truncated or fails its CRCs, whose format is unknown or whose log files lost rows is
refused with a message (and renamed ``*.refused``); one of other settings is refused too (and kept). The one
before is tried next; the last :data:`KEEP` checkpoints are kept.
"""

from __future__ import annotations

import io
import json
import os
import pickle
import random
import re
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback, CallbackList, EventCallback

from sb3_safe.common.env_state import EnvState, restore_vec_wrappers
from sb3_safe.common.files import atomic_write, count_lines, truncate_lines

#: the folder of a run's resume checkpoints
RESUME_DIR = "resume"
#: the version of the checkpoint layout (a reader refuses another one)
FORMAT = 1
#: checkpoints kept per run (the newest, and the one before in case the newest is damaged)
KEEP = 2
_NAME = re.compile(r"step_(\d+)\.zip")


@dataclass(frozen=True)
class CheckpointPeriod:
    """How often a resume checkpoint is written: every ``seconds`` of training, or every ``steps`` env steps.

    The default, 10 minutes, bounds the work a killed run loses to minutes, while a checkpoint (about half a second
    on the P2BPO paper profile of SafePointGoal1-v0, 10 envs) costs under 0.1 % of the training time
    (``benchmarks/README.md``, "Resume checkpoints").
    """

    seconds: float | None = 600.0
    steps: int | None = None

    def due(self, seconds_since: float, steps_since: int) -> bool:
        """Whether a checkpoint is due, ``seconds_since`` / ``steps_since`` after the last one (or the start)."""
        if self.steps is not None:
            return steps_since >= self.steps
        return self.seconds is not None and seconds_since >= self.seconds

    def __str__(self) -> str:
        if self.steps is not None:
            return f"every {self.steps:,} env steps"
        return f"every {self.seconds:g} s of training"


DEFAULT_PERIOD = CheckpointPeriod()
_UNITS = {"s": 1.0, "sec": 1.0, "m": 60.0, "min": 60.0, "h": 3600.0}
_PERIOD = re.compile(r"^\s*(\d+(?:\.\d*)?)\s*(s|sec|m|min|h|steps?)?\s*$")


def parse_period(text: str) -> CheckpointPeriod | None:
    """A period from the command line: ``10min``, ``30s``, ``1h``, ``50000`` or ``50000steps`` (env steps);
    ``default`` is :data:`DEFAULT_PERIOD`; ``off`` (or ``0``) writes no checkpoints (None).

    :raises ValueError: for anything else, saying what is accepted
    """
    if text.strip().lower() == "default":
        return DEFAULT_PERIOD
    if text.strip().lower() in ("off", "0", "never", "none"):
        return None
    match = _PERIOD.match(text.lower())
    if match is None or float(match.group(1)) <= 0:
        raise ValueError(
            f"checkpoint period {text!r}: give a time (10min, 600s, 1h), a number of env steps (50000 or 50000steps), or off."
        )
    value, unit = float(match.group(1)), match.group(2)
    if unit is None or unit.startswith("step"):
        if value != int(value):
            raise ValueError(f"checkpoint period {text!r}: a number of env steps must be a whole number.")
        return CheckpointPeriod(seconds=None, steps=int(value))
    return CheckpointPeriod(seconds=value * _UNITS[unit], steps=None)


# ------------------------------------------------------------------------------------------------------------------
# Settings: a run resumes only with the settings it was made with
# ------------------------------------------------------------------------------------------------------------------
def as_json(value: Any) -> Any:
    """``value`` as JSON would give it back (tuples become lists, objects their ``str``): the form compared."""
    return json.loads(json.dumps(value, default=str))


def setting_differences(recorded: dict[str, Any], wanted: dict[str, Any]) -> list[str]:
    """One line per setting that differs between two settings dicts (``"n_timesteps: 2000 there, 3000 now"``);
    a dict value (the hyperparameters) is compared key by key and named by its inner keys."""
    recorded, wanted = as_json(recorded), as_json(wanted)
    lines = []
    for key in sorted(set(recorded) | set(wanted), key=str):
        before, now = recorded.get(key, "(not set)"), wanted.get(key, "(not set)")
        if isinstance(before, dict) and isinstance(now, dict):
            for name in sorted(set(before) | set(now), key=str):
                if before.get(name) != now.get(name):
                    lines.append(f"{name}: {before.get(name, '(not set)')!r} there, {now.get(name, '(not set)')!r} now")
        elif before != now:
            lines.append(f"{key}: {before!r} there, {now!r} now")
    return lines


# ------------------------------------------------------------------------------------------------------------------
# State that model.save() leaves out
# ------------------------------------------------------------------------------------------------------------------
#: model attributes that ``save`` excludes but a resumed rollout needs (the running episode costs)
RUNNING_ATTRIBUTES = ("_ep_cost_running",)


def rng_state(model: Any) -> dict[str, Any]:
    """The random streams a run draws from: python, numpy, torch, and the model's action space."""
    space_rng = getattr(model.action_space, "_np_random", None)
    return {
        "python": random.getstate(),
        "numpy": np.random.get_state(),
        "torch": th.get_rng_state(),
        "action_space": None if space_rng is None else space_rng.bit_generator.state,
    }


def set_rng_state(model: Any, state: dict[str, Any]) -> None:
    """Restore :func:`rng_state`."""
    random.setstate(state["python"])
    np.random.set_state(state["numpy"])
    th.set_rng_state(state["torch"])
    if state.get("action_space") is not None:
        model.action_space.np_random.bit_generator.state = state["action_space"]


def iter_callbacks(callback: BaseCallback | None) -> list[BaseCallback]:
    """Every callback of a (nested) callback tree, depth first, in a fixed order."""
    if callback is None:
        return []
    found = [callback]
    if isinstance(callback, CallbackList):
        for child in callback.callbacks:
            found += iter_callbacks(child)
    if isinstance(callback, EventCallback):
        found += iter_callbacks(callback.callback)
        found += iter_callbacks(getattr(callback, "callback_on_new_best", None))
    return found


def callbacks_state(callbacks: list[BaseCallback]) -> list[dict[str, Any]]:
    """Each callback's class, call count and ``state_dict()`` (callbacks without one: their call count)."""
    states = []
    for cb in callbacks:
        state_dict = getattr(cb, "state_dict", None)
        states.append(
            {"class": type(cb).__qualname__, "n_calls": cb.n_calls, "state": state_dict() if callable(state_dict) else None}
        )
    return states


def restore_callbacks(callbacks: list[BaseCallback], states: list[dict[str, Any]]) -> None:
    """Restore :func:`callbacks_state` into the same callbacks (``load_state_dict`` before their training start).

    :raises ValueError: when the callbacks are not the ones the checkpoint was written with
    """
    names = [type(cb).__qualname__ for cb in callbacks]
    if names != [s["class"] for s in states]:
        raise ValueError(f"the run's callbacks {names} differ from the checkpoint's {[s['class'] for s in states]}.")
    for cb, saved in zip(callbacks, states, strict=True):
        cb.n_calls = int(saved["n_calls"])
        if saved["state"] is not None:
            cb.load_state_dict(saved["state"])  # type: ignore[attr-defined]


def logger_state(logger: Any) -> dict[str, Any]:
    """The values recorded but not yet written (SB3 writes the ``train/`` values of an update with the next
    iteration's row)."""
    return {
        "name_to_value": dict(logger.name_to_value),
        "name_to_count": dict(logger.name_to_count),
        "name_to_excluded": dict(logger.name_to_excluded),
    }


def restore_logger(logger: Any, state: dict[str, Any]) -> None:
    """Restore :func:`logger_state`."""
    for name in ("name_to_value", "name_to_count", "name_to_excluded"):
        getattr(logger, name).update(state[name])


# ------------------------------------------------------------------------------------------------------------------
# Writing and reading checkpoint files
# ------------------------------------------------------------------------------------------------------------------
def checkpoint_files(folder: str | Path) -> list[Path]:
    """The checkpoint files of a resume folder, newest (most env steps) first."""
    folder = Path(folder)
    if not folder.is_dir():
        return []
    found = [(int(m.group(1)), folder / m.group(0)) for m in map(_NAME.fullmatch, os.listdir(folder)) if m]
    return [path for _, path in sorted(found, reverse=True)]


def write_checkpoint(
    folder: str | Path, meta: dict[str, Any], model_bytes: bytes, state: dict[str, Any], keep: int = KEEP
) -> Path:
    """Write one checkpoint file atomically, then delete all but the newest ``keep``; return its path."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"step_{int(meta['num_timesteps']):012d}.zip"
    payload = {"meta.json": json.dumps(meta, indent=1, default=str).encode(), "model.zip": model_bytes}
    payload["state.pkl"] = pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL)

    def write(handle: Any) -> None:
        with zipfile.ZipFile(handle, "w", zipfile.ZIP_STORED) as archive:
            for name, data in payload.items():
                archive.writestr(name, data)

    atomic_write(str(path), write)
    for old in checkpoint_files(folder)[keep:]:
        old.unlink(missing_ok=True)
    return path


class CheckpointRefused(ValueError):
    """A checkpoint that cannot be resumed from; the message says why."""


@dataclass
class ResumePoint:
    """A validated checkpoint: where a run continues."""

    path: Path
    meta: dict[str, Any]
    model_bytes: bytes
    state: dict[str, Any]

    @property
    def num_timesteps(self) -> int:
        """The env steps done at the checkpoint."""
        return int(self.meta["num_timesteps"])

    @property
    def run_dir(self) -> Path:
        """The run folder (the resume folder's parent)."""
        return self.path.parent.parent

    @property
    def env_state(self) -> EnvState:
        """The training env's state at the checkpoint."""
        return self.state["env"]

    def truncate_logs(self) -> None:
        """Cut the run's log files back to the lines they held at the checkpoint (call before they are opened)."""
        for name, lines in self.meta["files"].items():
            truncate_lines(str(self.run_dir / name), int(lines))

    def load_model(self, algo_class: type[BaseAlgorithm], env: Any, **kwargs: Any) -> BaseAlgorithm:
        """The model of the checkpoint on ``env`` (``algo_class.load``).

        When the checkpoint's envs could not be saved, the model forgets its last observation, so that ``learn``
        resets the envs (seeded from the seed and the step count: a resumed run is reproducible).
        """
        saved = self.env_state.envs is not None
        device = self.meta.get("device", "auto")
        # force_reset=False keeps the last observation: the restored envs continue from it
        model = algo_class.load(io.BytesIO(self.model_bytes), env=env, device=device, force_reset=not saved, **kwargs)
        restore_vec_wrappers(env, self.env_state)  # VecNormalize's statistics, before learn() may reset the envs
        if not saved:
            seed = self.meta.get("seed")
            env.seed((0 if seed is None else int(seed)) * 1_000_003 + self.num_timesteps)
        return model


def read_checkpoint(path: str | Path, settings: dict[str, Any]) -> ResumePoint:
    """Read and check one checkpoint file.

    :raises CheckpointRefused: a truncated or damaged file, another format, other settings (the message names
        them), or log files with fewer lines than the checkpoint counted
    """
    path = Path(path)
    try:
        with zipfile.ZipFile(path) as archive:
            damaged = archive.testzip()
            if damaged is not None:
                raise CheckpointRefused(f"its part {damaged} fails its CRC check: the file is damaged")
            meta = json.loads(archive.read("meta.json"))
            model_bytes = archive.read("model.zip")
            state_bytes = archive.read("state.pkl")
    except (zipfile.BadZipFile, KeyError, EOFError, OSError, json.JSONDecodeError) as error:
        size = path.stat().st_size if path.exists() else 0
        raise CheckpointRefused(
            f"it is not a complete checkpoint ({type(error).__name__}: {error}; {size} bytes): the file is truncated "
            "or damaged"
        ) from None
    if meta.get("format") != FORMAT:
        raise CheckpointRefused(f"it has checkpoint format {meta.get('format')!r}, this version reads {FORMAT}")
    differences = setting_differences(meta.get("settings", {}), settings)
    if differences:
        raise CheckpointRefused("it was made with other settings: " + "; ".join(differences))
    run_dir = path.parent.parent
    for name, lines in meta.get("files", {}).items():
        file = run_dir / name
        held = count_lines(str(file)) if file.is_file() else 0
        if held < int(lines):
            raise CheckpointRefused(
                f"{name} holds {held} lines, fewer than the {lines} it had at the checkpoint: rows were lost, so the "
                "run cannot continue it without a gap"
            )
    try:
        state = pickle.loads(state_bytes)
    except Exception as error:  # a damaged pickle raises anything
        raise CheckpointRefused(f"its state cannot be read ({type(error).__name__}: {error})") from None
    return ResumePoint(path, meta, model_bytes, state)


def find_resume_point(folder: str | Path, settings: dict[str, Any], log: Any = print) -> tuple[ResumePoint | None, list[str]]:
    """The newest checkpoint of ``folder`` that can be resumed from, and a message for each one refused.

    A damaged checkpoint is renamed ``*.refused`` (it is never tried again, and the next checkpoints keep their
    order); one of other settings is left as it is.

    :param folder: the run's resume folder
    :param settings: the run's settings now (compared with the checkpoint's)
    :param log: called with each message (``print`` by default)
    """
    refusals = []
    for stray in Path(folder).glob(".step_*.tmp") if Path(folder).is_dir() else []:
        stray.unlink(missing_ok=True)  # a write cut short (the machine stopped): never a checkpoint
    for path in checkpoint_files(folder):
        try:
            point = read_checkpoint(path, settings)
        except CheckpointRefused as error:
            message = f"resume checkpoint {path} refused: {error}."
            if "other settings" not in str(error):
                path.rename(path.with_name(path.name + ".refused"))
                message += f" Renamed to {path.name}.refused."
            log(message)
            refusals.append(message)
            continue
        return point, refusals
    return None, refusals


def has_checkpoints(run_dir: str | Path) -> bool:
    """Whether a run folder holds resume checkpoints (an unfinished run that can continue)."""
    return bool(checkpoint_files(Path(run_dir) / RESUME_DIR))


def checkpoint_settings(run_dir: str | Path) -> dict[str, Any] | None:
    """The settings recorded in the newest readable checkpoint of a run folder (None without one)."""
    for path in checkpoint_files(Path(run_dir) / RESUME_DIR):
        try:
            with zipfile.ZipFile(path) as archive:
                return json.loads(archive.read("meta.json")).get("settings", {})
        except (zipfile.BadZipFile, KeyError, OSError, json.JSONDecodeError):
            continue
    return None


def resume_summary(history: list[dict[str, Any]]) -> dict[str, Any]:
    """The ``result.json`` fields of a run's resume history: ``resumed`` (how many times) and ``resumed_from``
    (the env steps of each checkpoint resumed from)."""
    return {"resumed": len(history), "resumed_from": [int(h["from_step"]) for h in history]}
