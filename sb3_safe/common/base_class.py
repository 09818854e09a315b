"""``SafeAlgorithmMixin``: what every sb3-safe algorithm adds to SB3's ``BaseAlgorithm``, on- or off-policy.

:class:`~sb3_safe.common.on_policy_algorithm.SafeOnPolicyAlgorithm` (on SB3's ``OnPolicyAlgorithm``) and
:class:`~sb3_safe.common.off_policy_algorithm.SafeOffPolicyMixin` (before SB3's SAC, TD3 and DDPG) share through it:
the cost settings (``cost_limit``, ``cost_gamma``, ``cost_info_key``), the window of finished episodes' costs
(``rollout/ep_cost_mean``), the penalty state saved with the model, and checkpoints that record the class that saved
them, so that ``load`` with another class, a damaged file or an env with other spaces fails with a clear message
(:mod:`sb3_safe.common.checkpoint`).
"""

from __future__ import annotations

import zipfile
from collections import deque
from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.type_aliases import MaybeCallback
from stable_baselines3.common.utils import safe_mean

from sb3_safe.common.checkpoint import CHECKPOINT_KEY, check_loadable, check_spaces, read_checkpoint_data
from sb3_safe.common.costs import check_cost_limit
from sb3_safe.common.penalty_state import PenaltyState


class SafeAlgorithmMixin:
    """Cost settings, episode costs, penalty state and class-checked checkpoints; placed before the SB3 class.

    The algorithm's ``__init__`` calls :meth:`_set_cost_parameters` after SB3's; its ``_setup_model`` calls
    :meth:`_drop_checkpoint_key` before SB3's and stores :meth:`_setup_penalty_state`'s module as
    ``penalty_state``.
    """

    penalty_state: PenaltyState
    policy_kwargs: dict[str, Any]
    ep_cost_buffer: deque[float] | None
    _ep_cost_running: np.ndarray | None

    def _set_cost_parameters(self, cost_limit: float, cost_gamma: float | None, cost_info_key: str) -> None:
        """Store the cost settings (the limit checked) and start with no episode costs."""
        self.cost_limit = check_cost_limit(cost_limit)
        self.cost_gamma = cost_gamma
        self.cost_info_key = cost_info_key
        self.ep_cost_buffer = None
        self._ep_cost_running = None

    def _drop_checkpoint_key(self) -> None:
        """Remove the class name a saved zip records (``load`` checked it; the policy must not see it)."""
        self.policy_kwargs = {k: v for k, v in self.policy_kwargs.items() if k != CHECKPOINT_KEY}

    # ------------------------------------------------------------------------------------------
    # Episode costs
    # ------------------------------------------------------------------------------------------
    def _setup_learn(
        self,
        total_timesteps: int,
        callback: MaybeCallback = None,
        reset_num_timesteps: bool = True,
        tb_log_name: str = "run",
        progress_bar: bool = False,
    ) -> tuple[int, BaseCallback]:
        """SB3's, then a new window of episode costs when the step count restarts, and new running sums
        (:meth:`_reset_running_costs`) when the env restarts its episodes or the number of envs changed."""
        env_will_reset = reset_num_timesteps or self._last_obs is None  # type: ignore[attr-defined]
        result = super()._setup_learn(total_timesteps, callback, reset_num_timesteps, tb_log_name, progress_bar)  # type: ignore[misc]
        if self.ep_cost_buffer is None or reset_num_timesteps:
            self.ep_cost_buffer = deque(maxlen=self._stats_window_size)  # type: ignore[attr-defined]
        if env_will_reset or self._ep_cost_running is None or self._ep_cost_running.shape != (self.n_envs,):  # type: ignore[attr-defined]
            self._reset_running_costs()
        return result

    def _reset_running_costs(self) -> None:
        """The running cost sums of the episodes under way, one per env, at 0."""
        self._ep_cost_running = np.zeros(self.n_envs, dtype=np.float64)  # type: ignore[attr-defined]

    def _record_ep_cost_mean(self) -> None:
        """Log ``rollout/ep_cost_mean``, the mean cost of the last ``stats_window_size`` episodes (before SB3 dumps)."""
        if self.ep_cost_buffer:
            self.logger.record("rollout/ep_cost_mean", safe_mean(list(self.ep_cost_buffer)))  # type: ignore[attr-defined]

    # ------------------------------------------------------------------------------------------
    # Save and load
    # ------------------------------------------------------------------------------------------
    def _penalty_state_save_params(self) -> list[str]:
        """The penalty state's entries of ``_get_torch_save_params``: the module, and its optimizer when it has one."""
        names = ["penalty_state"]
        if self.penalty_state.optimizer is not None:
            names.append("penalty_state.optimizer")
        return names

    def save(self, path: Any, exclude: Any = None, include: Any = None) -> None:
        """SB3's ``save``; the zip also records this class's name (``policy_kwargs[CHECKPOINT_KEY]``), so that
        ``load`` with another class fails with a clear message (``sb3_safe.common.checkpoint``). An off-policy
        algorithm's replay buffer is saved by ``save_replay_buffer``."""
        policy_kwargs = self.policy_kwargs
        self.policy_kwargs = {**policy_kwargs, CHECKPOINT_KEY: type(self).__name__}
        try:
            super().save(path, exclude, include)  # type: ignore[misc]
        finally:
            self.policy_kwargs = policy_kwargs

    @classmethod
    def load(cls, path: Any, env: Any = None, device: th.device | str = "auto", *args: Any, **kwargs: Any):  # type: ignore[no-untyped-def]
        """SB3's ``load``, refusing with a clear message a file that is truncated or not a saved model, a
        checkpoint of another class (PPOLag's loaded as P2BPO, SB3 PPO's loaded as PPOLag), and an env whose
        spaces differ from the training env's."""
        data = read_checkpoint_data(path, cls.__name__)
        check_loadable(data, cls, path)
        if env is not None:
            check_spaces(data, env, cls, path)
        if "policy_kwargs" in kwargs:  # SB3 compares them with the stored ones, which carry the class name
            kwargs["policy_kwargs"] = {**kwargs["policy_kwargs"], CHECKPOINT_KEY: data["policy_kwargs"][CHECKPOINT_KEY]}
        try:
            return super().load(path, env, device, *args, **kwargs)  # type: ignore[misc]
        except (KeyError, RuntimeError, EOFError, zipfile.BadZipFile) as error:
            raise ValueError(
                f"Could not load {cls.__name__} from {path!s}: a part of the file is damaged or from another version "
                f"({type(error).__name__}: {error}). Pick another checkpoint."
            ) from error
