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
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.type_aliases import MaybeCallback
from stable_baselines3.common.utils import safe_mean

from sb3_safe.common.checkpoint import CHECKPOINT_KEY, check_loadable, check_spaces, read_checkpoint_data
from sb3_safe.common.costs import CostKey, check_cost_limits
from sb3_safe.common.penalty_state import PenaltyState


class SafeAlgorithmMixin:
    """Cost settings, episode costs, penalty state and class-checked checkpoints; placed before the SB3 class.

    The algorithm's ``__init__`` calls :meth:`_set_cost_parameters` after SB3's; its ``_setup_model`` calls
    :meth:`_drop_checkpoint_key` before SB3's and stores :meth:`_setup_penalty_state`'s module as
    ``penalty_state``.
    """

    penalty_state: PenaltyState
    policy_kwargs: dict[str, Any]
    #: the finished episodes' costs: floats, or arrays of k costs with k constraints
    ep_cost_buffer: deque[Any] | None
    _ep_cost_running: np.ndarray | None

    def _set_cost_parameters(
        self, cost_limit: float | Sequence[float], cost_gamma: float | None, cost_info_key: CostKey
    ) -> None:
        """Store the cost settings (the limits checked) and start with no episode costs.

        One limit (a number, or a list of one) is one constraint: ``cost_limit`` is that float, and no cost array
        has a constraint axis. A list of k > 1 limits is k constraints (``docs/algorithms/constraints.rst``):
        ``cost_limit`` is the list of floats, and the cost arrays carry a trailing axis of k.
        """
        limits = check_cost_limits(cost_limit)
        #: a float for one constraint (a list of one limit included), else the list of k floats
        self.cost_limit: float | list[float] = float(limits[0]) if len(limits) == 1 else [float(v) for v in limits]
        if not isinstance(cost_info_key, str):
            keys = list(cost_info_key)
            if len(keys) != self.n_costs or not all(isinstance(key, str) for key in keys):
                raise ValueError(
                    f"cost_info_key is a list of {len(keys)} info keys {keys!r} but cost_limit has {self.n_costs} "
                    "limit(s): give one key (a string) per limit, or one key whose info value is the vector of costs."
                )
            cost_info_key = keys[0] if self.n_costs == 1 else keys
        self.cost_gamma = cost_gamma
        self.cost_info_key = cost_info_key
        self.ep_cost_buffer = None
        self._ep_cost_running = None

    @property
    def n_costs(self) -> int:
        """k, the number of constraints (of limits in ``cost_limit``)."""
        return len(self.cost_limit) if isinstance(self.cost_limit, list) else 1

    @property
    def cost_limits(self) -> np.ndarray:
        """The limits as a float64 array of k (one element for one constraint)."""
        return np.asarray(self.cost_limit if isinstance(self.cost_limit, list) else [self.cost_limit], dtype=np.float64)

    @property
    def _single_cost_limit(self) -> float:
        """The limit of an algorithm that takes one constraint (CPO, PCPO, FOCOPS, the off-policy ones)."""
        if isinstance(self.cost_limit, list):
            raise ValueError(f"{type(self).__name__} takes one constraint, but cost_limit is {self.cost_limit}.")
        return self.cost_limit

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
        if env_will_reset or self._ep_cost_running is None or self._ep_cost_running.shape != self._cost_shape(self.n_envs):  # type: ignore[attr-defined]
            self._reset_running_costs()
        return result

    def _cost_shape(self, *leading: int) -> tuple[int, ...]:
        """The shape of a cost array with these leading axes: no constraint axis for one constraint, else ``k``."""
        return leading if self.n_costs == 1 else (*leading, self.n_costs)

    def _reset_running_costs(self) -> None:
        """The running cost sums of the episodes under way, one per env (and constraint), at 0."""
        self._ep_cost_running = np.zeros(self._cost_shape(self.n_envs), dtype=np.float64)  # type: ignore[attr-defined]

    def _record_ep_cost_mean(self) -> None:
        """Log ``rollout/ep_cost_mean``, the mean cost of the last ``stats_window_size`` episodes (before SB3 dumps);
        with k constraints ``rollout/ep_cost_mean_<i>`` for each, i = 0 .. k-1."""
        if not self.ep_cost_buffer:
            return
        if self.n_costs == 1:
            self.logger.record("rollout/ep_cost_mean", safe_mean(list(self.ep_cost_buffer)))  # type: ignore[attr-defined]
            return
        means = np.mean(np.asarray(self.ep_cost_buffer, dtype=np.float64), axis=0)
        for index, mean in enumerate(means):
            self.logger.record(f"rollout/ep_cost_mean_{index}", float(mean))  # type: ignore[attr-defined]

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
