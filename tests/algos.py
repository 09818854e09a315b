"""Every algorithm class sb3_safe exports, the one list the generic tests run on, and tiny settings for each.

The list is derived from the package (``sb3_safe.__all__``, the classes that are SB3 algorithms), so a new
algorithm is checked by every generic test as soon as it is exported; ``tiny`` then asks for its family's settings.
"""

from stable_baselines3.common.base_class import BaseAlgorithm

import sb3_safe
from sb3_safe import UnconstrainedPPO
from sb3_safe.common.off_policy_algorithm import SafeOffPolicyMixin
from sb3_safe.common.ppo_base import SafePPOBase
from sb3_safe.common.trust_region_algorithm import SafeTrustRegionBase


def exported_algorithms() -> list[type[BaseAlgorithm]]:
    """The algorithm classes ``sb3_safe`` exports (``__all__``), in its order."""
    exported = [getattr(sb3_safe, name) for name in sb3_safe.__all__]
    return [obj for obj in exported if isinstance(obj, type) and issubclass(obj, BaseAlgorithm)]


#: every exported algorithm class, on- and off-policy (the names the docs index and the package description give)
EXPORTED = exported_algorithms()
EXPORTED_IDS = [cls.__name__ for cls in EXPORTED]
#: the off-policy ones (SACLag, TD3Lag, DDPGLag on SB3's SAC/TD3/DDPG): tests/test_off_policy.py checks them
OFF_POLICY_ALGOS = [cls for cls in EXPORTED if issubclass(cls, SafeOffPolicyMixin)]
#: every on-policy algorithm, UnconstrainedPPO included: the list the generic pipeline tests run on
ALGOS = [cls for cls in EXPORTED if cls not in OFF_POLICY_ALGOS]
ALGO_IDS = [cls.__name__ for cls in ALGOS]
#: views of ALGOS by family (not second lists): the PPO-style loop, its safe members, the trust-region methods
PPO_ALGOS = [cls for cls in ALGOS if issubclass(cls, SafePPOBase)]
SAFE_PPO_ALGOS = [cls for cls in PPO_ALGOS if cls is not UnconstrainedPPO]
TRUST_REGION_ALGOS = [cls for cls in ALGOS if issubclass(cls, SafeTrustRegionBase)]


def ids(algos: list[type[BaseAlgorithm]]) -> list[str]:
    return [cls.__name__ for cls in algos]


def passes(algo: type[BaseAlgorithm], n: int) -> dict[str, int]:
    """``n`` passes over the rollout per update in ``algo``'s family: PPO's epochs or the trust-region methods'
    critic passes (one natural-gradient actor step per update, no epochs or clip range)."""
    if issubclass(algo, SafePPOBase):
        return {"n_epochs": n}
    if issubclass(algo, SafeTrustRegionBase):
        return {"n_critic_updates": n}
    raise TypeError(f"tests/algos.py knows no update settings of {algo.__name__}: add its family to passes().")


def tiny(algo: type[BaseAlgorithm], **kwargs: object) -> dict[str, object]:
    """Settings that make ``algo`` run in a fraction of a second (its own defaults are SB3-sized): rollouts of 64
    steps per env, minibatches of 32, two passes, a 16-unit network; ``kwargs`` override them."""
    return {"n_steps": 64, "batch_size": 32, **passes(algo, 2), "policy_kwargs": {"net_arch": [16]}, **kwargs}
