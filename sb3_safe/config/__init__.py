"""The config layer, built without rl-zoo3: zoo-format YAML entries read, checked and turned into envs and a model
with the zoo's meaning of each key. ``sb3-safe train`` (on rl-zoo3), ``sweep``, ``run`` and ``benchmark`` all read
the packaged configs through it.

Modules: :mod:`~sb3_safe.config.algos` (zoo names -> classes, the class look-up by name),
:mod:`~sb3_safe.config.files` (the packaged ``zoo_configs/<algo>.yml``, reading YAML),
:mod:`~sb3_safe.config.validation` (checking an entry), :mod:`~sb3_safe.config.build` (envs and model of an
entry), :mod:`~sb3_safe.config.profile_entries` (an algorithm's named profile as config values) and
:mod:`~sb3_safe.config.errors`. Until 0.2.0 they were ``sb3_safe.zoo.{algos,config_files,validation,run_config,
profiles,errors}`` and ``sb3_safe.zoo.config`` (``docs/changelog.rst``).
"""

from sb3_safe.config.files import config_dir, config_path, load_config_file, load_hyperparams, read_yaml_mapping
from sb3_safe.config.errors import ConfigError
from sb3_safe.config.build import RunConfig, build_model, process_hyperparams
from sb3_safe.config.validation import (
    CLI_KEYS,
    SCHEDULE_KEYS,
    ZOO_KEYS,
    constructor_parameters,
    eval_dict,
    parse_class_list,
    resolve_class,
    validate_hyperparams,
    value_matches,
)

__all__ = [
    "CLI_KEYS",
    "SCHEDULE_KEYS",
    "ZOO_KEYS",
    "ConfigError",
    "RunConfig",
    "build_model",
    "config_dir",
    "config_path",
    "constructor_parameters",
    "eval_dict",
    "load_config_file",
    "load_hyperparams",
    "parse_class_list",
    "process_hyperparams",
    "read_yaml_mapping",
    "resolve_class",
    "validate_hyperparams",
    "value_matches",
]
