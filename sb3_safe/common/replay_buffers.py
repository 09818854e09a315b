"""Replay buffers that also store the per-step cost: SB3's ``ReplayBuffer``, ``DictReplayBuffer`` and
``HerReplayBuffer`` with a ``costs`` array beside ``rewards`` (``docs/algorithms/off_policy.rst``).

``add`` reads the cost from ``infos[i][cost_info_key]`` (``sb3_safe.common.costs.extract_costs``, with its errors),
so SB3's ``OffPolicyAlgorithm._store_transition`` fills the buffers unchanged. A sample is SB3's sample with a
``costs`` field appended. HER relabels the goal and recomputes the reward with ``env.compute_reward``; a relabelled
transition keeps the cost the env reported, since a cost depends on the state reached, not on the goal.

SB3 draws the env index of each sampled transition inside its sampling methods; the cost of the same
transition is read by drawing the same indices again from the same state of numpy's global generator, which is
then set back to where SB3's sampling left it (so a run draws exactly the numbers SB3's buffer draws).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import DictReplayBuffer, ReplayBuffer
from stable_baselines3.common.type_aliases import TensorDict
from stable_baselines3.common.vec_env import VecNormalize
from stable_baselines3.her.her_replay_buffer import HerReplayBuffer

from sb3_safe.common.costs import CostKey, MissingCostError, extract_costs


class CostReplayBufferSamples(NamedTuple):
    """SB3's ``ReplayBufferSamples`` with the per-step cost (shape ``(batch, 1)``) appended."""

    observations: th.Tensor
    actions: th.Tensor
    next_observations: th.Tensor
    dones: th.Tensor
    rewards: th.Tensor
    discounts: th.Tensor | None
    costs: th.Tensor


class CostDictReplayBufferSamples(NamedTuple):
    """SB3's ``DictReplayBufferSamples`` with the per-step cost (shape ``(batch, 1)``) appended."""

    observations: TensorDict
    actions: th.Tensor
    next_observations: TensorDict
    dones: th.Tensor
    rewards: th.Tensor
    discounts: th.Tensor | None
    costs: th.Tensor


class CostReplayBufferMixin:
    """The cost array and its bookkeeping, placed before an SB3 replay buffer class (as sb3-contrib's maskable
    buffers do for rollout buffers).

    :param cost_info_key: the ``info`` key holding the per-step cost (or, with k constraints, a vector of k costs;
        or a list of k keys)
    :param n_costs: the number of constraints k: the costs array and the samples' ``costs`` get k columns
    """

    costs: np.ndarray
    #: k, the number of constraints (the class default: a buffer pickled before several constraints has one)
    n_costs: int = 1
    buffer_size: int
    n_envs: int
    pos: int
    #: added to the missing-cost message (HER says why the cost cannot be relabelled)
    missing_cost_hint: str = ""

    def __init__(self, *args: Any, cost_info_key: CostKey = "cost", n_costs: int = 1, **kwargs: Any):
        super().__init__(*args, **kwargs)
        self.cost_info_key = cost_info_key
        self.n_costs = int(n_costs)
        shape = (self.buffer_size, self.n_envs) if self.n_costs == 1 else (self.buffer_size, self.n_envs, self.n_costs)
        self.costs = np.zeros(shape, dtype=np.float32)

    def add(
        self, obs: Any, next_obs: Any, action: np.ndarray, reward: np.ndarray, done: np.ndarray, infos: list[dict[str, Any]]
    ) -> None:  # type: ignore[override]
        """SB3's ``add``; the cost is read from ``infos`` first, so a bad cost stores nothing."""
        try:
            costs = extract_costs(infos, self.cost_info_key, n_costs=self.n_costs)
        except MissingCostError as error:
            raise MissingCostError(f"{error}{self.missing_cost_hint}") from None
        self.costs[self.pos] = costs
        super().add(obs, next_obs, action, reward, done, infos)  # type: ignore[misc]

    @property
    def last_costs(self) -> np.ndarray:
        """The costs of the transition added last, one per env."""
        return self.costs[(self.pos - 1) % self.buffer_size]

    def _env_indices(self, n: int) -> np.ndarray:
        """The env indices SB3's ``_get_samples`` draws next (numpy's global generator is left untouched)."""
        if self.n_envs == 1:
            return np.zeros(n, dtype=np.int64)
        state = np.random.get_state()
        env_indices = np.random.randint(0, high=self.n_envs, size=(n,))
        np.random.set_state(state)
        return env_indices

    def _cost_tensor(self, costs: np.ndarray) -> th.Tensor:
        """The sampled costs as ``(batch, 1)``, or ``(batch, k)`` with k constraints."""
        return self.to_torch(costs.reshape(-1, self.n_costs))  # type: ignore[attr-defined]


class CostReplayBuffer(CostReplayBufferMixin, ReplayBuffer):
    """SB3's ``ReplayBuffer`` that also stores the per-step cost; samples are :class:`CostReplayBufferSamples`."""

    def _get_samples(self, batch_inds: np.ndarray, env: VecNormalize | None = None) -> CostReplayBufferSamples:  # type: ignore[override]
        env_indices = self._env_indices(len(batch_inds))
        samples = super()._get_samples(batch_inds, env)
        return CostReplayBufferSamples(*samples, costs=self._cost_tensor(self.costs[batch_inds, env_indices]))


class CostDictReplayBuffer(CostReplayBufferMixin, DictReplayBuffer):
    """SB3's ``DictReplayBuffer`` that also stores the per-step cost; samples are :class:`CostDictReplayBufferSamples`."""

    def _get_samples(self, batch_inds: np.ndarray, env: VecNormalize | None = None) -> CostDictReplayBufferSamples:  # type: ignore[override]
        env_indices = self._env_indices(len(batch_inds))
        samples = super()._get_samples(batch_inds, env)
        return CostDictReplayBufferSamples(*samples, costs=self._cost_tensor(self.costs[batch_inds, env_indices]))


class CostHerReplayBuffer(CostReplayBufferMixin, HerReplayBuffer):
    """SB3's ``HerReplayBuffer`` that also stores the per-step cost; samples are :class:`CostDictReplayBufferSamples`.

    A relabelled ("virtual") transition gets a new goal and the reward ``env.compute_reward`` gives for it; its cost
    is the cost stored with the transition, because the cost depends on the state reached, not on the goal.
    """

    missing_cost_hint = (
        " With HerReplayBuffer the env must still report the cost of every step: HER relabels the goal and recomputes "
        "the reward, but a relabelled transition keeps the cost the env reported (a cost depends on the state "
        "reached, not on the goal), so there is nothing to relabel it from."
    )

    def sample(self, batch_size: int, env: VecNormalize | None = None) -> CostDictReplayBufferSamples:  # type: ignore[override]
        state = np.random.get_state()
        samples = super().sample(batch_size, env)
        after = np.random.get_state()
        # SB3's draw of the transitions: the first random numbers of its sample()
        np.random.set_state(state)
        sampled = np.random.choice(np.flatnonzero(self.ep_length > 0), size=batch_size, replace=True)
        np.random.set_state(after)
        batch_indices, env_indices = np.unravel_index(sampled, self.ep_length.shape)
        n_virtual = int(self.her_ratio * batch_size)
        order = np.r_[n_virtual:batch_size, 0:n_virtual]  # SB3 concatenates the real samples, then the virtual ones
        costs = self.costs[batch_indices[order], env_indices[order]]
        return CostDictReplayBufferSamples(*samples, costs=self._cost_tensor(costs))


#: SB3's buffer classes and the cost buffers that replace them
_COST_BUFFERS: dict[type[ReplayBuffer], type[ReplayBuffer]] = {
    ReplayBuffer: CostReplayBuffer,
    DictReplayBuffer: CostDictReplayBuffer,
    HerReplayBuffer: CostHerReplayBuffer,
}


def cost_replay_buffer_class(buffer_class: type[ReplayBuffer] | None, observation_space: spaces.Space) -> type[ReplayBuffer]:
    """The cost buffer to use for ``replay_buffer_class``: None picks one from the observation space, SB3's
    ``ReplayBuffer``/``DictReplayBuffer``/``HerReplayBuffer`` become their cost versions, a cost buffer stays.

    :raises TypeError: for another buffer class, which would not store the costs
    """
    if buffer_class is None:
        return CostDictReplayBuffer if isinstance(observation_space, spaces.Dict) else CostReplayBuffer
    if issubclass(buffer_class, CostReplayBufferMixin):
        return buffer_class
    if buffer_class in _COST_BUFFERS:
        return _COST_BUFFERS[buffer_class]
    raise TypeError(
        f"replay_buffer_class={buffer_class.__name__} does not store costs: a safe off-policy algorithm needs "
        "SB3's ReplayBuffer, DictReplayBuffer or HerReplayBuffer (replaced by their cost versions) or a subclass of "
        "sb3_safe.common.replay_buffers.CostReplayBufferMixin (e.g. CostReplayBuffer)."
    )
