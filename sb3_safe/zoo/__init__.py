"""rl-zoo3 glue: our algorithms under zoo names, the packaged YAML configs, validation, and runs built without the zoo.

Modules: :mod:`~sb3_safe.zoo.algos` (zoo names, registration with rl-zoo3), :mod:`~sb3_safe.zoo.config_files`
(the packaged ``zoo_configs/<algo>.yml``, reading YAML), :mod:`~sb3_safe.zoo.validation` (checking an entry),
:mod:`~sb3_safe.zoo.run_config` (envs and model of an entry without rl-zoo3), :mod:`~sb3_safe.zoo.train`,
:mod:`~sb3_safe.zoo.enjoy` and :mod:`~sb3_safe.zoo.exp_manager` (the ``train``/``enjoy`` commands on rl-zoo3).
Importing this package does not import rl_zoo3 (nor ray or optuna).
"""

from sb3_safe.zoo.algos import (
    ALGOS,
    BASELINE_ALGOS,
    OFF_POLICY_BASELINE_ALGOS,
    OFF_POLICY_ALGO_CLASS_NAMES,
    SAFE_ALGO_CLASS_NAMES,
    baseline_algos,
    get_algo,
    register_zoo_algos,
    safe_algos,
)
from sb3_safe.zoo.config_files import config_dir, config_path

__all__ = [
    "ALGOS",
    "BASELINE_ALGOS",
    "OFF_POLICY_ALGO_CLASS_NAMES",
    "OFF_POLICY_BASELINE_ALGOS",
    "SAFE_ALGO_CLASS_NAMES",
    "baseline_algos",
    "config_dir",
    "config_path",
    "get_algo",
    "register_zoo_algos",
    "safe_algos",
]
