"""Rollout buffers that also hold costs, cost values, cost advantages and cost returns.

The extra arrays live beside SB3's own; the logic is shared through a mixin placed before the SB3
base class, as sb3-contrib's maskable buffers do. The new sample fields are appended, so the first
six fields of a sample stay positionally compatible with SB3's ``RolloutBufferSamples``.
"""

from __future__ import annotations

from collections.abc import Generator
from typing import Generic, Literal, NamedTuple, TypeVar

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import DictRolloutBuffer, RolloutBuffer
from stable_baselines3.common.type_aliases import TensorDict
from stable_baselines3.common.vec_env import VecNormalize

AdvNorm = Literal["standardize", "center", "none"]

#: the observations of a sample: a tensor, or a dict of them (Dict observation spaces)
ObsT = TypeVar("ObsT", th.Tensor, TensorDict)


class _CostSamplesFields(NamedTuple, Generic[ObsT]):
    """The fields of a cost buffer's sample: SB3's six, then the cost value, advantage and return."""

    observations: ObsT
    actions: th.Tensor
    old_values: th.Tensor
    old_log_prob: th.Tensor
    advantages: th.Tensor
    returns: th.Tensor
    old_cost_values: th.Tensor
    cost_advantages: th.Tensor
    cost_returns: th.Tensor


class CostRolloutBufferSamples(_CostSamplesFields[th.Tensor]):
    """A sample of :class:`CostRolloutBuffer` (``RolloutBufferSamples``' fields, then the cost fields)."""

    __slots__ = ()


class CostDictRolloutBufferSamples(_CostSamplesFields[TensorDict]):
    """A sample of :class:`CostDictRolloutBuffer` (its observations a dict of tensors)."""

    __slots__ = ()


#: a batch of either cost buffer (what the updates train on)
CostSamples = CostRolloutBufferSamples | CostDictRolloutBufferSamples


def compute_gae(
    rewards: np.ndarray,
    values: np.ndarray,
    episode_starts: np.ndarray,
    last_values: np.ndarray,
    dones: np.ndarray,
    gamma: float,
    gae_lambda: float,
) -> np.ndarray:
    """GAE(λ) over arrays shaped ``(n_steps, n_envs)``, with SB3's masking convention.

    For the last step the mask is ``1 - dones`` and the next value ``last_values``; otherwise the mask
    is ``1 - episode_starts[t + 1]`` and the next value ``values[t + 1]``. Timeouts are handled by the
    caller, who adds ``γ·V(terminal_obs)`` to the step's reward (or cost) before this runs.

    ``rewards``, ``values`` and ``last_values`` may carry a trailing axis (k costs, one GAE per constraint);
    ``episode_starts`` and ``dones`` are ``(n_steps, n_envs)`` and ``(n_envs,)`` and apply to every constraint.
    """
    if rewards.ndim > 2:  # one GAE per constraint: the masks broadcast over the trailing axis
        episode_starts = episode_starts.reshape(*episode_starts.shape, *([1] * (rewards.ndim - 2)))
        dones = dones.reshape(*dones.shape, *([1] * (rewards.ndim - 2)))
    n_steps = rewards.shape[0]
    advantages = np.zeros_like(rewards, dtype=np.float32)
    last_gae = np.zeros(rewards.shape[1:], dtype=np.float32)
    for step in reversed(range(n_steps)):
        if step == n_steps - 1:
            non_terminal = 1.0 - dones.astype(np.float32)
            next_values = last_values
        else:
            non_terminal = 1.0 - episode_starts[step + 1]
            next_values = values[step + 1]
        delta = rewards[step] + gamma * next_values * non_terminal - values[step]
        last_gae = delta + gamma * gae_lambda * non_terminal * last_gae
        advantages[step] = last_gae
    return advantages


def normalize_array(x: np.ndarray, mode: AdvNorm, per_column: bool = False) -> np.ndarray:
    """Rollout-level advantage normalisation: ``standardize`` (mean 0, std 1), ``center`` (mean 0) or ``none``.

    With ``per_column`` the last axis holds one stream per constraint, each normalised on its own.
    """
    if mode == "none" or x.size == 0:
        return x
    if per_column:
        columns = [normalize_array(np.ascontiguousarray(x[..., i]), mode) for i in range(x.shape[-1])]
        return np.stack(columns, axis=-1)
    if mode == "center":
        return x - x.mean()
    if mode == "standardize":
        return (x - x.mean()) / (x.std() + 1e-8)
    raise ValueError(f"Unknown advantage normalisation {mode!r}: use 'standardize', 'center' or 'none'.")


class _CostBufferMixin:
    """Cost arrays and cost GAE; combined with ``RolloutBuffer`` or ``DictRolloutBuffer``."""

    _COST_TENSOR_NAMES = ("cost_values", "cost_advantages", "cost_returns", "costs", "raw_costs")
    #: k, the number of constraints (the class default: a buffer pickled before several constraints has one)
    n_costs: int = 1

    buffer_size: int
    n_envs: int
    pos: int
    gamma: float
    gae_lambda: float
    episode_starts: np.ndarray
    advantages: np.ndarray
    generator_ready: bool
    full: bool

    def __init__(
        self,
        buffer_size: int,
        observation_space: spaces.Space,
        action_space: spaces.Space,
        device: th.device | str = "auto",
        gae_lambda: float = 1,
        gamma: float = 0.99,
        n_envs: int = 1,
        *,
        cost_gamma: float | None = None,
        cost_gae_lambda: float | None = None,
        n_costs: int = 1,
    ):
        if not isinstance(n_costs, (int, np.integer)) or isinstance(n_costs, bool) or n_costs < 1:
            raise ValueError(f"n_costs must be a positive integer (the number of constraints), got {n_costs!r}.")
        # Set before the SB3 __init__, which calls reset().
        self._cost_gamma = cost_gamma
        self._cost_gae_lambda = cost_gae_lambda
        #: k, the number of constraints: the cost arrays have a trailing axis of k when k > 1
        self.n_costs = int(n_costs)
        super().__init__(  # type: ignore[call-arg]
            buffer_size, observation_space, action_space, device, gae_lambda=gae_lambda, gamma=gamma, n_envs=n_envs
        )

    @property
    def cost_gamma(self) -> float:
        """Discount of the cost critic (the reward ``gamma`` when not set)."""
        return self.gamma if self._cost_gamma is None else self._cost_gamma

    @property
    def cost_gae_lambda(self) -> float:
        """GAE λ of the cost stream (the reward ``gae_lambda`` when not set)."""
        return self.gae_lambda if self._cost_gae_lambda is None else self._cost_gae_lambda

    def reset(self) -> None:
        shape = (self.buffer_size, self.n_envs) if self.n_costs == 1 else (self.buffer_size, self.n_envs, self.n_costs)
        #: per-step costs after the timeout bootstrap (these enter the cost GAE)
        self.costs = np.zeros(shape, dtype=np.float32)
        #: per-step costs as the env gave them (diagnostics, cost rate)
        self.raw_costs = np.zeros(shape, dtype=np.float32)
        self.cost_values = np.zeros(shape, dtype=np.float32)
        self.cost_advantages = np.zeros(shape, dtype=np.float32)
        self.cost_returns = np.zeros(shape, dtype=np.float32)
        super().reset()  # type: ignore[misc]

    def add(
        self,
        obs: np.ndarray | dict[str, np.ndarray],
        action: np.ndarray,
        reward: np.ndarray,
        episode_start: np.ndarray,
        value: th.Tensor,
        log_prob: th.Tensor,
        *,
        cost: np.ndarray | None = None,
        cost_value: th.Tensor | None = None,
        raw_cost: np.ndarray | None = None,
    ) -> None:
        """SB3's ``add`` plus the keyword-only ``cost`` (after the timeout bootstrap; required), ``raw_cost`` (as the
        env gave it) and ``cost_value`` (may be left out and filled for the whole rollout afterwards)."""
        if cost is None:
            raise TypeError(f"{type(self).__name__}.add() needs the step's costs: add(..., cost=costs).")
        self.costs[self.pos] = cost
        self.raw_costs[self.pos] = cost if raw_cost is None else raw_cost
        if cost_value is not None:
            self.cost_values[self.pos] = cost_value.detach().cpu().numpy().reshape(self.cost_values.shape[1:])
        super().add(obs, action, reward, episode_start, value, log_prob)  # type: ignore[misc]

    def compute_cost_returns_and_advantage(self, last_cost_values: th.Tensor, dones: np.ndarray) -> None:
        """Cost GAE with ``cost_gamma`` and ``cost_gae_lambda``; ``cost_returns`` is the TD(λ) target."""
        last = last_cost_values.detach().cpu().numpy().reshape(self.cost_values.shape[1:])
        self.cost_advantages = compute_gae(
            self.costs, self.cost_values, self.episode_starts, last, dones, self.cost_gamma, self.cost_gae_lambda
        )
        self.cost_returns = self.cost_advantages + self.cost_values

    def normalize_advantages(self, reward_mode: AdvNorm = "standardize", cost_mode: AdvNorm = "center") -> None:
        """Normalise both advantage streams once over the whole rollout (call after both GAEs, before ``get``)."""
        self.advantages = normalize_array(self.advantages, reward_mode).astype(np.float32, copy=False)
        self.cost_advantages = normalize_array(self.cost_advantages, cost_mode, self.n_costs > 1).astype(
            np.float32, copy=False
        )

    def get(self, batch_size: int | None = None) -> Generator:
        assert self.full, "The rollout buffer is not full: collect a rollout before sampling from it."
        if not self.generator_ready:
            # SB3's get() flattens only its own hard-coded names; flatten ours the same way first.
            for name in self._COST_TENSOR_NAMES:
                self.__dict__[name] = self.swap_and_flatten(self.__dict__[name])  # type: ignore[attr-defined]
        yield from super().get(batch_size)  # type: ignore[misc]

    def _cost_fields(self, batch_inds: np.ndarray) -> tuple[th.Tensor, th.Tensor, th.Tensor]:
        """The batch's cost values, advantages and returns: ``(batch,)`` for one constraint, else ``(batch, k)``."""
        to_torch = self.to_torch  # type: ignore[attr-defined]
        if self.n_costs == 1:
            return (
                to_torch(self.cost_values[batch_inds].flatten()),
                to_torch(self.cost_advantages[batch_inds].flatten()),
                to_torch(self.cost_returns[batch_inds].flatten()),
            )
        shape = (len(batch_inds), self.n_costs)
        return (
            to_torch(self.cost_values[batch_inds].reshape(shape)),
            to_torch(self.cost_advantages[batch_inds].reshape(shape)),
            to_torch(self.cost_returns[batch_inds].reshape(shape)),
        )


class CostRolloutBuffer(_CostBufferMixin, RolloutBuffer):
    """``RolloutBuffer`` with costs and cost GAE.

    :param buffer_size: Number of steps per env (``n_steps``)
    :param observation_space: Observation space
    :param action_space: Action space
    :param device: PyTorch device
    :param gae_lambda: GAE λ of the reward stream
    :param gamma: Discount of the reward stream
    :param n_envs: Number of parallel environments
    :param cost_gamma: Discount of the cost stream (None: ``gamma``)
    :param cost_gae_lambda: GAE λ of the cost stream (None: ``gae_lambda``)
    :param n_costs: the number of constraints k; with k > 1 every cost array (and sample field) has a trailing
        axis of k, and the cost GAE and normalisation run per constraint
    """

    def _get_samples(self, batch_inds: np.ndarray, env: VecNormalize | None = None) -> CostRolloutBufferSamples:  # type: ignore[override]
        base = super()._get_samples(batch_inds, env)
        return CostRolloutBufferSamples(*base, *self._cost_fields(batch_inds))


class CostDictRolloutBuffer(_CostBufferMixin, DictRolloutBuffer):
    """``DictRolloutBuffer`` with costs and cost GAE (same parameters as ``CostRolloutBuffer``)."""

    def _get_samples(  # type: ignore[override]
        self, batch_inds: np.ndarray, env: VecNormalize | None = None
    ) -> CostDictRolloutBufferSamples:
        base = super()._get_samples(batch_inds, env)
        return CostDictRolloutBufferSamples(*base, *self._cost_fields(batch_inds))


#: the ``rollout_buffer_class`` a safe algorithm accepts (None: chosen from the observation space)
CostBufferClass = type[CostRolloutBuffer] | type[CostDictRolloutBuffer]
