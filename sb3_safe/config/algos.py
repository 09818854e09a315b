"""Our algorithms under their zoo names (``sb3-safe train --algo ppo_lag``), and the look-up of an algorithm class
by name (a saved checkpoint's ``algo`` field, a config's ``algo``).

rl-zoo3 is not imported here: :func:`sb3_safe.zoo.algos.register_zoo_algos` adds these classes to the zoo when a
zoo command runs. A new algorithm is added to :data:`SAFE_ALGOS` (its folder is imported here directly, never
through the top-level package).
"""

from __future__ import annotations

import importlib
from typing import Any

from sb3_contrib import TRPO
from stable_baselines3 import PPO, SAC
from stable_baselines3.common.base_class import BaseAlgorithm

from sb3_safe.cpo import CPO
from sb3_safe.cppo_pid import CPPOPID
from sb3_safe.ddpg_lag import DDPGLag
from sb3_safe.focops import FOCOPS
from sb3_safe.ipo import IPO
from sb3_safe.p2bpo import P2BPO
from sb3_safe.p3o import P3O
from sb3_safe.pcpo import PCPO
from sb3_safe.ppo_lag import PPOLag
from sb3_safe.sac_lag import SACLag
from sb3_safe.td3_lag import TD3Lag
from sb3_safe.trpo_lag import TRPOLag
from sb3_safe.unconstrained_ppo import UnconstrainedPPO

#: zoo name -> safe algorithm class (every algorithm ``sb3_safe`` exports)
SAFE_ALGOS: dict[str, type[BaseAlgorithm]] = {
    "p2bpo": P2BPO,
    "ppo_lag": PPOLag,
    "cppo_pid": CPPOPID,
    "ipo": IPO,
    "p3o": P3O,
    "unconstrained_ppo": UnconstrainedPPO,
    "cpo": CPO,
    "pcpo": PCPO,
    "focops": FOCOPS,
    "trpo_lag": TRPOLag,
}
#: zoo name -> class name exported by ``sb3_safe`` (the on-policy safe algorithms)
SAFE_ALGO_CLASS_NAMES: dict[str, str] = {name: algo.__name__ for name, algo in SAFE_ALGOS.items()}
#: zoo name -> off-policy safe algorithm class; their configs cover the toy and Circle v1 ids only, and they have
#: no optuna search space yet
OFF_POLICY_SAFE_ALGOS: dict[str, type[BaseAlgorithm]] = {"sac_lag": SACLag, "td3_lag": TD3Lag, "ddpg_lag": DDPGLag}
#: zoo name -> class name of the off-policy safe algorithms
OFF_POLICY_ALGO_CLASS_NAMES: dict[str, str] = {name: algo.__name__ for name, algo in OFF_POLICY_SAFE_ALGOS.items()}
#: the unconstrained baselines that rl-zoo3 already knows (their configs ship with sb3-safe too)
BASELINE_ALGOS: tuple[str, ...] = ("ppo", "trpo")
#: SB3's off-policy baselines, for the goal tasks (with a HerReplayBuffer): configs for those ids only
OFF_POLICY_BASELINE_ALGOS: tuple[str, ...] = ("sac",)
#: the short names :func:`load_algorithm_class` accepts for SB3 and sb3-contrib classes
SB3_CLASS_PATHS: dict[str, str] = {
    "PPO": "stable_baselines3:PPO",
    "A2C": "stable_baselines3:A2C",
    "TRPO": "sb3_contrib:TRPO",
    "RecurrentPPO": "sb3_contrib:RecurrentPPO",
}


def safe_algos() -> dict[str, type[BaseAlgorithm]]:
    """The safe algorithms, on- and off-policy, keyed by their zoo name (:data:`SAFE_ALGOS` and
    :data:`OFF_POLICY_SAFE_ALGOS`)."""
    return {**SAFE_ALGOS, **OFF_POLICY_SAFE_ALGOS}


def baseline_algos() -> dict[str, type[BaseAlgorithm]]:
    """SB3's PPO and SAC and sb3-contrib's TRPO under their zoo names (SAC with a HerReplayBuffer is the usual
    baseline on goal tasks)."""
    return {"ppo": PPO, "trpo": TRPO, "sac": SAC}


#: every algorithm sb3-safe runs (safe ones first), keyed by zoo name
ALGOS: dict[str, type[BaseAlgorithm]] = {**safe_algos(), **baseline_algos()}


def get_algo(name: str) -> type[Any]:
    """The class of zoo algorithm ``name``; a clear error lists the known names."""
    try:
        return ALGOS[name]
    except KeyError:
        known = ", ".join(ALGOS)
        raise ValueError(f"unknown algorithm {name!r}: choose one of {known}.") from None


def load_algorithm_class(path: str) -> type[Any]:
    """An algorithm class from ``"module:QualName"`` (the sidecar's ``algo`` field), an sb3-safe class name
    (``"PPOLag"``) or a short SB3 name (``"PPO"``, ``"A2C"``, ``"TRPO"``, ``"RecurrentPPO"``).

    :param path: the name or ``"module:QualName"``
    """
    path = SB3_CLASS_PATHS.get(path, path)
    if ":" not in path:
        by_class_name = {algo.__name__: algo for algo in safe_algos().values()}
        if path not in by_class_name:
            raise ValueError(f"unknown algorithm {path!r}; use 'module:ClassName', e.g. 'stable_baselines3:PPO'")
        return by_class_name[path]
    module_name, qualname = path.split(":", 1)
    obj: Any = importlib.import_module(module_name)
    for part in qualname.split("."):
        obj = getattr(obj, part)
    return obj
