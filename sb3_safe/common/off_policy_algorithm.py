"""``SafeOffPolicyMixin``: what SACLag, TD3Lag and DDPGLag add to SB3's SAC, TD3 and DDPG (``docs/algorithms/off_policy.rst``).

Placed before the SB3 class (``class SACLag(SafeOffPolicyMixin, SAC)``), it adds: the per-step cost stored in the
replay buffer (``sb3_safe.common.replay_buffers``; SB3's buffer classes are swapped for their cost versions), the
episode costs (``rollout/ep_cost_mean``), the twin cost critic's update and Polyak average, the Lagrange multiplier
(``self.penalty_state``, saved with the model) updated from the episodes that finished since its last update, and
the actor loss's cost term scaled by ``1/(1 + λ)``. Each algorithm's ``train()`` is SB3's with these calls added.

The ``multiplier_*`` parameters are PPOLag's (same names, defaults and meaning): the Lagrangian mix-in
(:class:`~sb3_safe.common.lagrangian.LagrangianMixin`) owns them for on- and off-policy algorithms alike. The cost
settings, the episode-cost window and the class-checked ``save``/``load`` are every safe algorithm's
(:class:`~sb3_safe.common.base_class.SafeAlgorithmMixin`).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any, ClassVar

import numpy as np
import torch as th
from stable_baselines3.common.utils import get_parameters_by_name, polyak_update
from torch.nn import functional as F

from sb3_safe.common.base_class import SafeAlgorithmMixin
from sb3_safe.common.costs import (
    CostCountError,
    CostKey,
    MissingCostError,
    NonFiniteCostError,
    describe_env,
    episode_cost_bound,
)
from sb3_safe.common.lagrangian import LagrangianMixin, MultiplierOptimizer
from sb3_safe.common.penalty_state import PenaltyState, PerConstraintPenalty, PIDLagrangeMultiplier
from sb3_safe.common.replay_buffers import CostReplayBufferMixin, cost_replay_buffer_class

#: keys of ``multiplier_pid``: the arguments of :class:`~sb3_safe.common.penalty_state.PIDLagrangeMultiplier`
PID_KEYS = ("kp", "ki", "kd", "d_delay", "delta_p_ema_alpha", "delta_d_ema_alpha", "sum_norm", "diff_norm")


class SafeOffPolicyMixin(LagrangianMixin, SafeAlgorithmMixin):
    """Costs, cost critic and Lagrange multiplier for an SB3 off-policy algorithm (SAC, TD3, DDPG).

    The parameters are set by :meth:`_init_safe`, called by the algorithm's ``__init__`` after SB3's and before
    ``_setup_model``:

    :param cost_limit: d, the limit on the undiscounted episode cost (a list of k limits for k constraints,
        ``docs/algorithms/constraints.rst``)
    :param cost_gamma: discount of the cost critic (None: ``gamma``)
    :param cost_info_key: the ``info`` key holding the per-step cost
    :param multiplier_init: initial λ
    :param multiplier_lr: learning rate of the multiplier's optimizer
    :param multiplier_optimizer: ``"Adam"`` (steps of about ±multiplier_lr) or ``"SGD"`` (steps ``lr·(J_c − d)``)
    :param multiplier_max: upper bound of λ (None: unbounded)
    :param multiplier_pid: None (λ by gradient ascent) or the gains of a PID Lagrangian (Stooke et al. 2020) as a
        dict with keys among ``kp, ki, kd, d_delay, delta_p_ema_alpha, delta_d_ema_alpha, sum_norm, diff_norm``
        (``PIDLagrangeMultiplier``'s arguments; FSRL's SACL uses ``dict(kp=0.05, ki=0.0005, kd=0.1)``); the
        integral starts at ``multiplier_init`` and ``multiplier_max`` caps λ when no norm mode is on
    """

    #: one cost column, cost-critic output and multiplier per constraint (docs/algorithms/constraints.rst)
    supports_several_costs: ClassVar[bool] = True

    penalty_state: PenaltyState
    replay_buffer: Any
    policy: Any
    # set by SB3's OffPolicyAlgorithm (the class this mix-in goes before)
    policy_kwargs: dict[str, Any]
    replay_buffer_class: Any
    replay_buffer_kwargs: dict[str, Any]
    observation_space: Any
    device: th.device
    cost_critic: Any
    cost_critic_target: Any

    def _init_safe(
        self,
        cost_limit: float | list[float],
        cost_gamma: float | None,
        cost_info_key: CostKey,
        multiplier_init: float,
        multiplier_lr: float,
        multiplier_optimizer: MultiplierOptimizer,
        multiplier_max: float | None,
        multiplier_pid: dict[str, Any] | None,
    ) -> None:
        self._set_cost_parameters(cost_limit, cost_gamma, cost_info_key)
        self._set_multiplier_parameters(multiplier_init, multiplier_lr, multiplier_optimizer, multiplier_max)
        if multiplier_pid is not None:
            unknown = sorted(set(multiplier_pid) - set(PID_KEYS))
            if unknown:
                raise ValueError(f"multiplier_pid has unknown keys {unknown}: use keys among {', '.join(PID_KEYS)}.")
        self.multiplier_pid = multiplier_pid
        self._recent_ep_costs: list[Any] = []  # floats, or arrays of k costs with k constraints

    # ------------------------------------------------------------------------------------------
    # Model set-up
    # ------------------------------------------------------------------------------------------
    def _setup_model(self) -> None:
        self._drop_checkpoint_key()
        n_steps = getattr(self, "n_steps", 1)
        if n_steps > 1:
            raise ValueError(
                f"{type(self).__name__} does not support n-step returns (n_steps={n_steps}): the cost critic "
                "learns from one-step targets. Use n_steps=1."
            )
        self.replay_buffer_class = cost_replay_buffer_class(self.replay_buffer_class, self.observation_space)
        self.replay_buffer_kwargs = {**self.replay_buffer_kwargs, "cost_info_key": self.cost_info_key}
        if self.n_costs > 1:  # k cost columns in the buffer, k outputs per cost head (docs/algorithms/constraints.rst)
            given = self.policy_kwargs.get("n_costs", self.n_costs)
            if given != self.n_costs:
                raise ValueError(
                    f"policy_kwargs n_costs={given!r} but cost_limit has {self.n_costs} limits: the cost critic has one "
                    "output per limit; drop n_costs from policy_kwargs (the algorithm sets it)."
                )
            self.replay_buffer_kwargs["n_costs"] = self.n_costs
            self.policy_kwargs = {**self.policy_kwargs, "n_costs": self.n_costs}
        super()._setup_model()  # type: ignore[misc]
        if not hasattr(self.policy, "cost_critic"):
            raise TypeError(
                f"{type(self).__name__} needs a policy with a cost critic (sb3_safe.common.off_policy_policies), got "
                f"{type(self.policy).__name__}. Use 'MlpPolicy', 'CnnPolicy' or 'MultiInputPolicy'."
            )
        self.cost_critic_batch_norm_stats = get_parameters_by_name(self.cost_critic, ["running_"])
        self.cost_critic_batch_norm_stats_target = get_parameters_by_name(self.cost_critic_target, ["running_"])
        self.penalty_state = self._setup_penalty_state().to(self.device)

    def _create_aliases(self) -> None:
        super()._create_aliases()  # type: ignore[misc]
        self.cost_critic = self.policy.cost_critic
        self.cost_critic_target = self.policy.cost_critic_target

    def _setup_penalty_state(self) -> PenaltyState:  # type: ignore[override]
        """The Lagrangian mix-in's multiplier, or with ``multiplier_pid`` a PID Lagrangian."""
        if self.multiplier_pid is None:
            return super()._setup_penalty_state()
        cap = float("inf") if self.multiplier_max is None else self.multiplier_max
        pids = [
            PIDLagrangeMultiplier(**self.multiplier_pid, init=self.multiplier_init, multiplier_max=cap)
            for _ in range(self.n_costs)
        ]
        return pids[0] if self.n_costs == 1 else PerConstraintPenalty(pids)

    @property
    def cost_discount(self) -> float:
        """γ_c: ``cost_gamma``, or ``gamma`` when it is None."""
        return self.gamma if self.cost_gamma is None else self.cost_gamma  # type: ignore[attr-defined]

    # ------------------------------------------------------------------------------------------
    # Save and load
    # ------------------------------------------------------------------------------------------
    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        state_dicts, variables = super()._get_torch_save_params()  # type: ignore[misc]
        return [*state_dicts, "cost_critic.optimizer", *self._penalty_state_save_params()], variables

    def _excluded_save_params(self) -> list[str]:
        excluded = super()._excluded_save_params()  # type: ignore[misc]
        return [*excluded, "cost_critic", "cost_critic_target", "penalty_state", "_ep_cost_running"]

    def load_replay_buffer(self, path: Any, truncate_last_traj: bool = True) -> None:
        """SB3's ``load_replay_buffer``; the buffer must hold costs (one saved by a safe algorithm)."""
        super().load_replay_buffer(path, truncate_last_traj)  # type: ignore[misc]
        if not isinstance(self.replay_buffer, CostReplayBufferMixin):
            raise TypeError(
                f"{type(self).__name__}.load_replay_buffer: {path!s} holds a {type(self.replay_buffer).__name__} "
                "without costs (saved by SB3's SAC/TD3?); a safe algorithm needs the per-step costs. Load a buffer "
                "saved by a safe off-policy algorithm's save_replay_buffer, or start with an empty one."
            )

    # ------------------------------------------------------------------------------------------
    # Costs of the collected steps
    # ------------------------------------------------------------------------------------------
    def _store_transition(
        self,
        replay_buffer: Any,
        buffer_action: np.ndarray,
        new_obs: Any,
        reward: np.ndarray,
        dones: np.ndarray,
        infos: list[dict[str, Any]],
    ) -> None:
        """SB3's (the cost buffer reads the cost from ``infos``), then the episode costs."""
        try:
            super()._store_transition(replay_buffer, buffer_action, new_obs, reward, dones, infos)  # type: ignore[misc]
        except (MissingCostError, NonFiniteCostError, CostCountError) as error:
            where = describe_env(self.env)  # type: ignore[attr-defined]
            raise type(error)(f"{where}, at env step {self.num_timesteps} (num_timesteps): {error}") from None  # type: ignore[attr-defined]
        assert self._ep_cost_running is not None and self.ep_cost_buffer is not None
        self._ep_cost_running += replay_buffer.last_costs
        for index in np.flatnonzero(dones):
            cost = float(self._ep_cost_running[index]) if self.n_costs == 1 else self._ep_cost_running[index].copy()
            self.ep_cost_buffer.append(cost)
            self._recent_ep_costs.append(cost)
            self._ep_cost_running[index] = 0.0

    def dump_logs(self) -> None:
        """SB3's logs plus ``rollout/ep_cost_mean`` (the last ``stats_window_size`` episodes)."""
        self._record_ep_cost_mean()
        super().dump_logs()  # type: ignore[misc]

    def learn(self, total_timesteps: int, callback: Any = None, log_interval: int = 4, tb_log_name: str | None = None,
              reset_num_timesteps: bool = True, progress_bar: bool = False) -> Any:  # fmt: skip
        """SB3's ``learn``; the tensorboard run is named after the class."""
        return super().learn(  # type: ignore[misc]
            total_timesteps=total_timesteps,
            callback=callback,
            log_interval=log_interval,
            tb_log_name=tb_log_name or type(self).__name__,
            reset_num_timesteps=reset_num_timesteps,
            progress_bar=progress_bar,
        )

    # ------------------------------------------------------------------------------------------
    # The update's pieces (each algorithm's train() calls them)
    # ------------------------------------------------------------------------------------------
    def _start_train(self, optimizers: list[th.optim.Optimizer]) -> float | th.Tensor:
        """The start of ``train()``: training mode, SB3's learning rates for ``optimizers`` and the multiplier's
        step (:meth:`_update_multiplier`); returns λ for this ``train()``."""
        self.policy.set_training_mode(True)
        self._update_learning_rate(optimizers)  # type: ignore[attr-defined]
        return self._update_multiplier()

    def _update_multiplier(self) -> float | th.Tensor:
        """One multiplier step on ``J_c``, the mean cost of the episodes that finished since the last step (none
        finished: no step); logs the multiplier and returns λ for this ``train()`` (k constraints: a tensor of k)."""
        if self.n_costs > 1:
            return self._update_multipliers()
        if self._recent_ep_costs:
            jc = float(episode_cost_bound(self._recent_ep_costs))
            self._recent_ep_costs = []
            self.penalty_state.record_jc(jc)
            for key, value in self.penalty_state.update(jc, self._single_cost_limit).items():
                self.logger.record(f"train/{key}", value)  # type: ignore[attr-defined]
        lam = self.penalty_state.value
        self.logger.record("train/cost_weight", lam)  # type: ignore[attr-defined]
        self.logger.record("train/lagrange_multiplier", lam)  # type: ignore[attr-defined]
        if bool(self.penalty_state.has_jc):
            self.logger.record("train/episode_cost_estimate", float(self.penalty_state.last_jc))  # type: ignore[attr-defined]
        return lam

    def _update_multipliers(self) -> th.Tensor:
        """:meth:`_update_multiplier` with k constraints: ``J_c`` per constraint, one multiplier each, logged with
        the suffix ``_<i>`` (``train/cost_weight`` is their sum)."""
        if self._recent_ep_costs:
            jc = episode_cost_bound(self._recent_ep_costs)
            self._recent_ep_costs = []
            self.penalty_state.record_jc(jc)
            for key, value in self.penalty_state.update(jc, self.cost_limits).items():
                self.logger.record(f"train/{key}", value)  # type: ignore[attr-defined]
        lams = self.penalty_state.values
        for index, lam in enumerate(lams):
            self.logger.record(f"train/cost_weight_{index}", float(lam))  # type: ignore[attr-defined]
            self.logger.record(f"train/lagrange_multiplier_{index}", float(lam))  # type: ignore[attr-defined]
        self.logger.record("train/cost_weight", float(lams.sum()))  # type: ignore[attr-defined]
        if bool(self.penalty_state.has_jc):
            for index, jc_i in enumerate(self.penalty_state.last_jc.tolist()):
                self.logger.record(f"train/episode_cost_estimate_{index}", jc_i)  # type: ignore[attr-defined]
        return th.as_tensor(lams, dtype=th.float32, device=self.device)  # type: ignore[attr-defined]

    @staticmethod
    def _penalty_on(lam: float | th.Tensor) -> bool:
        """Whether the actor's loss has a cost term this update (some λ > 0)."""
        return bool((lam > 0).any()) if isinstance(lam, th.Tensor) else lam > 0.0

    def _min_cost_q(self, observations: Any, actions: th.Tensor) -> th.Tensor:
        """``min_j Q_c,j(s, a)`` over the cost heads: ``(batch,)``, or ``(batch, k)`` with k constraints."""
        heads = self.cost_critic(observations, actions)
        if self.n_costs == 1:
            return th.min(th.cat(heads, dim=1), dim=1)[0]
        return th.min(th.stack(heads, dim=1), dim=1)[0]

    def _train_cost_critic(self, replay_data: Any, next_actions: th.Tensor, loss_scale: float) -> float:
        """One step of the cost critics on ``c + γ_c·(1 − done)·min_j Q_c,targ_j(s', a')`` with the next actions
        the reward target uses (min over the twin heads, as FSRL's SACL); SB3's critic loss, times ``loss_scale``."""
        with th.no_grad():
            heads = self.cost_critic_target(replay_data.next_observations, next_actions)
            if self.n_costs == 1:
                next_q, _ = th.min(th.cat(heads, dim=1), dim=1, keepdim=True)
            else:  # (batch, heads, k): the min over the heads, per constraint
                next_q, _ = th.min(th.stack(heads, dim=1), dim=1)
            target = replay_data.costs + (1 - replay_data.dones) * self.cost_discount * next_q
        current = self.cost_critic(replay_data.observations, replay_data.actions)
        loss = loss_scale * sum(F.mse_loss(q, target) for q in current)
        self.cost_critic.optimizer.zero_grad()
        loss.backward()  # type: ignore[union-attr]
        self.cost_critic.optimizer.step()
        return float(loss.item())  # type: ignore[union-attr]

    def _train_critics(
        self, replay_data: Any, target_q_values: th.Tensor, next_actions: th.Tensor, loss_scale: float
    ) -> tuple[float, float]:
        """One step of the reward critics on SB3's loss ``loss_scale·Σ_j MSE(Q_j(s, a), target)`` (SAC: ½, TD3: 1),
        then one of the cost critics (:meth:`_train_cost_critic`, same next actions and scale); returns both losses."""
        current_q_values = self.critic(replay_data.observations, replay_data.actions)  # type: ignore[attr-defined]
        critic_loss = loss_scale * sum(F.mse_loss(current_q, target_q_values) for current_q in current_q_values)
        assert isinstance(critic_loss, th.Tensor)
        self.critic.optimizer.zero_grad()  # type: ignore[attr-defined]
        critic_loss.backward()
        self.critic.optimizer.step()  # type: ignore[attr-defined]
        return float(critic_loss.item()), self._train_cost_critic(replay_data, next_actions, loss_scale)

    def _actor_backward(self, reward_loss: th.Tensor, cost_q: th.Tensor | None, lam: float | th.Tensor) -> float:
        """The actor's loss, :meth:`_penalised` by ``cost_q`` (given when λ > 0; λ = 0: the SB3 loss, and no
        cost-critic forward pass), and its backward pass (inside :meth:`_critics_frozen`); returns the loss."""
        actor_loss = reward_loss if cost_q is None else self._penalised(reward_loss, cost_q, lam)
        self.actor.optimizer.zero_grad()  # type: ignore[attr-defined]
        actor_loss.backward()
        return float(actor_loss.item())

    @staticmethod
    def _penalised(reward_loss: th.Tensor, cost_q: th.Tensor, lam: float | th.Tensor) -> th.Tensor:
        """The actor loss ``(reward_loss + λ·mean Q_c)/(1 + λ)`` (OmniSafe's and FSRL's scaling: the gradient's size
        stays that of the unconstrained loss whatever λ, so the actor's learning rate keeps its meaning); with k
        constraints ``(reward_loss + Σ_i λ_i·mean Q_c,i)/(1 + Σ_i λ_i)``."""
        if isinstance(lam, th.Tensor):
            return (reward_loss + (cost_q.mean(dim=0) * lam).sum()) / (1.0 + lam.sum())
        return (reward_loss + lam * cost_q.mean()) / (1.0 + lam)

    @contextmanager
    def _critics_frozen(self) -> Iterator[None]:
        """The actor's step: the reward and cost critics' weights need no gradient (their next step zeroes it), so
        the backward pass through them computes only what the actor needs; the results are SB3's exactly."""
        shared = self.policy.share_features_extractor  # then the critics' extractor is the actor's: it trains here
        parameters = [
            p
            for critic in (self.critic, self.cost_critic)  # type: ignore[attr-defined]
            for name, p in critic.named_parameters()
            if p.requires_grad and not (shared and name.startswith("features_extractor"))
        ]
        for parameter in parameters:
            parameter.requires_grad_(False)
        try:
            yield
        finally:
            for parameter in parameters:
                parameter.requires_grad_(True)

    def _polyak_cost_critic(self) -> None:
        """Polyak-average the cost critic's target with the reward critics' ``tau``."""
        polyak_update(self.cost_critic.parameters(), self.cost_critic_target.parameters(), self.tau)  # type: ignore[attr-defined]
        polyak_update(self.cost_critic_batch_norm_stats, self.cost_critic_batch_norm_stats_target, 1.0)

    def _record_cost_logs(self, cost_critic_losses: list[float]) -> None:
        if cost_critic_losses:
            self.logger.record("train/cost_critic_loss", float(np.mean(cost_critic_losses)))  # type: ignore[attr-defined]
