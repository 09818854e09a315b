"""TD3-Lagrangian: SB3's TD3 with a twin cost critic and a Lagrange multiplier (``docs/algorithms/td3_lag.rst``)."""

from __future__ import annotations

from typing import Any, ClassVar, Literal

import numpy as np
import torch as th
from stable_baselines3 import TD3
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, Schedule
from stable_baselines3.common.utils import polyak_update

from sb3_safe.common.costs import CostKey
from sb3_safe.common.off_policy_algorithm import SafeOffPolicyMixin
from sb3_safe.common.off_policy_policies import CostTD3CnnPolicy, CostTD3MultiInputPolicy, CostTD3Policy


class TD3Lag(SafeOffPolicyMixin, TD3):
    """TD3-Lagrangian (OmniSafe's TD3Lag): SB3's TD3 for ``max J_r s.t. J_c <= d``.

    Beside TD3's twin reward critic it trains a twin cost critic ``Q_c`` on
    ``c + γ_c·(1 − done)·min_j Q_c,targ_j(s', a')`` with TD3's smoothed target action ``a'``, Polyak-averaged with the
    reward critic after each delayed actor step. The actor minimises ``(−Q_r,1 + λ·Q_c,1)/(1 + λ)`` (the first
    heads, as TD3's actor loss; OmniSafe's and FSRL's scaling). λ takes one optimizer step on ``−λ·(J_c − d)`` per
    ``train()`` in which episodes have finished since its last step, ``J_c`` their mean cost, clamped to
    ``[0, multiplier_max]`` (or a PID Lagrangian with ``multiplier_pid``). Logs ``train/cost_weight`` (λ),
    ``train/cost_critic_loss`` and ``rollout/ep_cost_mean``. Everything else is SB3's TD3, defaults included.

    :param policy: The policy model to use (MlpPolicy, CnnPolicy, MultiInputPolicy)
    :param env: The environment to learn from (if registered in gymnasium, can be str); it must put the
        per-step cost in ``info[cost_info_key]``
    :param learning_rate: learning rate of the actor and the critics (float or schedule)
    :param buffer_size: size of the replay buffer
    :param learning_starts: how many steps of the model to collect transitions for before learning starts
    :param batch_size: minibatch size for each gradient update
    :param tau: the soft update coefficient ("Polyak update", between 0 and 1), of the actor and all critics
    :param gamma: the discount factor
    :param train_freq: update the model every ``train_freq`` steps, or a tuple like ``(5, "step")``/``(2, "episode")``
    :param gradient_steps: gradient steps after each rollout (``-1``: as many as env steps in the rollout)
    :param action_noise: the action noise type (None by default)
    :param replay_buffer_class: None (chosen from the observation space), SB3's ``ReplayBuffer``,
        ``DictReplayBuffer`` or ``HerReplayBuffer`` (replaced by their cost versions), or a cost buffer class
    :param replay_buffer_kwargs: keyword arguments to pass to the replay buffer on creation
    :param optimize_memory_usage: enable a memory efficient variant of the replay buffer
    :param policy_delay: the actor, its target and the critics' targets are updated every ``policy_delay``
        critic updates
    :param target_policy_noise: standard deviation of the Gaussian noise added to the target action
    :param target_noise_clip: limit of the absolute value of the target policy smoothing noise
    :param cost_limit: d, the limit on the undiscounted episode cost (a list of k limits for k constraints)
    :param cost_gamma: discount of the cost critic (None: ``gamma``)
    :param cost_info_key: the ``info`` key holding the per-step cost
    :param multiplier_init: initial λ
    :param multiplier_lr: learning rate of the multiplier's optimizer
    :param multiplier_optimizer: ``"Adam"`` (steps of about ±multiplier_lr) or ``"SGD"`` (steps ``lr·(J_c − d)``)
    :param multiplier_max: upper bound of λ (None: unbounded)
    :param multiplier_pid: None (gradient ascent) or a PID Lagrangian's gains, e.g. ``dict(kp=0.05, ki=0.0005,
        kd=0.1)``, keys as ``PIDLagrangeMultiplier``'s arguments
    :param stats_window_size: window of episodes for the rollout logs
    :param tensorboard_log: the log location for tensorboard (None: no logging)
    :param policy_kwargs: additional arguments for the policy (``n_critics`` sets the reward and cost critics' heads)
    :param verbose: verbosity level: 0 none, 1 info, 2 debug
    :param seed: seed for the pseudo random generators
    :param device: device (cpu, cuda, auto)
    :param _init_setup_model: whether to build the network at the creation of the instance
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {  # type: ignore[assignment]
        "MlpPolicy": CostTD3Policy,
        "CnnPolicy": CostTD3CnnPolicy,
        "MultiInputPolicy": CostTD3MultiInputPolicy,
    }
    policy: CostTD3Policy

    def __init__(
        self,
        policy: str | type[CostTD3Policy],
        env: GymEnv | str,
        learning_rate: float | Schedule = 1e-3,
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
        policy_delay: int = 2,
        target_policy_noise: float = 0.2,
        target_noise_clip: float = 0.5,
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
            policy_delay=policy_delay,
            target_policy_noise=target_policy_noise,
            target_noise_clip=target_noise_clip,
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

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        """SB3's TD3 update step for step, plus the multiplier step, the cost critic and the actor's cost term."""
        lam = self._start_train([self.actor.optimizer, self.critic.optimizer, self.cost_critic.optimizer])

        actor_losses, critic_losses, cost_critic_losses = [], [], []
        for _ in range(gradient_steps):
            self._n_updates += 1
            replay_data = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)  # type: ignore[union-attr]

            with th.no_grad():
                noise = replay_data.actions.clone().data.normal_(0, self.target_policy_noise)
                noise = noise.clamp(-self.target_noise_clip, self.target_noise_clip)
                next_actions = (self.actor_target(replay_data.next_observations) + noise).clamp(-1, 1)
                next_q_values = th.cat(self.critic_target(replay_data.next_observations, next_actions), dim=1)
                next_q_values, _ = th.min(next_q_values, dim=1, keepdim=True)
                target_q_values = replay_data.rewards + (1 - replay_data.dones) * self.gamma * next_q_values

            critic_loss, cost_critic_loss = self._train_critics(replay_data, target_q_values, next_actions, loss_scale=1.0)
            critic_losses.append(critic_loss)
            cost_critic_losses.append(cost_critic_loss)

            if self._n_updates % self.policy_delay == 0:
                with self._critics_frozen():
                    actions_pi = self.actor(replay_data.observations)
                    reward_loss = -self.critic.q1_forward(replay_data.observations, actions_pi).mean()
                    on = self._penalty_on(lam)
                    cost_q_pi = self.cost_critic.q1_forward(replay_data.observations, actions_pi) if on else None
                    actor_losses.append(self._actor_backward(reward_loss, cost_q_pi, lam))
                self.actor.optimizer.step()

                polyak_update(self.critic.parameters(), self.critic_target.parameters(), self.tau)
                polyak_update(self.actor.parameters(), self.actor_target.parameters(), self.tau)
                polyak_update(self.critic_batch_norm_stats, self.critic_batch_norm_stats_target, 1.0)
                polyak_update(self.actor_batch_norm_stats, self.actor_batch_norm_stats_target, 1.0)
                self._polyak_cost_critic()

        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        if len(actor_losses) > 0:
            self.logger.record("train/actor_loss", np.mean(actor_losses))
        self.logger.record("train/critic_loss", np.mean(critic_losses))
        self._record_cost_logs(cost_critic_losses)
