"""Reading the per-step cost out of a VecEnv's ``infos``, with errors that say how to fix the env."""

from __future__ import annotations

import numbers
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env import VecEnv

_MISSING_COST_HELP = (
    "A safe algorithm needs the per-step cost in info[{key!r}]. Fix it by one of: "
    "wrapping the env with sb3_safe.wrappers.CostWrapper(env, cost_fn) (cost_fn(obs, action, next_obs, info) -> float); "
    "using an sb3-safe task id (e.g. 'SafePointGoal1-v0', 'SafeAntRun-v0'), which put the cost in info['cost']; "
    "adapting a Safety-Gymnasium style 6-tuple env with sb3_safe.wrappers.SafetyGymnasiumToGymnasium; "
    "or, if your env reports the cost under another key, passing cost_info_key='<that key>' to the algorithm."
)


#: cost types accepted without a closer look (the common case, checked per step)
_FAST_TYPES = frozenset({float, int, np.float32, np.float64})
_FLOAT32_MAX = float(np.finfo(np.float32).max)
_NUMBER_TYPES = (float, int, np.floating, np.integer, np.bool_, bool)


class MissingCostError(KeyError):
    """The env's ``info`` dict has no cost under the expected key."""

    def __str__(self) -> str:  # KeyError would wrap the message in quotes
        return str(self.args[0])


class NonFiniteCostError(ValueError):
    """The env reported a NaN or infinite cost."""


def _as_number(value: Any, index: int, key: str, env_name: str) -> float:
    """``value`` as a float, or a :class:`NonFiniteCostError` naming it when it is not a real number."""
    if isinstance(value, _NUMBER_TYPES):
        return float(value)
    numeric_array = isinstance(value, np.ndarray) and (np.issubdtype(value.dtype, np.number) or value.dtype == np.bool_)
    if numeric_array and value.size == 1:
        return float(value.item())
    if isinstance(value, numbers.Real):
        return float(value)
    hint = " (convert it with float(...) in the env or a wrapper)" if isinstance(value, (str, bytes)) else ""
    raise NonFiniteCostError(
        f"{env_name} (sub-env index {index}) returned a cost in info[{key!r}] that is not a number: {value!r} "
        f"({type(value).__name__}). The cost must be a float per step{hint}."
    )


def _raise_bad_cost(costs: np.ndarray, key: str, env_name: str) -> None:
    """Raise the error for the first NaN, infinite or float32-overflowing cost of ``costs`` (float64)."""
    bad = int(np.flatnonzero(~(np.abs(costs) <= _FLOAT32_MAX))[0])
    value = float(costs[bad])
    if np.isfinite(value):
        raise NonFiniteCostError(
            f"{env_name} (sub-env index {bad}) returned a cost info[{key!r}] = {value:g} that overflows float32 "
            f"(the rollout buffer stores costs as float32, largest {_FLOAT32_MAX:.3g}). "
            "Rescale the env's cost (e.g. divide it by a constant) so that it fits."
        )
    raise NonFiniteCostError(
        f"{env_name} (sub-env index {bad}) returned a non-finite cost info[{key!r}] = {value}. "
        "A NaN or infinite cost would corrupt the cost critic and the multiplier; "
        "check the env's cost function (e.g. a division by zero) or clip the cost in a wrapper."
    )


def extract_costs(infos: Sequence[dict[str, Any]], key: str = "cost", env_name: str = "the env") -> np.ndarray:
    """Per-env costs of one VecEnv step as a float32 array of shape ``(n_envs,)``.

    :param infos: the ``infos`` list returned by ``VecEnv.step``
    :param key: the info key holding the cost
    :param env_name: a name of the env, used in error messages
    :raises MissingCostError: when an info dict has no ``key``
    :raises NonFiniteCostError: when a cost is not a number (a string such as ``"1.5"`` included), is NaN or
        infinite, or is too large for float32 (the rollout buffer's dtype; above about 3.4e38)
    """
    n_envs = len(infos)
    try:
        values = [info[key] for info in infos]
    except KeyError:
        missing = next(i for i, info in enumerate(infos) if key not in info)
        raise MissingCostError(
            f"{env_name} (sub-env index {missing}) returned an info dict without the cost key {key!r} "
            f"(info keys: {sorted(infos[missing])}). " + _MISSING_COST_HELP.format(key=key)
        ) from None
    if not all(type(value) in _FAST_TYPES for value in values):
        values = [_as_number(value, index, key, env_name) for index, value in enumerate(values)]
    costs64 = np.fromiter(values, dtype=np.float64, count=n_envs)
    low, high = costs64.min(), costs64.max()  # NaN propagates: one check for NaN, inf and float32 overflow
    if not (_FLOAT32_MAX >= high and low >= -_FLOAT32_MAX):
        _raise_bad_cost(costs64, key, env_name)
    costs = costs64.astype(np.float32)
    if low < 0:
        warnings.warn(
            f"{env_name} returned a negative cost {costs.min()} in info[{key!r}]; "
            "safe-RL methods assume costs >= 0 (a negative cost rewards the agent).",
            stacklevel=3,
        )
    return costs


class EpisodeCostAccumulator:
    """The cost of the running episode of each sub-env: ``add`` each step's costs, ``end`` an episode. Undiscounted
    by default; with ``gamma`` < 1 the discounted cost ``Σ_t γ^t c_t`` from the episode's first step (FOCOPS's
    ``ep_cost_discounted``).

    The one episode-cost sum of the package (``evaluate_safe_policy``, ``SafeEvalCallback``, ``EpisodeLogCallback``,
    ``CostMonitor`` and ``sb3-safe enjoy`` use it). Sums are float64, whatever the step costs' dtype.

    Example, over a VecEnv's steps::

        episode_costs = EpisodeCostAccumulator(env.num_envs)
        ...
        obs, rewards, dones, infos = env.step(actions)
        for index, total in episode_costs.step(extract_costs(infos), dones):
            print(f"sub-env {index} finished an episode with cost {total}")

    :param n_envs: number of sub-envs
    :param gamma: the discount per step (1: the undiscounted episode cost)
    """

    def __init__(self, n_envs: int = 1, gamma: float = 1.0):
        self.running = np.zeros(n_envs, dtype=np.float64)
        self.gamma = float(gamma)
        self.discount = np.ones(n_envs, dtype=np.float64)  # γ^t of each sub-env's next step

    def add(self, costs: np.ndarray | Sequence[float]) -> None:
        """Add one step's costs, one per sub-env."""
        if self.gamma == 1.0:
            self.running += costs
            return
        self.running += self.discount * np.asarray(costs, dtype=np.float64)
        self.discount *= self.gamma

    def add_one(self, index: int, cost: float) -> None:
        """Add the step cost of sub-env ``index``."""
        self.running[index] += self.discount[index] * cost
        self.discount[index] *= self.gamma

    def end(self, index: int) -> float:
        """The total of sub-env ``index``'s episode, which ends here (its sum restarts at 0)."""
        total = float(self.running[index])
        self.running[index] = 0.0
        self.discount[index] = 1.0
        return total

    def step(self, costs: np.ndarray | Sequence[float], dones: np.ndarray | Sequence[bool]) -> list[tuple[int, float]]:
        """``add`` the costs, then ``end`` the episodes of the sub-envs that are done: ``[(index, episode cost), ...]``."""
        self.add(costs)
        return [(int(index), self.end(int(index))) for index in np.flatnonzero(dones)]

    def reset(self) -> None:
        """Drop the running sums (all sub-envs were reset)."""
        self.running[:] = 0.0
        self.discount[:] = 1.0


def check_cost_limit(cost_limit: Any) -> float:
    """``cost_limit`` as a float, or a ValueError that names it and says what is allowed."""
    if isinstance(cost_limit, bool) or not isinstance(cost_limit, (int, float, np.integer, np.floating)):
        raise ValueError(
            f"cost_limit must be a number, the limit on the expected undiscounted episode cost (e.g. 25.0), got "
            f"{cost_limit!r} ({type(cost_limit).__name__})."
        )
    if not np.isfinite(cost_limit):
        raise ValueError(f"cost_limit must be a finite number, got {cost_limit!r}.")
    if cost_limit < 0:
        raise ValueError(
            f"cost_limit must be >= 0, got {cost_limit!r}: costs are >= 0, so a negative limit can never be met "
            "(0 allows no cost at all)."
        )
    return float(cost_limit)


def describe_env(env: VecEnv) -> str:
    """A name for the env in error messages (only computed when an error is raised)."""
    try:
        spec = env.get_attr("spec", [0])[0]
        if spec is not None:
            return f"The env {spec.id!r}"
    except Exception:  # an env without spec, or a VecEnv that cannot answer
        pass
    return f"The env ({type(env).__name__})"
