"""Checkpoints of the sb3-safe algorithms: which class saved a zip, and clear errors for the wrong one.

A saved model records the class that saved it in its ``policy_kwargs`` under :data:`CHECKPOINT_KEY`. The safe
algorithms remove the key before they build their policy; any other class that loads the zip (SB3's ``PPO``,
say) passes it on to :class:`~sb3_safe.common.policies.CostActorCriticPolicy`, which refuses with a message that
names the class to use instead of SB3's "Key ... is an invalid object name".
"""

from __future__ import annotations

import io
import os
import pathlib
import zipfile
from typing import Any

from stable_baselines3.common.save_util import json_to_data

#: the ``policy_kwargs`` entry of a saved model that names the sb3-safe class that saved it
CHECKPOINT_KEY = "sb3_safe_checkpoint_of"


def foreign_load_message(saved_by: str) -> str:
    """The error for a class that is not ``saved_by`` (nor a subclass of it) loading its checkpoint."""
    return (
        f"This checkpoint was saved by sb3-safe's {saved_by}: load it with sb3_safe.{saved_by}.load(path, env=...). "
        f"Another class (SB3's PPO, for example) cannot restore its cost critic's training state and its penalty "
        f"state; to use only the trained policy, load it with {saved_by}.load and take model.policy."
    )


def read_checkpoint_data(path: str | pathlib.Path | io.BufferedIOBase, loader: str) -> dict[str, Any]:
    """The ``data`` entry of a saved model (class parameters), with errors that say what is wrong with the file.

    :param path: the zip (a path, with or without ``.zip``, or an open binary file, rewound afterwards)
    :param loader: the class that is loading it, named in the messages
    """
    where = path
    if isinstance(path, (str, pathlib.Path)):
        path = pathlib.Path(path)
        if not path.exists() and path.with_suffix(".zip").exists():
            path = path.with_suffix(".zip")
        if not path.is_file():
            raise FileNotFoundError(f"{loader}.load: there is no checkpoint {where!s} (nor {where!s}.zip).")
        if path.stat().st_size == 0:
            raise ValueError(f"{loader}.load: {path} is empty (0 bytes): the save was interrupted; pick another checkpoint.")
    start = path.tell() if hasattr(path, "tell") else None
    try:
        with zipfile.ZipFile(path) as archive:  # type: ignore[arg-type]
            names = archive.namelist()
            if "data" not in names:
                raise ValueError(
                    f"{loader}.load: {where!s} is not a complete saved model: it has no 'data' entry (it has "
                    f"{sorted(names)[:4]}{' ...' if len(names) > 4 else ''}). Either the file is truncated (an interrupted "
                    "save or copy; its last readable part is then an inner file) or it is another kind of zip. Give "
                    "the .zip that model.save() wrote, or pick another checkpoint."
                )
            text = archive.read("data").decode()
    except zipfile.BadZipFile as error:
        size = os.path.getsize(path) if isinstance(path, pathlib.Path) else None
        raise ValueError(
            f"{loader}.load: {where!s} is not a readable zip ({error}"
            + (f"; {size} bytes" if size is not None else "")
            + "): the file is truncated (an interrupted save or copy) or not a saved model. Pick another checkpoint."
        ) from None
    finally:
        if start is not None:
            path.seek(start)  # type: ignore[union-attr]
    try:
        return json_to_data(text)
    except Exception as error:  # a damaged data entry
        raise ValueError(f"{loader}.load: the class parameters of {where!s} cannot be read ({error}).") from None


def check_loadable(data: dict[str, Any], cls: type, path: Any) -> None:
    """Refuse a checkpoint that ``cls`` did not save (nor one of its base classes), naming both classes."""
    saved_by = (data.get("policy_kwargs") or {}).get(CHECKPOINT_KEY)
    if saved_by is None:
        policy_class = data.get("policy_class")
        policy = getattr(policy_class, "__name__", str(policy_class))
        if isinstance(policy_class, type) and "CostActorCriticPolicy" in {k.__name__ for k in policy_class.__mro__}:
            raise ValueError(
                f"{cls.__name__}.load: {path!s} was saved by an earlier version of sb3-safe (before checkpoints recorded "
                "the class that saved them and named the penalty state 'penalty_state'): this version cannot restore "
                "it. Load it with the version that saved it, or train a new model."
            )
        raise ValueError(
            f"{cls.__name__}.load: {path!s} is not a checkpoint of an sb3-safe algorithm (its policy is {policy}, "
            f"without a cost critic: probably SB3's PPO or another library's algorithm). Load it with the class that "
            f"saved it, e.g. stable_baselines3.PPO.load; to train {cls.__name__} from it, start a new {cls.__name__}."
        )
    if saved_by not in {klass.__name__ for klass in cls.__mro__}:
        raise ValueError(
            f"{cls.__name__}.load: {path!s} is a checkpoint of {saved_by}, not of {cls.__name__}: its penalty state "
            f"and settings belong to {saved_by}. Load it with sb3_safe.{saved_by}.load(path, env=...)."
        )


def check_spaces(data: dict[str, Any], env: Any, cls: type, path: Any) -> None:
    """The env given to ``load`` must have the observation and action spaces the model was trained with."""
    for kind in ("observation_space", "action_space"):
        saved, given = data.get(kind), getattr(env, kind, None)
        if saved is not None and given is not None and saved != given:
            raise ValueError(
                f"{cls.__name__}.load: the env's {kind.replace('_', ' ')} {given} differs from the one the checkpoint "
                f"{path!s} was trained with, {saved}. Pass an env like the training env (the same id and wrappers), or "
                "load without env and set one with model.set_env() that has the same spaces."
            )
