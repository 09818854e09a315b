"""Our algorithms under their zoo names (``sb3-safe train --algo ppo_lag``), and their registration with rl-zoo3.

``ALGOS`` is built from what ``sb3_safe`` exports, so a new algorithm appears here as soon as the top-level package
exports it under the class name listed in ``SAFE_ALGO_CLASS_NAMES``. Importing this module does not import rl_zoo3
(nor ray or optuna): :func:`register_zoo_algos` does, when a zoo command runs.
"""

from __future__ import annotations

from typing import Any

import sb3_safe

#: zoo name -> class name exported by ``sb3_safe``
SAFE_ALGO_CLASS_NAMES: dict[str, str] = {
    "p2bpo": "P2BPO",
    "ppo_lag": "PPOLag",
    "cppo_pid": "CPPOPID",
    "ipo": "IPO",
    "p3o": "P3O",
    "unconstrained_ppo": "UnconstrainedPPO",
    "cpo": "CPO",
    "pcpo": "PCPO",
    "focops": "FOCOPS",
    "trpo_lag": "TRPOLag",
}
#: the off-policy safe algorithms (zoo name -> class name); their configs cover the toy and Circle v1 ids only, and
#: they have no optuna search space yet
OFF_POLICY_ALGO_CLASS_NAMES: dict[str, str] = {"sac_lag": "SACLag", "td3_lag": "TD3Lag", "ddpg_lag": "DDPGLag"}
#: the unconstrained baselines that rl-zoo3 already knows (their configs ship with sb3-safe too)
BASELINE_ALGOS: tuple[str, ...] = ("ppo", "trpo")
#: SB3's off-policy baselines, for the goal tasks (with a HerReplayBuffer): configs for those ids only
OFF_POLICY_BASELINE_ALGOS: tuple[str, ...] = ("sac",)


def safe_algos() -> dict[str, type[Any]]:
    """The safe algorithms ``sb3_safe`` exports now, keyed by their zoo name."""
    return {
        name: getattr(sb3_safe, class_name)
        for name, class_name in {**SAFE_ALGO_CLASS_NAMES, **OFF_POLICY_ALGO_CLASS_NAMES}.items()
        if hasattr(sb3_safe, class_name)
    }


def baseline_algos() -> dict[str, type[Any]]:
    """SB3's PPO and SAC and sb3-contrib's TRPO under their zoo names (SAC with a HerReplayBuffer is the usual
    baseline on goal tasks)."""
    from sb3_contrib import TRPO
    from stable_baselines3 import PPO, SAC

    return {"ppo": PPO, "trpo": TRPO, "sac": SAC}


#: every algorithm sb3-safe runs (safe ones first), keyed by zoo name
ALGOS: dict[str, type[Any]] = {**safe_algos(), **baseline_algos()}


def get_algo(name: str) -> type[Any]:
    """The class of zoo algorithm ``name``; a clear error lists the known names."""
    try:
        return ALGOS[name]
    except KeyError:
        known = ", ".join(ALGOS)
        raise ValueError(f"unknown algorithm {name!r}: choose one of {known}.") from None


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
    from sb3_safe.zoo.hyperparams_opt import SAFE_SAMPLERS, convert_safe_params

    ZOO_ALGOS.update(safe_algos())
    for name in safe_algos():
        if name in SAFE_SAMPLERS:  # an algorithm without a search space still trains; only -optimize needs one
            zoo_opt.HYPERPARAMS_SAMPLER[name] = SAFE_SAMPLERS[name]
            zoo_opt.HYPERPARAMS_CONVERTER[name] = convert_safe_params
    return ZOO_ALGOS
