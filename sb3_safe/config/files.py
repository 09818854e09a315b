"""The zoo's YAML files: the packaged ``zoo_configs/<algo>.yml``, reading a config file or a grid, one env's entry."""

from __future__ import annotations

import difflib
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from sb3_safe.config.errors import ConfigError


#: the packaged config sets: ``default`` (``zoo_configs/<algo>.yml``: the tuned entries of the paper tasks, the
#: toy, OmniSafe's settings on the other ids) and ``paper`` (``zoo_configs/paper/<algo>.yml``: the P2BPO paper's
#: appendix profile on its tasks); ``docs/tools/runs.rst``, "Config sets"
CONFIG_SETS: tuple[str, ...] = ("default", "paper")


def config_dir(config_set: str = "default") -> Path:
    """The folder of the packaged ``<algo>.yml`` configs of ``config_set`` (``sb3_safe/zoo_configs`` for the
    default set, its ``paper/`` subfolder for the paper set; the repository's top-level ``zoo_configs`` links to
    ``sb3_safe/zoo_configs``).

    :raises ValueError: for a name that is not one of :data:`CONFIG_SETS`
    """
    if config_set not in CONFIG_SETS:
        close = difflib.get_close_matches(str(config_set), CONFIG_SETS, n=1)
        hint = f" Did you mean {close[0]!r}?" if close else ""
        raise ValueError(f"unknown config set {config_set!r}.{hint} The packaged sets are: {', '.join(CONFIG_SETS)}.")
    base = Path(str(resources.files("sb3_safe") / "zoo_configs"))
    return base if config_set == "default" else base / config_set


def config_path(algo: str, other_file_hint: str = "-conf FILE.yml", config_set: str = "default") -> Path:
    """The packaged config of ``algo`` in ``config_set``; raises FileNotFoundError naming the file when it is missing.

    :param other_file_hint: how the user passes their own file (``-conf FILE.yml``, ``the grid key conf_file``)
    """
    path = config_dir(config_set) / f"{algo}.yml"
    if not path.is_file():
        raise FileNotFoundError(
            f"no packaged config for algorithm {algo!r} in the {config_set!r} config set (looked for {path}); "
            f"pass your own with {other_file_hint}."
        )
    return path


def read_yaml_mapping(path: str | Path, kind: str, expected: str) -> dict[str, Any]:
    """Read a YAML file whose top level must be a mapping; errors name the file and say what was expected.

    :param kind: what the file is, for the messages ("config file", "grid file")
    :param expected: what the top level should hold, e.g. "map env ids to hyperparameter dicts"
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{kind} {path} does not exist.")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as error:
        raise ConfigError(f"{path} is not valid YAML: {error}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path} must {expected}, got a {type(data).__name__}.")
    return data


def load_config_file(path: str | Path) -> dict[str, Any]:
    """Read a YAML config (top-level keys: env ids, optionally ``default``)."""
    return read_yaml_mapping(path, "config file", "map env ids to hyperparameter dicts")


def load_hyperparams(
    algo: str,
    env_id: str,
    conf_file: str | Path | None = None,
    other_file_hint: str = "-conf FILE.yml",
    config_set: str = "default",
) -> tuple[dict[str, Any], Path]:
    """The config entry of ``env_id`` for ``algo`` (a copy), from ``conf_file`` or the packaged ``<algo>.yml`` of
    ``config_set``.

    Falls back to a ``default`` entry as the zoo does; without one, the error lists the ids the file has.

    :param other_file_hint: how the caller's user passes another config file, for the error messages
        (``-conf FILE.yml`` on the command line, ``the grid key conf_file`` in a sweep)
    :param config_set: the packaged set (:data:`CONFIG_SETS`) when no ``conf_file`` is given
    """
    path = Path(conf_file) if conf_file is not None else config_path(algo, other_file_hint, config_set)
    data = load_config_file(path)
    if env_id in data:
        entry = data[env_id]
    elif "default" in data:
        entry = data["default"]
    else:
        close = difflib.get_close_matches(env_id, list(data), n=1)
        hint = f" Did you mean {close[0]!r}?" if close else ""
        raise ConfigError(
            f"{path} has no entry for env {env_id!r} (algorithm {algo}).{hint} It has: {', '.join(sorted(data))}. "
            f"Add an entry '{env_id}:' with at least n_timesteps and policy, or pass another file with {other_file_hint}."
        )
    if not isinstance(entry, dict):
        raise ConfigError(f"{path}: the entry of {env_id!r} must be a dict of hyperparameters, got {entry!r}.")
    return dict(entry), path
