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


class CostCountError(ValueError):
    """The env reported another number of costs per step than there are constraints (limits)."""


def _as_number(value: Any, index: int, key: str, env_name: str) -> float:
    """``value`` as a float, or a :class:`NonFiniteCostError` naming it when it is not a real number."""
    if isinstance(value, _NUMBER_TYPES):
        return float(value)
    numeric_array = isinstance(value, np.ndarray) and (np.issubdtype(value.dtype, np.number) or value.dtype == np.bool_)
    if numeric_array and value.size == 1:
        return float(value.item())
    if (numeric_array or isinstance(value, (list, tuple))) and np.size(value) > 1:
        raise CostCountError(
            f"{env_name} (sub-env index {index}) returned {np.size(value)} costs in info[{key!r}] but one constraint "
            f"was asked for: give cost_limit a list of {np.size(value)} limits, one per cost "
            "(docs/algorithms/constraints.rst), or report one cost per step."
        )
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


#: what ``cost_info_key`` may be: one info key (a scalar cost, or a vector of k costs) or a list of k keys
CostKey = str | Sequence[str]


def extract_costs(
    infos: Sequence[dict[str, Any]], key: CostKey = "cost", env_name: str = "the env", n_costs: int = 1
) -> np.ndarray:
    """Per-env costs of one VecEnv step: a float32 array of shape ``(n_envs,)`` for one constraint (``n_costs`` 1
    and one key, the common case), else ``(n_envs, n_costs)``.

    With several constraints the costs are ``info[key]`` as a vector of ``n_costs`` numbers, or with a list of
    keys one number per key, in the list's order.

    :param infos: the ``infos`` list returned by ``VecEnv.step``
    :param key: the info key holding the cost (or the costs), or a list of keys, one cost each
    :param env_name: a name of the env, used in error messages
    :param n_costs: the number of constraints k (a list of keys must have k keys)
    :raises MissingCostError: when an info dict has no ``key``
    :raises NonFiniteCostError: when a cost is not a number (a string such as ``"1.5"`` included), is NaN or
        infinite, or is too large for float32 (the rollout buffer's dtype; above about 3.4e38)
    :raises CostCountError: when a step reports another number of costs than ``n_costs``
    """
    if n_costs != 1 or not isinstance(key, str):
        return _extract_cost_vectors(infos, key, env_name, n_costs)
    n_envs = len(infos)
    try:
        values = [info[key] for info in infos]
    except KeyError:
        raise _missing(infos, key, env_name) from None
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


def _missing(infos: Sequence[dict[str, Any]], key: str, env_name: str) -> MissingCostError:
    missing = next(i for i, info in enumerate(infos) if key not in info)
    return MissingCostError(
        f"{env_name} (sub-env index {missing}) returned an info dict without the cost key {key!r} "
        f"(info keys: {sorted(infos[missing])}). " + _MISSING_COST_HELP.format(key=key)
    )


def _cost_vector(value: Any, index: int, key: str, env_name: str, n_costs: int) -> list[float]:
    """``info[key]`` of one sub-env as ``n_costs`` floats, or an error that names the sub-env and the count."""
    if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray)):
        if n_costs == 1:
            return [_as_number(value, index, key, env_name)]
        raise CostCountError(
            f"{env_name} (sub-env index {index}) returned one cost {value!r} in info[{key!r}], but {n_costs} "
            f"constraints were asked for (cost_limit has {n_costs} limits): report a vector of {n_costs} costs in "
            f"info[{key!r}], pass cost_info_key a list of {n_costs} info keys, or give cost_limit one limit."
        )
    items = list(np.asarray(value, dtype=object).reshape(-1)) if isinstance(value, np.ndarray) else list(value)
    if len(items) != n_costs:
        raise CostCountError(
            f"{env_name} (sub-env index {index}) returned {len(items)} costs in info[{key!r}], but cost_limit has "
            f"{n_costs} limits: give one limit per cost (the number of costs must not change between steps)."
        )
    return [_as_number(item, index, key, env_name) for item in items]


def _extract_cost_vectors(infos: Sequence[dict[str, Any]], key: CostKey, env_name: str, n_costs: int) -> np.ndarray:
    """:func:`extract_costs` for k constraints: ``(n_envs, n_costs)`` float32."""
    if isinstance(key, str):
        if any(key not in info for info in infos):
            raise _missing(infos, key, env_name)
        rows = [_cost_vector(info[key], index, key, env_name, n_costs) for index, info in enumerate(infos)]
        names = [key] * n_costs
    else:
        names = list(key)
        if len(names) != n_costs:
            raise ValueError(f"cost_info_key has {len(names)} keys {names} but cost_limit has {n_costs} limits.")
        rows = []
        for index, info in enumerate(infos):
            row = []
            for name in names:
                if name not in info:
                    raise _missing([info], name, env_name) from None
                row.append(_as_number(info[name], index, name, env_name))
            rows.append(row)
    costs64 = np.asarray(rows, dtype=np.float64).reshape(len(infos), n_costs)
    for column, name in enumerate(names):
        if not np.all(np.abs(costs64[:, column]) <= _FLOAT32_MAX):
            _raise_bad_cost(costs64[:, column], name, env_name)
    if costs64.size and costs64.min() < 0:
        warnings.warn(
            f"{env_name} returned a negative cost {costs64.min()} (info keys {sorted(set(names))}); "
            "safe-RL methods assume costs >= 0 (a negative cost rewards the agent).",
            stacklevel=3,
        )
    return costs64.astype(np.float32)


def check_cost_limits(cost_limit: Any) -> np.ndarray:
    """``cost_limit`` as a float64 array of k limits: a number is one limit (k = 1), a list or array k limits,
    each checked as :func:`check_cost_limit` checks one (the error names its position)."""
    if isinstance(cost_limit, (list, tuple, np.ndarray)):
        if len(cost_limit) == 0:
            raise ValueError("cost_limit is an empty list: give one limit per constraint (e.g. [25.0, 10.0]).")
        limits = []
        for position, limit in enumerate(cost_limit):
            try:
                limits.append(check_cost_limit(limit))
            except ValueError as error:
                raise ValueError(f"cost_limit[{position}]: {error}") from None
        return np.asarray(limits, dtype=np.float64)
    return np.asarray([check_cost_limit(cost_limit)], dtype=np.float64)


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


def validate_cost_confidence(confidence: float) -> float:
    """``ep_cost_confidence`` as a float, or a ValueError that says what it is for."""
    if not (np.isfinite(confidence) and confidence >= 0.0):
        raise ValueError(
            f"ep_cost_confidence must be a finite number >= 0 (z of the upper bound on J_c), got {confidence!r}; "
            "use 0 for the plain mean of the episode costs."
        )
    return float(confidence)


def episode_cost_bound(episode_costs: Sequence[Any], confidence: float = 0.0) -> np.ndarray:
    """The mean of finished episodes' costs (one entry per episode, a vector of k with k constraints), plus
    ``confidence`` standard errors of that mean when it is above 0: an upper confidence bound on the policy's
    episode cost (``docs/algorithms/common.rst``, "The episode-cost estimate J_c"). One episode has no spread."""
    costs = np.asarray(episode_costs, dtype=np.float64)
    estimate = costs.mean(axis=0)
    if confidence > 0.0 and len(costs) > 1:
        estimate = estimate + confidence * costs.std(axis=0, ddof=1) / np.sqrt(len(costs))
    return estimate
