"""Resuming ``sb3-safe train`` runs: which ``logs/<algo>/<env>_<N>`` folder the same command continues.

rl-zoo3 gives every run a new numbered folder. ``sb3-safe train`` first looks for an *unfinished* run folder of the
same settings (one that still holds resume checkpoints, :mod:`sb3_safe.common.resume`): the newest such folder
whose checkpoint was made with the settings of this command is continued; folders of other settings are left as
they are, with a note naming what differs. ``--no-resume`` always starts a new folder. ``docs/tools/runs.rst``
("Resuming a run") describes it.

The settings of a run are rl-zoo3's arguments (except those that only change what is printed or where it is
uploaded) and the config entry with the ``-params`` applied; the seed counts as given on the command line, so a
run without ``--seed`` (a random seed) resumes with the seed it drew.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sb3_safe.callbacks.resume import ResumeSession
from sb3_safe.common.resume import (
    DEFAULT_PERIOD,
    CheckpointPeriod,
    as_json,
    checkpoint_settings,
    has_checkpoints,
    setting_differences,
)

#: rl-zoo3 arguments that do not change what a run computes (output, tracking, optimisation-only options)
IGNORED_ARGS = frozenset(
    {
        "seed",
        "verbose",
        "progress",
        "tensorboard_log",
        "track",
        "wandb_project_name",
        "wandb_entity",
        "wandb_tags",
        "wandb_group",
        "uuid",
        "log_folder",
        "command",
        "saved_hyperparams",
    }
)


@dataclass
class ZooResumeOptions:
    """What ``sb3-safe train`` was asked about resuming (its ``--no-resume`` and ``--checkpoint-every`` flags).

    :param resume: continue an unfinished run of the same settings (False: always a new folder)
    :param period: how often resume checkpoints are written (None: none)
    :param seed: the ``--seed`` as given (None: rl-zoo3 draws a random seed)
    """

    resume: bool = True
    period: CheckpointPeriod | None = DEFAULT_PERIOD
    seed: str | None = None


def zoo_settings(args: Any, hyperparams: dict[str, Any], seed_given: str | None) -> dict[str, Any]:
    """The settings that define a ``sb3-safe train`` run (compared with an unfinished run's before it continues)."""
    kept = {key: value for key, value in sorted(vars(args).items()) if key not in IGNORED_ARGS}
    return as_json({"args": kept, "hyperparams": dict(hyperparams), "seed": "random" if seed_given is None else seed_given})


def find_unfinished_run(
    log_path: str, env_name: str, settings: dict[str, Any], period: CheckpointPeriod | None
) -> ResumeSession | None:
    """The newest unfinished run folder ``<log_path>/<env_name>_<N>`` whose checkpoints fit ``settings``, as a
    session that continues it; None when there is none. Folders of other settings get a note naming what differs."""
    pattern = re.compile(rf"{re.escape(env_name)}_(\d+)(_[0-9a-f-]+)?")
    root = Path(log_path)
    names = [path.name for path in root.iterdir() if path.is_dir()] if root.is_dir() else []
    numbered = sorted(((int(m.group(1)), m.group(0)) for m in map(pattern.fullmatch, names) if m), reverse=True)
    for _, name in numbered:
        run_dir = root / name
        if not has_checkpoints(run_dir):
            continue
        recorded = checkpoint_settings(run_dir)
        differences = setting_differences(recorded or {}, settings)
        if differences:
            print(
                f"note: {run_dir} is an unfinished run of other settings ({'; '.join(differences[:4])}"
                f"{'; ...' if len(differences) > 4 else ''}): not continued. Its command.txt is the command that "
                "continues it.",
                flush=True,
            )
            continue
        session = ResumeSession(run_dir, settings, period)
        if session.point is not None:
            return session
    return None
