"""One import path for the zoo's config tools (reading, validation, runs without rl-zoo3), which live in
:mod:`sb3_safe.zoo.config_files`, :mod:`sb3_safe.zoo.validation` and :mod:`sb3_safe.zoo.run_config`."""

from sb3_safe.zoo.config_files import config_dir, config_path, load_config_file, load_hyperparams, read_yaml_mapping
from sb3_safe.zoo.errors import ConfigError
from sb3_safe.zoo.run_config import RunConfig, build_model, process_hyperparams
from sb3_safe.zoo.validation import (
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
