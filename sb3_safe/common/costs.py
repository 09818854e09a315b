"""Reading the per-step cost out of a VecEnv's ``infos``, with errors that say how to fix the env."""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np

_MISSING_COST_HELP = (
    "A safe algorithm needs the per-step cost in info[{key!r}]. Fix it by one of: "
    "wrapping the env with sb3_safe.wrappers.CostWrapper(env, cost_fn) (cost_fn(obs, action, next_obs, info) -> float); "
    "using an sb3-safe task id (e.g. 'SafePointGoal1-v0', 'SafeAntRun-v0'), which put the cost in info['cost']; "
    "adapting a Safety-Gymnasium style 6-tuple env with sb3_safe.wrappers.SafetyGymnasiumToGymnasium; "
    "or, if your env reports the cost under another key, passing cost_info_key='<that key>' to the algorithm."
)


class MissingCostError(KeyError):
    """The env's ``info`` dict has no cost under the expected key."""

    def __str__(self) -> str:  # KeyError would wrap the message in quotes
        return str(self.args[0])


class NonFiniteCostError(ValueError):
    """The env reported a NaN or infinite cost."""


def extract_costs(infos: Sequence[dict[str, Any]], key: str = "cost", env_name: str = "the env") -> np.ndarray:
    """Per-env costs of one VecEnv step as a float32 array of shape ``(n_envs,)``.

    :param infos: the ``infos`` list returned by ``VecEnv.step``
    :param key: the info key holding the cost
    :param env_name: a name of the env, used in error messages
    :raises MissingCostError: when an info dict has no ``key``
    :raises NonFiniteCostError: when a cost is NaN or infinite
    """
    n_envs = len(infos)
    try:
        costs = np.fromiter((info[key] for info in infos), dtype=np.float32, count=n_envs)
    except KeyError:
        missing = next(i for i, info in enumerate(infos) if key not in info)
        raise MissingCostError(
            f"{env_name} (sub-env index {missing}) returned an info dict without the cost key {key!r} "
            f"(info keys: {sorted(infos[missing])}). " + _MISSING_COST_HELP.format(key=key)
        ) from None
    except (TypeError, ValueError) as error:
        raise NonFiniteCostError(
            f"{env_name} returned a cost in info[{key!r}] that is not a number: "
            f"{[info.get(key) for info in infos]!r} ({error}). The cost must be a float per step."
        ) from None
    if not np.isfinite(costs).all():
        bad = int(np.flatnonzero(~np.isfinite(costs))[0])
        raise NonFiniteCostError(
            f"{env_name} (sub-env index {bad}) returned a non-finite cost info[{key!r}] = {costs[bad]}. "
            "A NaN or infinite cost would corrupt the cost critic and the multiplier; "
            "check the env's cost function (e.g. a division by zero) or clip the cost in a wrapper."
        )
    if (costs < 0).any():
        warnings.warn(
            f"{env_name} returned a negative cost {costs.min()} in info[{key!r}]; "
            "safe-RL methods assume costs >= 0 (a negative cost rewards the agent).",
            stacklevel=3,
        )
    return costs
