"""Optional exact-episode batches (curricula.md §5.6, ``batch_mode="episodes"``): every update holds exactly N episodes.

In fixed-steps mode (the default) an SB3 rollout always has ``n_steps * n_envs`` transitions, so while episodes
are short a batch holds more than N of them. The reference TRPO code instead collects exactly N episodes per
update (at most ``N * L`` steps). :class:`EpisodeBatchMixin` reproduces that for single-env on-policy algorithms:
``n_steps`` becomes the buffer *capacity* (use ``max N * L``, 20000 for the paper's schedules), collection stops
when the N-th episode ends (or at capacity), and :class:`VariableRolloutBuffer` shrinks to the steps collected
before GAE. The curricula set ``model.episodes_per_batch`` to the schedule's N whenever the state changes.

Only ``n_envs=1`` and Box/Discrete observation spaces of a plain ``RolloutBuffer`` are supported; the cost buffers
of the sb3-safe algorithms are not covered.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from sb3_contrib import TRPO
from stable_baselines3 import A2C, PPO
from stable_baselines3.common.buffers import RolloutBuffer
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.utils import obs_as_tensor
from stable_baselines3.common.vec_env import VecEnv

_BUFFER_FIELDS = ("observations", "actions", "rewards", "returns", "episode_starts", "values", "log_probs", "advantages")


class VariableRolloutBuffer(RolloutBuffer):
    """A ``RolloutBuffer`` that can be closed early: :meth:`finalize` shrinks it to the steps actually collected.

    ``buffer_size`` given at construction is the capacity; :meth:`reset` restores it for the next rollout.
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


class EpisodeBatchMixin:
    """Collect exactly ``episodes_per_batch`` episodes per update (single env); mix in before the algorithm class.

    :param episodes_per_batch: N, episodes per update (the curricula overwrite it with their schedule's N)
    ``n_steps`` is the buffer capacity: a batch ends early at capacity (then the next batch starts on a fresh episode).
    """

    # provided by the on-policy algorithm this is mixed into
    policy: Any
    n_envs: int
    num_timesteps: int
    gamma: float
    device: th.device
    action_space: spaces.Space
    use_sde: bool
    sde_sample_freq: int
    _last_obs: Any
    _last_episode_starts: np.ndarray

    def __init__(self, *args: Any, episodes_per_batch: int = 20, **kwargs: Any) -> None:
        if episodes_per_batch < 1:
            raise ValueError(f"episodes_per_batch must be >= 1, got {episodes_per_batch}")
        buffer_class = kwargs.get("rollout_buffer_class") or VariableRolloutBuffer
        if not issubclass(buffer_class, VariableRolloutBuffer):
            raise TypeError(f"rollout_buffer_class must subclass VariableRolloutBuffer, got {buffer_class}")
        kwargs["rollout_buffer_class"] = buffer_class
        self.episodes_per_batch = int(episodes_per_batch)
        super().__init__(*args, **kwargs)

    def _setup_model(self) -> None:
        super()._setup_model()  # type: ignore[misc]
        if self.n_envs != 1:
            raise ValueError(f"exact episode batches need n_envs=1 (the reference collects one env), got {self.n_envs}")

    def _env_actions(self, actions: np.ndarray) -> np.ndarray:
        """Actions as the env takes them: unsquashed or clipped to a Box action space."""
        if not isinstance(self.action_space, spaces.Box):
            return actions
        if self.policy.squash_output:
            return self.policy.unscale_action(actions)
        return np.clip(actions, self.action_space.low, self.action_space.high)

    def _bootstrap_timeouts(self, rewards: np.ndarray, dones: np.ndarray, infos: list[dict[str, Any]]) -> np.ndarray:
        """Add ``gamma * V(terminal_obs)`` to the reward of episodes cut by a time limit (SB3's timeout handling)."""
        for index, done in enumerate(dones):
            info = infos[index]
            if done and info.get("TimeLimit.truncated", False) and info.get("terminal_observation") is not None:
                terminal_obs = self.policy.obs_to_tensor(info["terminal_observation"])[0]
                with th.no_grad():
                    rewards[index] += self.gamma * self.policy.predict_values(terminal_obs)[0].item()
        return rewards

    def collect_rollouts(
        self, env: VecEnv, callback: BaseCallback, rollout_buffer: RolloutBuffer, n_rollout_steps: int
    ) -> bool:
        """Fill ``rollout_buffer`` with exactly ``episodes_per_batch`` episodes, or until its capacity.

        ``n_rollout_steps`` (SB3 passes ``n_steps``) is ignored: the buffer capacity bounds the batch.
        Returns False if a callback asked to stop training.
        """
        if not isinstance(rollout_buffer, VariableRolloutBuffer):
            raise TypeError("EpisodeBatchMixin needs a VariableRolloutBuffer")
        assert self._last_obs is not None, "no previous observation was provided"
        self.policy.set_training_mode(False)
        if not self._last_episode_starts.all():
            # the previous batch was cut at capacity: start this one on a fresh episode, as the reference does
            self._last_obs = env.reset()
            self._last_episode_starts = np.ones((env.num_envs,), dtype=bool)
        rollout_buffer.reset()
        if self.use_sde:
            self.policy.reset_noise(env.num_envs)
        callback.on_rollout_start()

        n_collected, n_finished = 0, 0
        dones = np.zeros((env.num_envs,), dtype=bool)
        new_obs = self._last_obs
        while n_finished < self.episodes_per_batch and n_collected < rollout_buffer.capacity:
            if self.use_sde and self.sde_sample_freq > 0 and n_collected % self.sde_sample_freq == 0:
                self.policy.reset_noise(env.num_envs)
            with th.no_grad():
                actions, values, log_probs = self.policy(obs_as_tensor(self._last_obs, self.device))
            actions = actions.cpu().numpy()
            new_obs, rewards, dones, infos = env.step(self._env_actions(actions))
            self.num_timesteps += env.num_envs
            callback.update_locals(locals())
            if not callback.on_step():
                return False
            self._update_info_buffer(infos, dones)  # type: ignore[attr-defined]
            n_collected += 1
            n_finished += int(dones.sum())
            if isinstance(self.action_space, spaces.Discrete):
                actions = actions.reshape(-1, 1)
            rewards = self._bootstrap_timeouts(rewards, dones, infos)
            rollout_buffer.add(self._last_obs, actions, rewards, self._last_episode_starts, values, log_probs)
            self._last_obs = new_obs
            self._last_episode_starts = dones

        rollout_buffer.finalize(n_collected)
        with th.no_grad():
            last_values = self.policy.predict_values(obs_as_tensor(new_obs, self.device))
        rollout_buffer.compute_returns_and_advantage(last_values=last_values, dones=dones)
        callback.update_locals(locals())
        callback.on_rollout_end()
        return True


class EpisodeBatchPPO(EpisodeBatchMixin, PPO):
    """SB3 PPO with exact episode batches (see :class:`EpisodeBatchMixin`)."""


class EpisodeBatchA2C(EpisodeBatchMixin, A2C):
    """SB3 A2C with exact episode batches (see :class:`EpisodeBatchMixin`)."""


class EpisodeBatchTRPO(EpisodeBatchMixin, TRPO):
    """sb3-contrib TRPO with exact episode batches (see :class:`EpisodeBatchMixin`), the reference's algorithm."""
