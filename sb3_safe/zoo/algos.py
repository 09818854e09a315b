"""The registration of our algorithms with rl-zoo3 (its ``ALGOS`` and optuna sampler tables).

Importing this module does not import rl_zoo3 (nor ray or optuna): :func:`register_zoo_algos` does, when a zoo
command runs. The zoo names and classes are :mod:`sb3_safe.config.algos` (they were here until 0.2.0; the old
names still resolve, with a ``DeprecationWarning``).
"""

from __future__ import annotations

from typing import Any

from sb3_safe.common.deprecation import moved_names
from sb3_safe.config.algos import safe_algos as _safe_algos
from sb3_safe.zoo.hyperparams_opt import SAFE_SAMPLERS, convert_safe_params


def register_zoo_algos() -> dict[str, type[Any]]:
    """Add our algorithms to ``rl_zoo3.ALGOS`` **in place** (train, enjoy and the experiment manager all hold
    that one dict object), and our optuna samplers to the zoo's sampler tables. Returns the zoo's dict."""
    try:
        import rl_zoo3.hyperparams_opt as zoo_opt
        from rl_zoo3.utils import ALGOS as ZOO_ALGOS
    except ImportError as error:
        raise ImportError(
            f"this command needs rl-zoo3 ({error}); install it with: pip install -e '.[zoo]' in the sb3-safe clone"
        ) from error
    ZOO_ALGOS.update(_safe_algos())  # on- and off-policy
    for name in _safe_algos():
        if name in SAFE_SAMPLERS:  # an algorithm without a search space still trains; only -optimize needs one
            zoo_opt.HYPERPARAMS_SAMPLER[name] = SAFE_SAMPLERS[name]
            zoo_opt.HYPERPARAMS_CONVERTER[name] = convert_safe_params
    return ZOO_ALGOS


#: the names that moved from here (and from :mod:`sb3_safe.zoo`) to :mod:`sb3_safe.config.algos` in 0.2.0
MOVED_TO_CONFIG_ALGOS = dict.fromkeys(
    (
        "ALGOS",
        "BASELINE_ALGOS",
        "OFF_POLICY_BASELINE_ALGOS",
        "SAFE_ALGO_CLASS_NAMES",
        "baseline_algos",
        "get_algo",
        "safe_algos",
    ),
    "sb3_safe.config.algos",
)

#: deprecated since 0.2.0: the zoo names and classes are :mod:`sb3_safe.config.algos`
__getattr__ = moved_names(__name__, MOVED_TO_CONFIG_ALGOS)
