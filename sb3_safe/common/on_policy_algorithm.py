"""``SafeOnPolicyAlgorithm``: SB3's on-policy algorithm with costs.

It adds to ``OnPolicyAlgorithm``: the cost read from ``info[cost_info_key]`` at every step, the cost
critic's values and timeout bootstrap, cost GAE, episode-cost tracking (``rollout/ep_cost_mean``), the
episode-cost estimate ``J_c`` used by multipliers and penalties, the penalty state module
``self.penalty_state`` (saved with the model), per-group learning rates (actor vs critics) and the optional
fixed std schedule, and the update's shared frame (:class:`~sb3_safe.common.update.SafeUpdateMixin`); the cost
settings, the episode-cost window and the class-checked checkpoints are every safe algorithm's
(:class:`~sb3_safe.common.base_class.SafeAlgorithmMixin`).
``docs/algorithms/common.rst`` describes the pipeline; the update rules are in ``sb3_safe.common.ppo_base``
(PPO-style) and ``sb3_safe.common.trust_region_algorithm`` (trust-region).
"""

from __future__ import annotations

import warnings
from collections import deque
from typing import Any, ClassVar, Literal, TypeVar

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, Schedule
from stable_baselines3.common.utils import FloatSchedule, obs_as_tensor
from stable_baselines3.common.vec_env import VecEnv

from sb3_safe.common.base_class import SafeAlgorithmMixin
from sb3_safe.common.buffers import CostBufferClass, CostDictRolloutBuffer, CostRolloutBuffer
from sb3_safe.common.penalty_state import CostValue, PenaltyState
from sb3_safe.common.costs import (
    CostCountError,
    CostKey,
    EpisodeCostAccumulator,
    MissingCostError,
    NonFiniteCostError,
    describe_env,
    episode_cost_bound,
    extract_costs,
    validate_cost_confidence,
)
from sb3_safe.common.policies import (
    ACTOR_GROUP,
    CostActorCriticCnnPolicy,
    CostActorCriticPolicy,
    CostMultiInputActorCriticPolicy,
)
from sb3_safe.common.update import SafeUpdateMixin

#: the algorithms with a rule for k > 1 constraints (docs/algorithms/constraints.rst; tests check their ClassVar)
SEVERAL_COSTS_ALGORITHMS = ("PPOLag", "CPPOPID", "IPO", "P3O", "P2BPO", "FOCOPS", "TRPOLag", "UnconstrainedPPO",
                            "SACLag", "TD3Lag", "DDPGLag")  # fmt: skip

SelfSafeOnPolicyAlgorithm = TypeVar("SelfSafeOnPolicyAlgorithm", bound="SafeOnPolicyAlgorithm")

EpCostSource = Literal["window", "last_rollout"]


class SafeOnPolicyAlgorithm(SafeUpdateMixin, SafeAlgorithmMixin, OnPolicyAlgorithm):
    """On-policy algorithm for a constrained MDP: maximise return subject to ``J_c <= cost_limit``.

    Subclasses provide ``_setup_penalty_state()`` and ``train()`` (which starts with ``_start_update()`` and ends
    with ``_record_shared_update_logs()``).

    :param cost_limit: d, the limit on the undiscounted episode cost; a list of k limits for k constraints
        (``docs/algorithms/constraints.rst``)
    :param cost_gamma: discount of the cost critic (None: ``gamma``)
    :param cost_gae_lambda: GAE λ of the cost stream (None: ``gae_lambda``)
    :param cost_info_key: the ``info`` key that holds the per-step cost (with k constraints: a vector of k costs),
        or a list of k keys, one cost each
    :param ep_cost_source: how ``J_c`` is estimated: ``"window"`` (mean cost of the last
        ``stats_window_size`` finished episodes, OmniSafe) or ``"last_rollout"`` (episodes that
        finished in the rollout just collected, SafePO-legacy and the P2BPO paper)
    :param ep_cost_confidence: z of the upper bound on ``J_c``, the mean episode cost plus z standard errors
        (0: the mean; ``docs/algorithms/common.rst``, "The episode-cost estimate J_c")
    :param critic_learning_rate: learning rate of both critics (float or schedule);
        None: constant at the actor's initial learning rate (OmniSafe decays only the actor's rate)
    :param std_schedule: None (the Gaussian policy's std is learned, SB3's default) or a fixed std that is not
        trained: a number or a schedule of the progress remaining (1 to 0), applied at the start of every rollout
        (SafePO-legacy's annealed exploration noise ``0.499·progress_remaining + 0.01``)

    The other parameters are ``OnPolicyAlgorithm``'s.
    """

    #: "MlpPolicy", "CnnPolicy", "MultiInputPolicy" (each algorithm's ``policies`` module binds the same classes)
    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {
        "MlpPolicy": CostActorCriticPolicy,
        "CnnPolicy": CostActorCriticCnnPolicy,
        "MultiInputPolicy": CostMultiInputActorCriticPolicy,
    }
    policy: CostActorCriticPolicy
    rollout_buffer: CostRolloutBuffer | CostDictRolloutBuffer
    penalty_state: PenaltyState
    max_grad_norm: float | None  # type: ignore[assignment]  # None: no clipping (SB3's OnPolicyAlgorithm says float)

    def __init__(
        self,
        policy: str | type[CostActorCriticPolicy],
        env: GymEnv | str,
        learning_rate: float | Schedule,
        n_steps: int,
        gamma: float,
        gae_lambda: float,
        ent_coef: float,
        vf_coef: float,
        max_grad_norm: float | None,
        use_sde: bool,
        sde_sample_freq: int,
        cost_limit: float | list[float] = 25.0,
        cost_gamma: float | None = None,
        cost_gae_lambda: float | None = None,
        cost_info_key: CostKey = "cost",
        ep_cost_source: EpCostSource = "window",
        ep_cost_confidence: float = 0.0,
        critic_learning_rate: float | Schedule | None = None,
        std_schedule: float | Schedule | None = None,
        rollout_buffer_class: CostBufferClass | None = None,
        rollout_buffer_kwargs: dict[str, Any] | None = None,
        stats_window_size: int = 100,
        tensorboard_log: str | None = None,
        monitor_wrapper: bool = True,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        _init_setup_model: bool = True,
        supported_action_spaces: tuple[type[spaces.Space], ...] | None = None,
    ):
        super().__init__(
            policy,
            env,
            learning_rate=learning_rate,
            n_steps=n_steps,
            gamma=gamma,
            gae_lambda=gae_lambda,
            ent_coef=ent_coef,
            vf_coef=vf_coef,
            max_grad_norm=max_grad_norm,  # type: ignore[arg-type]
            use_sde=use_sde,
            sde_sample_freq=sde_sample_freq,
            rollout_buffer_class=rollout_buffer_class,
            rollout_buffer_kwargs=rollout_buffer_kwargs,
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            monitor_wrapper=monitor_wrapper,
            policy_kwargs=policy_kwargs,
            verbose=verbose,
            seed=seed,
            device=device,
            _init_setup_model=False,
            supported_action_spaces=supported_action_spaces,
        )
        if ep_cost_source not in ("window", "last_rollout"):
            raise ValueError(f"ep_cost_source must be 'window' or 'last_rollout', got {ep_cost_source!r}.")
        self._set_cost_parameters(cost_limit, cost_gamma, cost_info_key)
        self.cost_gae_lambda = cost_gae_lambda
        self.ep_cost_source: EpCostSource = ep_cost_source
        self.ep_cost_confidence = validate_cost_confidence(ep_cost_confidence)
        self.critic_learning_rate = critic_learning_rate
        self.std_schedule = std_schedule
        self._rollout_ep_costs: list[float] = []
        self._warned_no_jc = False
        self.ep_cost_discounted = False  # J_c from the discounted episode costs (FOCOPS exposes it)
        self._jc_window: deque[float] | None = None  # their window, when discounted
        self._jc_costs: EpisodeCostAccumulator | None = None

    # ------------------------------------------------------------------------------------------
    # Model set-up, save and load
    # ------------------------------------------------------------------------------------------
    def _setup_model(self) -> None:
        self._drop_checkpoint_key()
        if self.rollout_buffer_class is None:
            self.rollout_buffer_class = (
                CostDictRolloutBuffer if isinstance(self.observation_space, spaces.Dict) else CostRolloutBuffer
            )
        elif not issubclass(self.rollout_buffer_class, (CostRolloutBuffer, CostDictRolloutBuffer)):
            raise TypeError(
                f"rollout_buffer_class={self.rollout_buffer_class.__name__} does not store costs: a safe algorithm "
                "needs a subclass of sb3_safe.common.buffers.CostRolloutBuffer or CostDictRolloutBuffer."
            )
        self.rollout_buffer_kwargs = {
            **self.rollout_buffer_kwargs,
            "cost_gamma": self.cost_gamma,
            "cost_gae_lambda": self.cost_gae_lambda,
        }
        if self.n_costs > 1:  # one output of the cost head, one column of the cost arrays, per constraint
            self._check_supports_several_costs()
            self.rollout_buffer_kwargs["n_costs"] = self.n_costs
            given = self.policy_kwargs.get("n_costs", self.n_costs)
            if given != self.n_costs:
                raise ValueError(
                    f"policy_kwargs n_costs={given!r} but cost_limit has {self.n_costs} limits: the cost head has one "
                    "output per limit; drop n_costs from policy_kwargs (the algorithm sets it)."
                )
            self.policy_kwargs = {**self.policy_kwargs, "n_costs": self.n_costs}
        super()._setup_model()
        if not isinstance(self.policy, CostActorCriticPolicy):
            raise TypeError(
                f"{type(self).__name__} needs a policy with a cost value head (sb3_safe.common.policies."
                f"CostActorCriticPolicy or a subclass), got {type(self.policy).__name__}. Use 'MlpPolicy', "
                "'CnnPolicy' or 'MultiInputPolicy'."
            )
        # Critics: their own rate, or constant at the actor's initial rate (OmniSafe; the actor's rate alone decays).
        critic_lr = self.lr_schedule(1.0) if self.critic_learning_rate is None else self.critic_learning_rate
        self.critic_lr_schedule = FloatSchedule(critic_lr)
        self.std_schedule_fn = None if self.std_schedule is None else FloatSchedule(self.std_schedule)
        if self.std_schedule_fn is not None:
            self.policy.freeze_log_std(self.std_schedule_fn(1.0))
        self.penalty_state = self._setup_penalty_state().to(self.device)

    def _setup_penalty_state(self) -> PenaltyState:
        """Create the penalty state module (a multiplier, PID terms, ...); algorithms override this."""
        return PenaltyState(self.n_costs)

    supports_several_costs: ClassVar[bool] = False  # a rule for k > 1 constraints (docs/algorithms/constraints.rst)

    def _check_supports_several_costs(self) -> None:
        """Refuse k > 1 limits for an algorithm without a multi-constraint rule, saying which ones have one."""
        if not self.supports_several_costs:
            raise ValueError(
                f"{type(self).__name__} has no rule for several constraints, but cost_limit has {self.n_costs} limits "
                f"({self.cost_limit}). Use one of {', '.join(SEVERAL_COSTS_ALGORITHMS)}, or give one limit "
                "(docs/algorithms/constraints.rst)."
            )

    def _maybe_recommend_cpu(self, mlp_class_name: str = "CostActorCriticPolicy") -> None:
        super()._maybe_recommend_cpu(mlp_class_name)

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        return ["policy", "policy.optimizer", *self._penalty_state_save_params()], []

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "penalty_state", "_ep_cost_running", "_rollout_ep_costs", "_jc_costs"]

    def _setup_learn(
        self,
        total_timesteps: int,
        callback: Any = None,
        reset_num_timesteps: bool = True,
        tb_log_name: str = "run",
        progress_bar: bool = False,
    ) -> tuple[int, BaseCallback]:
        rollout = self.n_steps * self.n_envs
        if 0 < total_timesteps < rollout:
            warnings.warn(
                f"learn(total_timesteps={total_timesteps}) is less than one rollout (n_steps * n_envs = {self.n_steps} "
                f"* {self.n_envs} = {rollout}): an on-policy algorithm learns from whole rollouts, so this call runs "
                f"{rollout} env steps. Pass a smaller n_steps to the constructor for a shorter run.",
                stacklevel=3,
            )
        result = super()._setup_learn(total_timesteps, callback, reset_num_timesteps, tb_log_name, progress_bar)
        # SB3 leaves the progress of the previous learn() until the first rollout ends; the first rollout of a
        # continued run must see this run's progress (the fixed std is set from it at the rollout's start).
        self._update_current_progress_remaining(self.num_timesteps, self._total_timesteps)
        if self._jc_window is None or reset_num_timesteps:
            self._jc_window = deque(maxlen=self._stats_window_size)
        self._rollout_ep_costs = []
        return result

    def _reset_running_costs(self) -> None:
        super()._reset_running_costs()
        self._jc_costs = EpisodeCostAccumulator(self.n_envs, self.rollout_buffer.cost_gamma)

    # ------------------------------------------------------------------------------------------
    # Learning rates: the schedule drives the actor group, the critics may have their own
    # ------------------------------------------------------------------------------------------
    def _update_learning_rate(self, optimizers: list[th.optim.Optimizer] | th.optim.Optimizer) -> None:
        """Like SB3's, but the critic param groups follow their own schedule (``critic_lr_schedule``).

        Only the given (policy) optimizers change: the multiplier's optimizer keeps its own rate.
        """
        actor_lr = self.lr_schedule(self._current_progress_remaining)
        critic_lr = self.critic_lr_schedule(self._current_progress_remaining)
        self.logger.record("train/learning_rate", actor_lr)
        self.logger.record("train/critic_learning_rate", critic_lr)
        if not isinstance(optimizers, list):
            optimizers = [optimizers]
        for optimizer in optimizers:
            for group in optimizer.param_groups:
                group["lr"] = actor_lr if group.get("name", ACTOR_GROUP) == ACTOR_GROUP else critic_lr

    # ------------------------------------------------------------------------------------------
    # Rollouts (SB3's collect_rollouts, step for step, with costs)
    # ------------------------------------------------------------------------------------------
    def collect_rollouts(
        self,
        env: VecEnv,
        callback: BaseCallback,
        rollout_buffer: CostRolloutBuffer | CostDictRolloutBuffer,  # type: ignore[override]
        n_rollout_steps: int,
    ) -> bool:
        """Collect ``n_rollout_steps`` per env into the cost buffer (SB3's step order, plus costs).

        The raw per-step cost goes into the episode-cost sums; a copy with the cost critic's timeout
        bootstrap ``γ_c·V_c(terminal_obs)`` goes into the buffer for the cost GAE.
        """
        assert self._last_obs is not None, "No previous observation was provided"
        assert self._ep_cost_running is not None and self.ep_cost_buffer is not None and self._jc_costs is not None
        jc_costs = self._jc_costs
        self.policy.set_training_mode(False)

        n_steps = 0
        rollout_buffer.reset()
        if self.use_sde:
            self.policy.reset_noise(env.num_envs)
        self._rollout_ep_costs = []
        cost_gamma, n_costs = rollout_buffer.cost_gamma, self.n_costs  # read once: the loop below is the hot path
        if self.std_schedule_fn is not None:
            # before any action of this rollout, so the update sees the std its samples were drawn with
            self.policy.set_std(self.std_schedule_fn(self._current_progress_remaining))

        callback.on_rollout_start()

        while n_steps < n_rollout_steps:
            if self.use_sde and self.sde_sample_freq > 0 and n_steps % self.sde_sample_freq == 0:
                self.policy.reset_noise(env.num_envs)

            with th.no_grad():
                obs_tensor = obs_as_tensor(self._last_obs, self.device)  # type: ignore[arg-type]
                # SB3's forward: the cost values of the rollout's observations are computed afterwards in
                # one batched pass (`_fill_cost_values`), which halves the cost head's share of the step time.
                actions, values, log_probs = self.policy(obs_tensor)
            actions = actions.cpu().numpy()

            clipped_actions = actions
            if isinstance(self.action_space, spaces.Box):
                if self.policy.squash_output:
                    clipped_actions = self.policy.unscale_action(clipped_actions)
                else:
                    clipped_actions = np.clip(actions, self.action_space.low, self.action_space.high)

            new_obs, rewards, dones, infos = env.step(clipped_actions)
            try:
                costs = extract_costs(infos, self.cost_info_key, n_costs=n_costs)
            except (MissingCostError, NonFiniteCostError, CostCountError) as error:
                raise type(error)(f"{describe_env(env)}: {error}") from None

            self.num_timesteps += env.num_envs

            # Give access to local variables (callbacks can read `costs`)
            callback.update_locals(locals())
            if not callback.on_step():
                return False

            self._update_info_buffer(infos, dones)
            n_steps += 1

            # Episode costs: raw costs, never the bootstrapped ones
            self._ep_cost_running += costs
            discounted = jc_costs.step(costs, dones) if self.ep_cost_discounted else []
            buffer_costs = costs
            done_idx = np.flatnonzero(dones)
            if done_idx.size > 0:
                self._end_episode_costs(done_idx, dict(discounted))
                buffer_costs = self._bootstrap_timeouts(done_idx, infos, rewards, costs, cost_gamma)

            if isinstance(self.action_space, spaces.Discrete):
                actions = actions.reshape(-1, 1)

            rollout_buffer.add(
                self._last_obs,  # type: ignore[arg-type]
                actions,
                rewards,
                self._last_episode_starts,  # type: ignore[arg-type]
                values,
                log_probs,
                cost=buffer_costs,
                raw_cost=costs,
            )
            self._last_obs = new_obs  # type: ignore[assignment]
            self._last_episode_starts = dones

        with th.no_grad():
            values, cost_values = self.policy.predict_values_with_cost(obs_as_tensor(new_obs, self.device))  # type: ignore[arg-type]
        self._fill_cost_values(rollout_buffer)

        rollout_buffer.compute_returns_and_advantage(last_values=values, dones=dones)
        rollout_buffer.compute_cost_returns_and_advantage(last_cost_values=cost_values, dones=dones)
        if self.n_costs == 1:
            self.logger.record("rollout/cost_rate", float(np.mean(rollout_buffer.raw_costs)))
        else:
            for index, rate in enumerate(np.mean(rollout_buffer.raw_costs, axis=(0, 1))):
                self.logger.record(f"rollout/cost_rate_{index}", float(rate))

        callback.update_locals(locals())
        callback.on_rollout_end()
        return True

    def _bootstrap_timeouts(
        self, done_idx: np.ndarray, infos: list[dict[str, Any]], rewards: np.ndarray, costs: np.ndarray, cost_gamma: float
    ) -> np.ndarray:
        """Handle timeouts by bootstrapping both critics (SB3 GitHub issue #633): ``γ·V(terminal_obs)`` is added to
        ``rewards`` in place, ``γ_c·V_c(terminal_obs)`` to a copy of ``costs`` (the raw costs stay for the episode
        sums); :return: the costs for the buffer (``costs`` itself when no episode was truncated)."""
        buffer_costs = costs
        for idx in done_idx:
            info = infos[idx]
            if info.get("terminal_observation") is not None and info.get("TimeLimit.truncated", False):
                terminal_obs = self.policy.obs_to_tensor(info["terminal_observation"])[0]
                with th.no_grad():
                    terminal_value, terminal_cost_value = self.policy.predict_values_with_cost(terminal_obs)
                rewards[idx] += self.gamma * terminal_value[0].item()
                if buffer_costs is costs:
                    buffer_costs = costs.copy()
                if self.n_costs == 1:
                    buffer_costs[idx] += cost_gamma * terminal_cost_value[0].item()
                else:
                    buffer_costs[idx] += cost_gamma * terminal_cost_value[0].cpu().numpy()
        return buffer_costs

    def _end_episode_costs(self, done_idx: np.ndarray, discounted: dict[int, float]) -> None:
        """The ended episodes' costs: undiscounted for the logs, J_c's samples (``discounted`` with ep_cost_discounted)."""
        running, window, jc_window = self._ep_cost_running, self.ep_cost_buffer, self._jc_window
        assert running is not None and window is not None and jc_window is not None  # set by _setup_learn
        for idx in done_idx:
            cost = float(running[idx]) if self.n_costs == 1 else running[idx].copy()
            window.append(cost)
            if self.ep_cost_discounted:
                jc_window.append(discounted[int(idx)])
            self._rollout_ep_costs.append(discounted.get(int(idx), cost))
            running[idx] = 0.0

    def _fill_cost_values(self, rollout_buffer: CostRolloutBuffer | CostDictRolloutBuffer, chunk: int = 4096) -> None:
        """``V_c`` of every observation of the rollout, batched (the policy does not change during a rollout).

        Identical to evaluating the cost head at each step but one
        forward pass per ``chunk`` observations instead of one per step; the chunks bound the memory of
        image observations.
        """
        observations = rollout_buffer.observations
        n = rollout_buffer.buffer_size * rollout_buffer.n_envs
        flat: Any
        if isinstance(observations, dict):
            flat = {key: obs.reshape(n, *obs.shape[2:]) for key, obs in observations.items()}
        else:
            flat = observations.reshape(n, *observations.shape[2:])
        out = np.empty(self._cost_shape(n), dtype=np.float32)
        with th.no_grad():
            for start in range(0, n, chunk):
                if isinstance(flat, dict):
                    batch = {key: obs[start : start + chunk] for key, obs in flat.items()}
                else:
                    batch = flat[start : start + chunk]
                values = self.policy.predict_cost_values(obs_as_tensor(batch, self.device)).cpu().numpy()
                out[start : start + chunk] = values.ravel() if self.n_costs == 1 else values
        rollout_buffer.cost_values = out.reshape(self._cost_shape(rollout_buffer.buffer_size, rollout_buffer.n_envs))

    # ------------------------------------------------------------------------------------------
    # The episode-cost estimate J_c (docs/algorithms/common.rst, "The episode-cost estimate J_c")
    # ------------------------------------------------------------------------------------------
    def episode_cost_estimate(self, confidence: float | None = None) -> CostValue | None:
        """``J_c`` from ``ep_cost_source`` (mean undiscounted episode costs, or discounted ones with
        ``ep_cost_discounted``), plus ``confidence`` (None: ``ep_cost_confidence``) standard errors of those costs,
        or None when no episode has finished in that source; with k constraints an array of k estimates."""
        window = self._jc_window if self.ep_cost_discounted else self.ep_cost_buffer
        source = window if self.ep_cost_source == "window" else self._rollout_ep_costs
        if not source:
            return None
        estimate = episode_cost_bound(source, self.ep_cost_confidence if confidence is None else confidence)
        return float(estimate) if self.n_costs == 1 else estimate

    def _current_jc(self) -> tuple[CostValue, bool]:
        """The ``J_c`` of this iteration and whether it is fresh.

        When the source is empty the last valid value is used (0.0 before any, with a warning once);
        multiplier updates are skipped in that case (treating it as 0 would shrink λ while the agent violates).
        """
        jc = self.episode_cost_estimate()
        if jc is not None:
            self.penalty_state.record_jc(jc)
            return jc, True
        if not bool(self.penalty_state.has_jc) and not self._warned_no_jc:
            warnings.warn(
                f"{type(self).__name__}: no episode has finished yet, so there is no episode-cost estimate J_c; "
                "the multiplier/penalty update is skipped and J_c = 0 is assumed until one finishes. "
                "With ep_cost_source='last_rollout', make n_steps * n_envs cover at least one full episode.",
                stacklevel=2,
            )
            self._warned_no_jc = True
        return self.penalty_state.last, False

    def dump_logs(self, iteration: int = 0) -> None:
        """SB3's logs plus ``rollout/ep_cost_mean`` (recorded before SB3 dumps)."""
        self._record_ep_cost_mean()
        super().dump_logs(iteration)

    def learn(self: SelfSafeOnPolicyAlgorithm, total_timesteps: int, callback: Any = None, log_interval: int = 1,
              tb_log_name: str | None = None, reset_num_timesteps: bool = True, progress_bar: bool = False,
              ) -> SelfSafeOnPolicyAlgorithm:  # fmt: skip
        """SB3's, with the class name as the default TensorBoard run name."""
        return super().learn(
            total_timesteps=total_timesteps, callback=callback, log_interval=log_interval,
            tb_log_name=tb_log_name or type(self).__name__, reset_num_timesteps=reset_num_timesteps,
            progress_bar=progress_bar,
        )  # fmt: skip
