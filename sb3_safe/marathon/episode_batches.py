"""Optional exact-episode batches: every update holds the data of ``N`` finished episodes, as in the TRPO of
"Learning to Run a Marathon" (its §2.2 and Table 1: batch sizes in episodes; see ``docs/marathon.rst``).

In SB3's default ("fixed-steps") mode a rollout always has ``n_steps * n_envs`` transitions, so while episodes are
short a batch holds many more than N of them. :class:`EpisodeBatchMixin` stops SB3's own rollout loop
(``OnPolicyAlgorithm.collect_rollouts``, reused unchanged) as soon as N episodes have ended, or at the buffer
capacity, and :class:`VariableRolloutBuffer` shrinks to the steps collected before the advantages are computed.
``n_steps`` becomes the *capacity* per env. The curricula set ``model.episodes_per_batch`` to the schedule's N
whenever the state changes.

- ``n_envs=1`` (the reference): a batch is exactly N whole episodes, each starting fresh; if the capacity cuts a
  batch, the next one starts on a fresh episode.
- ``n_envs>1`` (faster: one batched policy forward for all envs): a batch ends at the step where the N-th episode
  (counted over all envs) ends; the episodes still running continue into the next batch, as in SB3's fixed-steps
  mode. A batch then holds N finished episodes (some begun in the previous batch) plus the unfinished parts of the
  others: on average ``N x mean episode length`` steps, like the reference.

Only a plain ``RolloutBuffer`` (Box/Discrete observations) is supported; the cost buffers of the sb3-safe
algorithms are not covered.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th
from sb3_contrib import TRPO
from stable_baselines3 import A2C, PPO
from stable_baselines3.common.buffers import RolloutBuffer
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecEnv

_BUFFER_FIELDS = ("observations", "actions", "rewards", "returns", "episode_starts", "values", "log_probs", "advantages")


class VariableRolloutBuffer(RolloutBuffer):
    """A ``RolloutBuffer`` that can be closed early: :meth:`finalize` shrinks it to the steps actually collected.

    ``buffer_size`` given at construction is the capacity (steps per env); :meth:`reset` restores it for the next
    rollout. :meth:`compute_returns_and_advantage` finalizes a buffer that is not full, so SB3's rollout loop can
    end early without knowing about it.
    """

    def __init__(self, buffer_size: int, *args: Any, **kwargs: Any) -> None:
        self.capacity = int(buffer_size)
        super().__init__(buffer_size, *args, **kwargs)

    def reset(self) -> None:
        """Back to full capacity, empty."""
        self.buffer_size = self.capacity
        super().reset()

    def finalize(self, pos: int) -> None:
        """Keep the first ``pos`` steps and mark the buffer full (``compute_returns_and_advantage`` and ``get`` then
        work on exactly those steps)."""
        if not 1 <= pos <= self.capacity:
            raise ValueError(f"finalize(pos) needs 1 <= pos <= capacity={self.capacity}, got {pos}")
        if pos != self.pos:
            raise ValueError(f"finalize({pos}) but {self.pos} steps were added")
        for name in _BUFFER_FIELDS:
            setattr(self, name, getattr(self, name)[:pos])
        self.buffer_size = pos
        self.pos = pos
        self.full = True

    def compute_returns_and_advantage(self, last_values: th.Tensor, dones: np.ndarray) -> None:
        """GAE over the steps collected (the buffer is finalized first if the rollout ended before capacity)."""
        if not self.full:
            self.finalize(self.pos)
        super().compute_returns_and_advantage(last_values, dones)


class _EpisodeQuota:
    """Stands in for ``n_rollout_steps`` in SB3's loop ``while n_steps < n_rollout_steps``.

    ``n_steps < quota`` is evaluated by Python as ``quota.__gt__(n_steps)`` (``int`` does not know this type). It is
    true while fewer than ``n_episodes`` episodes have ended and fewer than ``capacity`` steps were taken. SB3 sets
    ``model._last_episode_starts = dones`` at the end of every loop step, so the check before the next step counts the
    episodes that just ended. ``n_rollout_steps`` is used nowhere else in the loop (SB3 2.x).
    """

    def __init__(self, model: Any, capacity: int, n_episodes: int) -> None:
        self.model = model
        self.capacity = int(capacity)
        self.n_episodes = int(n_episodes)
        self.n_finished = 0
        self._counted_steps = 0

    def __gt__(self, n_steps: int) -> bool:
        if n_steps > self._counted_steps:
            self.n_finished += int(np.sum(self.model._last_episode_starts))
            self._counted_steps = n_steps
        return n_steps < self.capacity and self.n_finished < self.n_episodes

    def __int__(self) -> int:
        return self.capacity


class EpisodeBatchMixin:
    """Collect ``episodes_per_batch`` finished episodes per update; mix in before the on-policy algorithm class.

    ``n_steps`` is the buffer capacity per env: a batch also ends at capacity. See the module docstring for what a
    batch holds with one and with several envs.

    :param episodes_per_batch: N, episodes per update (the curricula overwrite it with their schedule's N)
    """

    # provided by the on-policy algorithm this is mixed into
    n_envs: int
    _last_obs: Any
    _last_episode_starts: np.ndarray | None

    def __init__(self, *args: Any, episodes_per_batch: int = 20, **kwargs: Any) -> None:
        if episodes_per_batch < 1:
            raise ValueError(f"episodes_per_batch must be >= 1, got {episodes_per_batch}")
        buffer_class = kwargs.get("rollout_buffer_class") or VariableRolloutBuffer
        if not issubclass(buffer_class, VariableRolloutBuffer):
            raise TypeError(f"rollout_buffer_class must subclass VariableRolloutBuffer, got {buffer_class}")
        kwargs["rollout_buffer_class"] = buffer_class
        self.episodes_per_batch = int(episodes_per_batch)
        super().__init__(*args, **kwargs)

    def collect_rollouts(
        self, env: VecEnv, callback: BaseCallback, rollout_buffer: RolloutBuffer, n_rollout_steps: int
    ) -> bool:
        """SB3's ``collect_rollouts``, stopped after ``episodes_per_batch`` episodes or at the buffer capacity.

        ``n_rollout_steps`` (SB3 passes ``n_steps``) is replaced by the capacity of ``rollout_buffer``.
        Returns False if a callback asked to stop training.
        """
        if not isinstance(rollout_buffer, VariableRolloutBuffer):
            raise TypeError("EpisodeBatchMixin needs a VariableRolloutBuffer")
        if self.n_envs == 1 and self._last_episode_starts is not None and not self._last_episode_starts.all():
            # the previous batch was cut at capacity: start this one on a fresh episode, as the reference does
            self._last_obs = env.reset()
            self._last_episode_starts = np.ones((env.num_envs,), dtype=bool)
        quota = _EpisodeQuota(self, rollout_buffer.capacity, self.episodes_per_batch)
        return super().collect_rollouts(env, callback, rollout_buffer, quota)  # type: ignore[misc, arg-type]


class EpisodeBatchPPO(EpisodeBatchMixin, PPO):
    """SB3 PPO with exact episode batches (see :class:`EpisodeBatchMixin`)."""


class EpisodeBatchA2C(EpisodeBatchMixin, A2C):
    """SB3 A2C with exact episode batches (see :class:`EpisodeBatchMixin`)."""


class EpisodeBatchTRPO(EpisodeBatchMixin, TRPO):
    """sb3-contrib TRPO with exact episode batches (see :class:`EpisodeBatchMixin`), the reference's algorithm."""
