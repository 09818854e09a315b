"""rl-zoo3 glue: the ``sb3-safe train`` / ``enjoy`` commands on rl-zoo3 (:mod:`~sb3_safe.zoo.train`,
:mod:`~sb3_safe.zoo.enjoy`, :mod:`~sb3_safe.zoo.exp_manager`, :mod:`~sb3_safe.zoo.resume`), our optuna search
spaces (:mod:`~sb3_safe.zoo.hyperparams_opt`) and the registration of our algorithms with the zoo
(:mod:`~sb3_safe.zoo.algos`). Importing this package does not import rl_zoo3 (nor ray or optuna).

The config layer that these commands share with ``sb3-safe sweep``, ``run`` and ``benchmark`` (zoo names, the
packaged YAML configs, validation, runs built without rl-zoo3) is :mod:`sb3_safe.config`; its names were here until
0.2.0 and still resolve, with a ``DeprecationWarning``.
"""

from sb3_safe.common.deprecation import moved_names
from sb3_safe.zoo.algos import MOVED_TO_CONFIG_ALGOS, register_zoo_algos

__all__ = ["register_zoo_algos"]

#: deprecated since 0.2.0: the config layer is :mod:`sb3_safe.config`
__getattr__ = moved_names(
    __name__,
    {
        **MOVED_TO_CONFIG_ALGOS,
        "config_dir": "sb3_safe.config.files",
        "config_path": "sb3_safe.config.files",
    },
)
