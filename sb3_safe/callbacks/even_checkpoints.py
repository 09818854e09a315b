"""Evenly spaced checkpoints (20 by default) for checkpoint model selection, with atomic writes.

SB3's ``CheckpointCallback`` triggers every ``save_freq`` calls of ``env.step`` (i.e. every
``save_freq * n_envs`` timesteps), fires in the middle of a rollout and can miss the final update. Here the
boundaries are ``b_k = ceil(k * T / n)`` and the check runs at every rollout start and at training end, so each
checkpoint holds the policy right after the update that crossed ``b_k`` and the last one is the final model.
"""

from __future__ import annotations

import json
import os
import re
import time
import warnings
from typing import Any, Literal

import stable_baselines3
from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback

from sb3_safe.callbacks.curricula import DynamicLimitCurriculum, LimitCurriculumBase, StaticLimitCurriculum
from sb3_safe.common.deprecation import moved_names
from sb3_safe.common.files import atomic_save, atomic_write
from sb3_safe.common.resume import iter_callbacks
from sb3_safe.version import __version__

SIDECAR_FORMAT = 1


def even_boundaries(total: int, n_checkpoints: int) -> list[int]:
    """``b_k = ceil(k * total / n_checkpoints)`` for ``k = 1..n_checkpoints`` (exact integer arithmetic)."""
    if total < 1 or n_checkpoints < 1:
        raise ValueError(f"total ({total}) and n_checkpoints ({n_checkpoints}) must be >= 1")
    return [-(-k * total // n_checkpoints) for k in range(1, n_checkpoints + 1)]


def _find_curricula(callback: BaseCallback | None) -> list[LimitCurriculumBase]:
    """All curriculum callbacks in a (nested) callback tree."""
    return [cb for cb in iter_callbacks(callback) if isinstance(cb, LimitCurriculumBase)]


def method_name(curriculum: LimitCurriculumBase | None) -> str:
    """Default method label of a run: ``baseline`` (no curriculum), ``dynamic``, ``static`` or the class name."""
    if curriculum is None:
        return "baseline"
    if isinstance(curriculum, DynamicLimitCurriculum):
        return "dynamic"
    if isinstance(curriculum, StaticLimitCurriculum):
        return "static"
    return type(curriculum).__name__


class EvenCheckpointCallback(CheckpointCallback):
    """Save ``n_checkpoints`` checkpoints evenly over the run (the paper's 20 checkpoints, §4.3).

    Files in ``save_path`` for checkpoint ``k``: ``{prefix}_{k:02d}_{num_timesteps}_steps.zip``,
    ``{prefix}_{k:02d}_vecnormalize.pkl`` (if the model has a ``VecNormalize``) and the sidecar
    ``{prefix}_{k:02d}.json`` (k, num_timesteps, episodes, curriculum state, wall time, versions, file names).
    The sidecar is written last, so its presence marks a complete checkpoint. If one rollout crosses several
    boundaries (rollout larger than ``T / n``), one checkpoint is saved under the highest crossed index and the
    skipped indices are recorded in its sidecar as ``aliases`` (with a warning).

    Resuming (``learn(..., reset_num_timesteps=False)`` on a loaded model): indices whose sidecar already exists
    in ``save_path`` are kept and not rewritten; boundaries use the ``total_timesteps`` given here. A run that
    starts from 0 steps refuses a ``save_path`` that already holds checkpoints with this ``name_prefix`` (another
    run's, which it would overwrite one by one): it raises ``FileExistsError`` naming the folder.

    Where the files go: ``save_path`` if given; under ``sb3-safe train`` (rl-zoo3) the run's log folder
    (``logs/<algo>/<env>_<n>/``, next to the final model, where ``sb3-safe select`` finds them), under
    ``sb3-safe sweep`` / ``run`` / ``benchmark`` the run folder; otherwise ``./checkpoints``.

    :param total_timesteps: the run's budget ``T``; default: the ``total_timesteps`` of each ``learn`` call
    :param n_checkpoints: number of checkpoints (20 in the paper)
    :param save_path: folder for the files (created if needed); None: see above
    :param name_prefix: file name prefix
    :param unit: ``"timesteps"`` or ``"episodes"`` (boundaries in finished training episodes, needs
        ``total_episodes``; the reference baseline/static cadence)
    :param total_episodes: episode budget for ``unit="episodes"``
    :param save_vecnormalize: save the ``VecNormalize`` statistics with every checkpoint
    :param curriculum: the curriculum whose state goes into the sidecars; default: found among the callbacks
        given to ``learn``
    :param method: label stored in the sidecar for selection tables; default ``baseline``/``dynamic``/``static``
    :param verbose: 0 silent, 1 print every save
    """

    def __init__(
        self,
        total_timesteps: int | None = None,
        n_checkpoints: int = 20,
        save_path: str | None = None,
        name_prefix: str = "model",
        unit: Literal["timesteps", "episodes"] = "timesteps",
        total_episodes: int | None = None,
        save_vecnormalize: bool = True,
        curriculum: LimitCurriculumBase | None = None,
        method: str | None = None,
        verbose: int = 0,
    ) -> None:
        # CheckpointCallback gives the folder creation, the name prefix and the save_vecnormalize flag; its save_freq
        # trigger and its file names (no checkpoint index k) are not used: see the module docstring
        super().__init__(
            save_freq=1,
            save_path=save_path,  # type: ignore[arg-type]  # None until a runner or _init_callback sets it
            name_prefix=name_prefix,
            save_replay_buffer=False,
            save_vecnormalize=save_vecnormalize,
            verbose=verbose,
        )
        if n_checkpoints < 1:
            raise ValueError(f"n_checkpoints must be >= 1, got {n_checkpoints}")
        if unit not in ("timesteps", "episodes"):
            raise ValueError(f"unit must be 'timesteps' or 'episodes', got {unit!r}")
        if unit == "episodes" and (total_episodes is None or total_episodes < 1):
            raise ValueError("unit='episodes' needs total_episodes >= 1")
        if total_timesteps is not None and total_timesteps < 1:
            raise ValueError(f"total_timesteps must be >= 1, got {total_timesteps}")
        self._total_timesteps_arg = total_timesteps
        self.total_timesteps = total_timesteps
        self.n_checkpoints = int(n_checkpoints)
        self.unit = unit
        self.total_episodes = total_episodes
        self.curriculum = curriculum
        self.method = method
        self.boundaries: list[int] = []
        #: checkpoint index -> num_timesteps at which it was saved (aliases included)
        self.saved: dict[int, int] = {}
        #: index of the saved file -> skipped indices it stands for
        self.aliases: dict[int, list[int]] = {}
        self.n_episodes = 0
        self._start_time = 0.0
        self._restored: dict[str, Any] | None = None
        self._warned_aliases = False

    # -- paths (same scheme as CheckpointCallback._checkpoint_path, with the index k) -------------------------------
    def checkpoint_path(self, k: int, kind: Literal["model", "vecnormalize", "sidecar"], num_timesteps: int = 0) -> str:
        """Path of a file of checkpoint ``k``."""
        stem = f"{self.name_prefix}_{k:02d}"
        name = {
            "model": f"{stem}_{num_timesteps}_steps.zip",
            "vecnormalize": f"{stem}_vecnormalize.pkl",
            "sidecar": f"{stem}.json",
        }[kind]
        return os.path.join(self.save_path, name)

    #: the folder used when no ``save_path`` was given and no runner (zoo, sweep) set one
    default_save_path = "checkpoints"

    # -- SB3 hooks -------------------------------------------------------------------------------------------------
    def _init_callback(self) -> None:
        if self.save_path is None:
            self.save_path = self.default_save_path
        super()._init_callback()

    def _refuse_other_runs_checkpoints(self) -> None:
        """A run starting from 0 steps must not overwrite the checkpoints of another run in ``save_path``."""
        assert self.save_path is not None
        pattern = re.compile(rf"{re.escape(self.name_prefix)}_(\d{{2,}})\.json")
        names = os.listdir(self.save_path) if os.path.isdir(self.save_path) else []
        existing = sorted(int(m.group(1)) for m in map(pattern.fullmatch, names) if m is not None)
        if existing:
            raise FileExistsError(
                f"EvenCheckpointCallback: {os.path.abspath(self.save_path)} already holds checkpoints of another run "
                f"({self.name_prefix}_{existing[0]:02d}.json, ...), which this new run would overwrite. Pass another "
                "save_path (under sb3-safe train, sweep and run each run gets its own folder), or delete them; to "
                "continue that run, load its model and call learn(..., reset_num_timesteps=False)."
            )

    def _on_training_start(self) -> None:
        if self.unit == "timesteps":
            if self._total_timesteps_arg is None:
                # learn()'s total_timesteps (with reset_num_timesteps=False it already includes the earlier steps)
                value = self.locals.get("total_timesteps")
                if value is None:
                    raise ValueError("EvenCheckpointCallback: pass total_timesteps (learn() did not expose it)")
                self.total_timesteps = int(value)
            assert self.total_timesteps is not None
            self.boundaries = even_boundaries(self.total_timesteps, self.n_checkpoints)
        else:
            assert self.total_episodes is not None
            self.boundaries = even_boundaries(self.total_episodes, self.n_checkpoints)
        if self.curriculum is None:
            curricula = _find_curricula(self.locals.get("callback"))
            if len(curricula) > 1:
                raise ValueError("several curriculum callbacks found; pass the one to record as `curriculum=`")
            self.curriculum = curricula[0] if curricula else None
        self._start_time = time.time()
        self.saved, self.aliases = {}, {}
        if self._restored is not None:
            self._apply_restored(self._restored)
            self._restored = None
        elif self.model.num_timesteps > 0:
            self._load_existing()
        else:
            self._refuse_other_runs_checkpoints()

    # -- state (resume checkpoints, sb3_safe.callbacks.ResumeCallback) ----------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        """The checkpoints saved so far and the episode count."""
        return {
            "saved": {str(k): v for k, v in self.saved.items()},
            "aliases": {str(k): v for k, v in self.aliases.items()},
            "n_episodes": self.n_episodes,
            "wall_time_before": time.time() - self._start_time if self._start_time else 0.0,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state_dict` (before training starts); applied at training start."""
        self._restored = state

    def _apply_restored(self, state: dict[str, Any]) -> None:
        """Continue from a resume checkpoint: its saved checkpoints count as saved, and the files of the later ones
        (written by the run that was killed after the resume checkpoint) are deleted, so that no checkpoint of the
        abandoned continuation stays beside the ones this run writes."""
        assert self.save_path is not None
        self.saved = {int(k): int(v) for k, v in state["saved"].items()}
        self.aliases = {int(k): list(v) for k, v in state["aliases"].items()}
        self.n_episodes = int(state["n_episodes"])
        self._start_time -= float(state.get("wall_time_before", 0.0))
        pattern = re.compile(rf"{re.escape(self.name_prefix)}_(\d{{2,}})(_\d+_steps\.zip|_vecnormalize\.pkl|\.json)")
        for name in os.listdir(self.save_path) if os.path.isdir(self.save_path) else []:
            match = pattern.fullmatch(name)
            if match is not None and int(match.group(1)) not in self.saved:
                os.remove(os.path.join(self.save_path, name))

    def _load_existing(self) -> None:
        """On resume, keep the checkpoints already in ``save_path`` and the episode counter of the latest one."""
        latest: dict[str, Any] | None = None
        for k in range(1, self.n_checkpoints + 1):
            path = self.checkpoint_path(k, "sidecar")
            if not os.path.exists(path):
                continue
            with open(path) as file_handler:
                sidecar = json.load(file_handler)
            self.saved[k] = int(sidecar["num_timesteps"])
            for alias in sidecar.get("aliases", []):
                self.saved[int(alias)] = int(sidecar["num_timesteps"])
            latest = sidecar
        if latest is not None:
            self.n_episodes = int(latest.get("episodes", 0))

    def _on_step(self) -> bool:
        self.n_episodes += int(self.locals["dones"].sum())
        return True

    def _on_rollout_start(self) -> None:
        self._maybe_save()

    def _on_training_end(self) -> None:
        self._maybe_save()

    # -- saving ----------------------------------------------------------------------------------------------------
    def _progress(self) -> int:
        return int(self.model.num_timesteps) if self.unit == "timesteps" else self.n_episodes

    def _maybe_save(self) -> None:
        progress = self._progress()
        crossed = [k for k, boundary in enumerate(self.boundaries, start=1) if k not in self.saved and progress >= boundary]
        if not crossed:
            return
        k_save = max(crossed)
        skipped = [k for k in crossed if k != k_save]
        if skipped and not self._warned_aliases:  # once per run: every later rollout would say the same
            self._warned_aliases = True
            warnings.warn(
                f"checkpoint boundaries {[*skipped, k_save]} were crossed by one rollout (a rollout is larger than 1/"
                f"{self.n_checkpoints} of the run): such checkpoints are saved once, under the highest index, the others "
                f"recorded as its aliases in the sidecar (here checkpoint {k_save}, aliases {skipped}). This warning is "
                "not repeated for the later checkpoints of this run; for one file per checkpoint use fewer "
                "checkpoints or a smaller rollout."
            )
        self._save(k_save, skipped)

    def _save(self, k: int, aliases: list[int]) -> None:
        num_timesteps = int(self.model.num_timesteps)
        model_path = self.checkpoint_path(k, "model", num_timesteps)
        atomic_write(model_path, self.model.save)
        vec_normalize = self.model.get_vec_normalize_env()
        vecnormalize_path = None
        if self.save_vecnormalize and vec_normalize is not None:
            vecnormalize_path = self.checkpoint_path(k, "vecnormalize")
            atomic_save(vecnormalize_path, vec_normalize.save)
        sidecar = self._sidecar(k, aliases, num_timesteps, model_path, vecnormalize_path)
        payload = json.dumps(sidecar, indent=2, sort_keys=True).encode()
        atomic_write(self.checkpoint_path(k, "sidecar"), lambda fh: fh.write(payload))
        for index in (k, *aliases):
            self.saved[index] = num_timesteps
        if aliases:
            self.aliases[k] = list(aliases)
        if self.verbose >= 1:
            print(f"Saving checkpoint {k}/{self.n_checkpoints} to {model_path}")

    def _sidecar(
        self, k: int, aliases: list[int], num_timesteps: int, model_path: str, vecnormalize_path: str | None
    ) -> dict[str, Any]:
        algo = type(self.model)
        return {
            "format": SIDECAR_FORMAT,
            "k": k,
            "aliases": aliases,
            "n_checkpoints": self.n_checkpoints,
            "unit": self.unit,
            "boundary": self.boundaries[k - 1],
            "total_timesteps": self.total_timesteps,
            "total_episodes": self.total_episodes,
            "num_timesteps": num_timesteps,
            "episodes": self.n_episodes,
            "model": os.path.basename(model_path),
            "vecnormalize": os.path.basename(vecnormalize_path) if vecnormalize_path else None,
            "algo": f"{algo.__module__}:{algo.__qualname__}",
            "env_id": self._env_id(),
            "marathon_env": self._marathon_env(),
            "method": self.method if self.method is not None else method_name(self.curriculum),
            "curriculum": self.curriculum.state_dict() if self.curriculum is not None else None,
            "wall_time": time.time() - self._start_time,
            "timestamp": time.time(),
            "sb3_version": stable_baselines3.__version__,
            "sb3_safe_version": __version__,
        }

    def _marathon_env(self) -> dict[str, Any] | None:
        """The ``make_marathon_env`` options of the first training env (e.g. ``time_feature``), if it has them."""
        try:
            return self.training_env.env_method("get_marathon_kwargs", indices=[0])[0]
        except AttributeError:
            return None

    def _env_id(self) -> str | None:
        """Gymnasium id of the first training env (the base id when built by ``make_marathon_env``), if known."""
        try:
            spec = self.training_env.get_attr("spec", indices=[0])[0]
        except (AttributeError, IndexError):
            return None
        return getattr(spec, "id", None)


def load_sidecars(run_dir: str) -> list[dict[str, Any]]:
    """All checkpoint sidecars of a run folder, sorted by ``k``, each with absolute ``model_path``/``vecnormalize_path``.

    Only sidecars whose model file exists are returned (a sidecar is written after its model, so this skips
    nothing for runs written by :class:`EvenCheckpointCallback`).
    """
    if not os.path.isdir(run_dir):
        raise FileNotFoundError(f"run directory not found: {run_dir}")
    sidecars = []
    for name in sorted(os.listdir(run_dir)):
        if not name.endswith(".json") or name.startswith("."):
            continue
        path = os.path.join(run_dir, name)
        try:
            with open(path) as file_handler:
                data = json.load(file_handler)
        except (OSError, json.JSONDecodeError):
            continue
        if not isinstance(data, dict) or "k" not in data or "model" not in data or "num_timesteps" not in data:
            continue
        data["model_path"] = os.path.join(run_dir, data["model"])
        data["vecnormalize_path"] = os.path.join(run_dir, data["vecnormalize"]) if data.get("vecnormalize") else None
        data["sidecar_path"] = path
        if os.path.exists(data["model_path"]):
            sidecars.append(data)
    return sorted(sidecars, key=lambda d: int(d["k"]))


def latest_checkpoint(run_dir: str) -> dict[str, Any] | None:
    """Sidecar (see :func:`load_sidecars`) of the checkpoint with the highest index, or None if there is none.

    Resume recipe: ``model = Algo.load(sc["model_path"], env=env)`` (load ``sc["vecnormalize_path"]`` into the env
    first), ``curriculum.load_state_dict(sc["curriculum"])``, then
    ``model.learn(T, callback=[curriculum, checkpoints], reset_num_timesteps=False)``.
    """
    sidecars = load_sidecars(run_dir)
    return sidecars[-1] if sidecars else None


#: deprecated since 0.2.0: the lookup of algorithm classes by name is :mod:`sb3_safe.config.algos`
__getattr__ = moved_names(__name__, {"load_algorithm_class": "sb3_safe.config.algos"})
