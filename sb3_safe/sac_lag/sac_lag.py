"""SAC-Lagrangian: SB3's SAC with a twin cost critic and a Lagrange multiplier (``docs/algorithms/sac_lag.rst``)."""

from __future__ import annotations

from typing import Any, ClassVar, Literal

import numpy as np
import torch as th
from stable_baselines3 import SAC
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, Schedule
from stable_baselines3.common.utils import polyak_update

from sb3_safe.common.costs import CostKey
from sb3_safe.common.off_policy_algorithm import SafeOffPolicyMixin
from sb3_safe.common.off_policy_policies import CostSACCnnPolicy, CostSACMultiInputPolicy, CostSACPolicy


class SACLag(SafeOffPolicyMixin, SAC):
    """SAC-Lagrangian (Ha et al. 2020, "Learning to Walk in the Real World with Minimal Human Effort"; OmniSafe's
    SACLag, FSRL's SACL): SB3's SAC for ``max J_r s.t. J_c <= d``.

    Beside SAC's twin reward critic it trains a twin cost critic ``Q_c`` on
    ``c + γ_c·(1 − done)·min_j Q_c,targ_j(s', a')`` (``a' ~ π(s')``, no entropy term), Polyak-averaged as the reward
    critic. The actor minimises ``(α·log π − min Q_r + λ·min Q_c)/(1 + λ)`` (OmniSafe's and FSRL's scaling). λ takes
    one optimizer step on ``−λ·(J_c − d)`` per ``train()`` in which episodes have finished since its last step, with
    ``J_c`` their mean cost, and is clamped to ``[0, multiplier_max]`` (or is a PID Lagrangian with
    ``multiplier_pid``). Logs ``train/cost_weight`` (λ), ``train/cost_critic_loss`` and ``rollout/ep_cost_mean``.

    Everything else is SB3's SAC (defaults included), so a SAC config runs unchanged with the cost arguments added.

    :param policy: The policy model to use (MlpPolicy, CnnPolicy, MultiInputPolicy)
    :param env: The environment to learn from (if registered in gymnasium, can be str); it must put the
        per-step cost in ``info[cost_info_key]``
    :param learning_rate: learning rate of the actor, the critics and the entropy coefficient (float or schedule)
    :param buffer_size: size of the replay buffer
    :param learning_starts: how many steps of the model to collect transitions for before learning starts
    :param batch_size: minibatch size for each gradient update
    :param tau: the soft update coefficient ("Polyak update", between 0 and 1), of the reward and cost critics
    :param gamma: the discount factor
    :param train_freq: update the model every ``train_freq`` steps, or a tuple like ``(5, "step")``/``(2, "episode")``
    :param gradient_steps: gradient steps after each rollout (``-1``: as many as env steps in the rollout)
    :param action_noise: the action noise type (None by default)
    :param replay_buffer_class: None (chosen from the observation space), SB3's ``ReplayBuffer``,
        ``DictReplayBuffer`` or ``HerReplayBuffer`` (replaced by their cost versions), or a cost buffer class
        (``sb3_safe.common.replay_buffers``)
    :param replay_buffer_kwargs: keyword arguments to pass to the replay buffer on creation
    :param optimize_memory_usage: enable a memory efficient variant of the replay buffer
    :param ent_coef: entropy regularization coefficient ('auto' to learn it, 'auto_0.1' with 0.1 as initial value)
    :param target_update_interval: update the target networks every ``target_update_interval`` gradient steps
    :param target_entropy: target entropy when learning ``ent_coef``
    :param use_sde: whether to use generalized State Dependent Exploration (gSDE)
    :param sde_sample_freq: sample a new noise matrix every n steps when using gSDE (-1: once per rollout)
    :param use_sde_at_warmup: whether to use gSDE instead of uniform sampling during the warm up phase
    :param cost_limit: d, the limit on the undiscounted episode cost (a list of k limits for k constraints)
    :param cost_gamma: discount of the cost critic (None: ``gamma``)
    :param cost_info_key: the ``info`` key holding the per-step cost
    :param multiplier_init: initial λ
    :param multiplier_lr: learning rate of the multiplier's optimizer
    :param multiplier_optimizer: ``"Adam"`` (steps of about ±multiplier_lr) or ``"SGD"`` (steps ``lr·(J_c − d)``)
    :param multiplier_max: upper bound of λ (None: unbounded)
    :param multiplier_pid: None (gradient ascent) or a PID Lagrangian's gains, e.g. ``dict(kp=0.05, ki=0.0005,
        kd=0.1)`` (FSRL's), keys as ``PIDLagrangeMultiplier``'s arguments
    :param stats_window_size: window of episodes for the rollout logs
    :param tensorboard_log: the log location for tensorboard (None: no logging)
    :param policy_kwargs: additional arguments for the policy (``n_critics`` sets the reward and cost critics' heads)
    :param verbose: verbosity level: 0 none, 1 info, 2 debug
    :param seed: seed for the pseudo random generators
    :param device: device (cpu, cuda, auto)
    :param _init_setup_model: whether to build the network at the creation of the instance
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {  # type: ignore[assignment]
        "MlpPolicy": CostSACPolicy,
        "CnnPolicy": CostSACCnnPolicy,
        "MultiInputPolicy": CostSACMultiInputPolicy,
    }
    policy: CostSACPolicy

    def __init__(
        self,
        policy: str | type[CostSACPolicy],
        env: GymEnv | str,
        learning_rate: float | Schedule = 3e-4,
        buffer_size: int = 1_000_000,
        learning_starts: int = 100,
        batch_size: int = 256,
        tau: float = 0.005,
        gamma: float = 0.99,
        train_freq: int | tuple[int, str] = 1,
        gradient_steps: int = 1,
        action_noise: ActionNoise | None = None,
        replay_buffer_class: type[ReplayBuffer] | None = None,
        replay_buffer_kwargs: dict[str, Any] | None = None,
        optimize_memory_usage: bool = False,
        ent_coef: str | float = "auto",
        target_update_interval: int = 1,
        target_entropy: str | float = "auto",
        use_sde: bool = False,
        sde_sample_freq: int = -1,
        use_sde_at_warmup: bool = False,
        cost_limit: float | list[float] = 25.0,
        cost_gamma: float | None = None,
        cost_info_key: CostKey = "cost",
        multiplier_init: float = 0.001,
        multiplier_lr: float = 0.035,
        multiplier_optimizer: Literal["Adam", "SGD"] = "Adam",
        multiplier_max: float | None = None,
        multiplier_pid: dict[str, Any] | None = None,
        stats_window_size: int = 100,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        _init_setup_model: bool = True,
    ):
        super().__init__(
            policy,
            env,
            learning_rate=learning_rate,
            buffer_size=buffer_size,
            learning_starts=learning_starts,
            batch_size=batch_size,
            tau=tau,
            gamma=gamma,
            train_freq=train_freq,
            gradient_steps=gradient_steps,
            action_noise=action_noise,
            replay_buffer_class=replay_buffer_class,
            replay_buffer_kwargs=replay_buffer_kwargs,
            optimize_memory_usage=optimize_memory_usage,
            ent_coef=ent_coef,
            target_update_interval=target_update_interval,
            target_entropy=target_entropy,
            use_sde=use_sde,
            sde_sample_freq=sde_sample_freq,
            use_sde_at_warmup=use_sde_at_warmup,
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            policy_kwargs=policy_kwargs,
            verbose=verbose,
            seed=seed,
            device=device,
            _init_setup_model=False,
        )
        self._init_safe(
            cost_limit, cost_gamma, cost_info_key, multiplier_init, multiplier_lr, multiplier_optimizer, multiplier_max,
            multiplier_pid,
        )  # fmt: skip
        if _init_setup_model:
            self._setup_model()

    def train(self, gradient_steps: int, batch_size: int = 64) -> None:
        """SB3's SAC update step for step, plus the multiplier step, the cost critic and the actor's cost term."""
        optimizers = [self.actor.optimizer, self.critic.optimizer, self.cost_critic.optimizer]
        if self.ent_coef_optimizer is not None:
            optimizers += [self.ent_coef_optimizer]
        lam = self._start_train(optimizers)

        ent_coef_losses, ent_coefs = [], []
        actor_losses, critic_losses, cost_critic_losses = [], [], []

        for gradient_step in range(gradient_steps):
            replay_data = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)  # type: ignore[union-attr]
            if self.use_sde:
                self.actor.reset_noise()

            actions_pi, log_prob = self.actor.action_log_prob(replay_data.observations)
            log_prob = log_prob.reshape(-1, 1)

            ent_coef_loss = None
            if self.ent_coef_optimizer is not None and self.log_ent_coef is not None:
                ent_coef = th.exp(self.log_ent_coef.detach())
                assert isinstance(self.target_entropy, float)
                ent_coef_loss = -(self.log_ent_coef * (log_prob + self.target_entropy).detach()).mean()
                ent_coef_losses.append(ent_coef_loss.item())
            else:
                ent_coef = self.ent_coef_tensor
            ent_coefs.append(ent_coef.item())

            if ent_coef_loss is not None and self.ent_coef_optimizer is not None:
                self.ent_coef_optimizer.zero_grad()
                ent_coef_loss.backward()
                self.ent_coef_optimizer.step()

            with th.no_grad():
                next_actions, next_log_prob = self.actor.action_log_prob(replay_data.next_observations)
                next_q_values = th.cat(self.critic_target(replay_data.next_observations, next_actions), dim=1)
                next_q_values, _ = th.min(next_q_values, dim=1, keepdim=True)
                next_q_values = next_q_values - ent_coef * next_log_prob.reshape(-1, 1)
                target_q_values = replay_data.rewards + (1 - replay_data.dones) * self.gamma * next_q_values

            critic_loss, cost_critic_loss = self._train_critics(replay_data, target_q_values, next_actions, loss_scale=0.5)
            critic_losses.append(critic_loss)
            cost_critic_losses.append(cost_critic_loss)

            with self._critics_frozen():
                q_values_pi = th.cat(self.critic(replay_data.observations, actions_pi), dim=1)
                min_qf_pi, _ = th.min(q_values_pi, dim=1, keepdim=True)
                reward_loss = (ent_coef * log_prob - min_qf_pi).mean()
                cost_q_pi = None
                if self._penalty_on(lam):
                    cost_q_pi = self._min_cost_q(replay_data.observations, actions_pi)
                actor_losses.append(self._actor_backward(reward_loss, cost_q_pi, lam))
            self.actor.optimizer.step()

            if gradient_step % self.target_update_interval == 0:
                polyak_update(self.critic.parameters(), self.critic_target.parameters(), self.tau)
                polyak_update(self.batch_norm_stats, self.batch_norm_stats_target, 1.0)
                self._polyak_cost_critic()

        self._n_updates += gradient_steps

        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/ent_coef", np.mean(ent_coefs))
        self.logger.record("train/actor_loss", np.mean(actor_losses))
        self.logger.record("train/critic_loss", np.mean(critic_losses))
        self._record_cost_logs(cost_critic_losses)
        if len(ent_coef_losses) > 0:
            self.logger.record("train/ent_coef_loss", np.mean(ent_coef_losses))
