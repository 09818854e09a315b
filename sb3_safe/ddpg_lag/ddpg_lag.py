"""DDPG-Lagrangian: SB3's DDPG (TD3 without its three tricks) with a cost critic and a Lagrange multiplier
(``docs/algorithms/ddpg_lag.rst``)."""

from __future__ import annotations

from typing import Any, Literal

import torch as th
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.type_aliases import GymEnv, Schedule

from sb3_safe.common.costs import CostKey
from sb3_safe.common.off_policy_policies import CostTD3Policy
from sb3_safe.td3_lag.td3_lag import TD3Lag


class DDPGLag(TD3Lag):
    """DDPG-Lagrangian (OmniSafe's DDPGLag, FSRL's DDPGL): TD3Lag with SB3's DDPG settings, as SB3's ``DDPG`` is
    its ``TD3`` with them: one reward critic and one cost critic (``n_critics=1`` unless ``policy_kwargs`` sets
    it), the actor updated at every critic update (``policy_delay=1``) and no target policy smoothing.

    The actor minimises ``(−Q_r + λ·Q_c)/(1 + λ)``; the cost critic, the multiplier and the logs are TD3Lag's.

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
    :param action_noise: the action noise type (None by default; DDPG explores only through it)
    :param replay_buffer_class: None (chosen from the observation space), SB3's ``ReplayBuffer``,
        ``DictReplayBuffer`` or ``HerReplayBuffer`` (replaced by their cost versions), or a cost buffer class
    :param replay_buffer_kwargs: keyword arguments to pass to the replay buffer on creation
    :param optimize_memory_usage: enable a memory efficient variant of the replay buffer
    :param cost_limit: d, the limit on the undiscounted episode cost (a list of k limits for k constraints)
    :param cost_gamma: discount of the cost critic (None: ``gamma``)
    :param cost_info_key: the ``info`` key holding the per-step cost
    :param multiplier_init: initial λ
    :param multiplier_lr: learning rate of the multiplier's optimizer
    :param multiplier_optimizer: ``"Adam"`` (steps of about ±multiplier_lr) or ``"SGD"`` (steps ``lr·(J_c − d)``)
    :param multiplier_max: upper bound of λ (None: unbounded)
    :param multiplier_pid: None (gradient ascent) or a PID Lagrangian's gains (FSRL's DDPGL: ``dict(kp=0.05,
        ki=0.0005, kd=0.1)``), keys as ``PIDLagrangeMultiplier``'s arguments
    :param stats_window_size: window of episodes for the rollout logs
    :param tensorboard_log: the log location for tensorboard (None: no logging)
    :param policy_kwargs: additional arguments for the policy
    :param verbose: verbosity level: 0 none, 1 info, 2 debug
    :param seed: seed for the pseudo random generators
    :param device: device (cpu, cuda, auto)
    :param _init_setup_model: whether to build the network at the creation of the instance
    """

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
            # SB3's DDPG: no delayed actor update, no target policy smoothing
            policy_delay=1,
            target_noise_clip=0.0,
            target_policy_noise=0.1,
            cost_limit=cost_limit,
            cost_gamma=cost_gamma,
            cost_info_key=cost_info_key,
            multiplier_init=multiplier_init,
            multiplier_lr=multiplier_lr,
            multiplier_optimizer=multiplier_optimizer,
            multiplier_max=multiplier_max,
            multiplier_pid=multiplier_pid,
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            policy_kwargs=policy_kwargs,
            verbose=verbose,
            seed=seed,
            device=device,
            _init_setup_model=False,
        )
        if "n_critics" not in self.policy_kwargs:  # SB3's DDPG: one critic (the cost critic follows)
            self.policy_kwargs["n_critics"] = 1
        if _init_setup_model:
            self._setup_model()
