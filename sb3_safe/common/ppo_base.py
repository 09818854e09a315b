"""``SafePPOBase``: the PPO-style update of PPO-Lag, CPPO-PID, IPO, P3O, P2BPO, FOCOPS and UnconstrainedPPO.

One iteration is described in ``docs/algorithms/common.rst``, "One iteration". The algorithms differ only in
``_setup_penalty_state``, ``_cost_weight`` and ``_actor_loss``, or (FOCOPS) the per-batch ``_batch_loss``.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any, ClassVar, Literal, cast

import torch as th
from gymnasium import spaces
from stable_baselines3.common.distributions import Distribution
from stable_baselines3.common.type_aliases import GymEnv, Schedule
from stable_baselines3.common.utils import FloatSchedule

from sb3_safe.common.costs import CostKey
from sb3_safe.common.buffers import AdvNorm, CostBufferClass, CostSamples
from sb3_safe.common.penalty_state import CostValue
from sb3_safe.common.on_policy_algorithm import EpCostSource, SafeOnPolicyAlgorithm
from sb3_safe.common.policies import CostActorCriticPolicy
from sb3_safe.common.surrogates import (
    MAX_LOG_RATIO,
    AnyDistribution,
    TorchDistribution,
    clipped_surrogate,
    clipped_value_loss,
    exact_kl,
    mixed_advantage,
)
from sb3_safe.common.update import KLCheck, UpdateRecord, signature_defaults, validate_ppo_loop, warn_about_batch_sizes


class SafePPOBase(SafeOnPolicyAlgorithm):
    """PPO for constrained MDPs; the shared base of the safe algorithms.

    Defaults are SB3's PPO (``docs/algorithms/profiles.rst``): 2048 steps per rollout, 10 passes of minibatches
    of 64, a constant learning rate 3e-4 (the critics too), ``vf_coef=0.5`` (the cost critic too), gradient clipping
    at 0.5 (per param group), no KL stop, no entropy bonus, no critic L2. The cost-side choices: cost advantages
    centred (OmniSafe), ``J_c`` the mean cost of the last 100 episodes (``rollout/ep_cost_mean``, as SB3 averages
    ``rollout/ep_rew_mean``). OmniSafe's values are :data:`~sb3_safe.common.profiles.OMNISAFE_PROFILE`.

    :param policy: The policy model to use (MlpPolicy, CnnPolicy, MultiInputPolicy)
    :param env: The environment to learn from (if registered in gymnasium, can be str); it must put the
        per-step cost in ``info[cost_info_key]``
    :param learning_rate: actor learning rate, a float or a schedule of the progress remaining (1 to 0)
    :param n_steps: steps per env per rollout
    :param batch_size: minibatch size (a rollout smaller than it is one batch)
    :param n_epochs: passes over the rollout per update
    :param gamma: discount factor
    :param gae_lambda: GAE λ of the reward stream
    :param clip_range: PPO clipping parameter (float or schedule)
    :param clip_range_vf: clipping of the reward value function around the old values (None: off)
    :param clip_range_cost_vf: the same for the cost value function (None: off)
    :param normalize_advantage: standardise the reward advantages once over the whole rollout
        (not per minibatch as SB3's PPO does, which would undo the ``1/(1+λ)`` scaling)
    :param cost_adv_norm: normalisation of the cost advantages over the rollout:
        ``"center"`` (subtract the mean; OmniSafe), ``"standardize"`` (SafePO-legacy) or ``"none"``
    :param ent_coef: entropy coefficient
    :param vf_coef: reward value loss coefficient
    :param cost_vf_coef: cost value loss coefficient (None: ``vf_coef``)
    :param critic_l2_coef: L2 penalty on every critic parameter, weights and biases (OmniSafe's ``critic_norm_coef``)
    :param max_grad_norm: gradient-norm clip, applied per param group (actor, reward critic, cost critic);
        None: no clipping (SafePO-legacy's default)
    :param use_sde: use generalized State Dependent Exploration
    :param sde_sample_freq: sample a new gSDE noise matrix every n steps (-1: once per rollout)
    :param target_kl: KL limit for early stopping of the epochs (None: no limit, as SB3's PPO)
    :param kl_check: how ``target_kl`` is checked: ``"sb3"`` (SB3's PPO: the approximate KL of each minibatch
        against 1.5·target_kl), ``"per_epoch_exact"`` (exact KL over the whole rollout after each pass, summed over
        action dimensions; OmniSafe) or ``"per_epoch_exact_dim_mean"`` (the same averaged over action dimensions;
        SafePO-legacy)
    :param actor_epochs: separate schedule only: passes of the actor over the rollout (None: ``n_epochs``),
        the exact KL checked after each
    :param actor_batch_size: separate schedule only: the actor's batch size (None: the whole rollout, one
        full-batch step per pass, as SafePO-legacy)
    :param critic_epochs: separate schedule only: passes of the critics over the rollout (None: ``n_epochs``)
    :param critic_batch_size: None (default): the joint loop, where each minibatch step of ``batch_size`` trains
        actor and critics together (OmniSafe). A number: the separate schedule, the actor's passes first, then the
        critics' passes in minibatches of this size (SafePO-legacy)
    :param std_schedule: None (learned std) or a fixed, untrained std for Gaussian policies: a number or a
        schedule of the progress remaining, applied at the start of every rollout
    :param cost_limit: d, the limit on the undiscounted episode cost (a list of k limits for k constraints)
    :param cost_gamma: discount of the cost stream (None: ``gamma``)
    :param cost_gae_lambda: GAE λ of the cost stream (None: ``gae_lambda``)
    :param cost_info_key: the ``info`` key holding the per-step cost
    :param ep_cost_source: ``"window"`` (last ``stats_window_size`` episodes) or ``"last_rollout"``
    :param ep_cost_confidence: z of the upper bound on ``J_c``, the mean episode cost plus z standard errors
        (0: the mean; ``docs/algorithms/common.rst``, "The episode-cost estimate J_c")
    :param critic_learning_rate: learning rate of both critics, a float or a schedule (None: constant at the actor's
        initial learning rate; OmniSafe decays only the actor's rate)
    :param rollout_buffer_class: a cost rollout buffer class (None: chosen from the observation space)
    :param rollout_buffer_kwargs: keyword arguments for the rollout buffer
    :param stats_window_size: window of episodes for the rollout logs and for ``J_c`` ("window")
    :param tensorboard_log: the log location for tensorboard (None: no logging)
    :param policy_kwargs: additional arguments for the policy (``net_arch`` may have a ``vc`` key)
    :param verbose: verbosity level: 0 none, 1 info, 2 debug
    :param seed: seed for the pseudo random generators
    :param device: device (cpu, cuda, auto)
    :param _init_setup_model: whether to build the network at the creation of the instance
    """

    def __init__(
        self,
        policy: str | type[CostActorCriticPolicy],
        env: GymEnv | str,
        learning_rate: float | Schedule = 3e-4,
        n_steps: int = 2048,
        batch_size: int = 64,
        n_epochs: int = 10,
        gamma: float = 0.99,
        gae_lambda: float = 0.95,
        clip_range: float | Schedule = 0.2,
        clip_range_vf: float | Schedule | None = None,
        clip_range_cost_vf: float | Schedule | None = None,
        normalize_advantage: bool = True,
        cost_adv_norm: AdvNorm = "center",
        ent_coef: float = 0.0,
        vf_coef: float = 0.5,
        cost_vf_coef: float | None = None,
        critic_l2_coef: float = 0.0,
        max_grad_norm: float | None = 0.5,
        use_sde: bool = False,
        sde_sample_freq: int = -1,
        target_kl: float | None = None,
        kl_check: KLCheck = "sb3",
        actor_epochs: int | None = None,
        actor_batch_size: int | None = None,
        critic_epochs: int | None = None,
        critic_batch_size: int | None = None,
        std_schedule: float | Schedule | None = None,
        cost_limit: float | list[float] = 25.0,
        cost_gamma: float | None = None,
        cost_gae_lambda: float | None = None,
        cost_info_key: CostKey = "cost",
        ep_cost_source: EpCostSource = "window",
        ep_cost_confidence: float = 0.0,
        critic_learning_rate: float | Schedule | None = None,
        rollout_buffer_class: CostBufferClass | None = None,
        rollout_buffer_kwargs: dict[str, Any] | None = None,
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
            n_steps=n_steps,
            gamma=gamma,
            gae_lambda=gae_lambda,
            ent_coef=ent_coef,
            vf_coef=vf_coef,
            max_grad_norm=max_grad_norm,
            use_sde=use_sde,
            sde_sample_freq=sde_sample_freq,
            cost_limit=cost_limit,
            cost_gamma=cost_gamma,
            cost_gae_lambda=cost_gae_lambda,
            cost_info_key=cost_info_key,
            ep_cost_source=ep_cost_source,
            ep_cost_confidence=ep_cost_confidence,
            critic_learning_rate=critic_learning_rate,
            std_schedule=std_schedule,
            rollout_buffer_class=rollout_buffer_class,
            rollout_buffer_kwargs=rollout_buffer_kwargs,
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            policy_kwargs=policy_kwargs,
            verbose=verbose,
            seed=seed,
            device=device,
            _init_setup_model=False,
            supported_action_spaces=(spaces.Box, spaces.Discrete, spaces.MultiDiscrete, spaces.MultiBinary),
        )
        validate_ppo_loop(batch_size, n_epochs, kl_check, actor_epochs, actor_batch_size, critic_epochs, critic_batch_size)
        self._set_advantage_normalization(normalize_advantage, cost_adv_norm)
        self.batch_size = batch_size
        self.n_epochs = n_epochs
        self.clip_range = clip_range
        self.clip_range_vf = clip_range_vf
        self.clip_range_cost_vf = clip_range_cost_vf
        self.cost_vf_coef = cost_vf_coef
        self.critic_l2_coef = critic_l2_coef
        self.target_kl = target_kl
        self.kl_check: KLCheck = kl_check
        self.actor_epochs = actor_epochs
        self.actor_batch_size = actor_batch_size
        self.critic_epochs = critic_epochs
        self.critic_batch_size = critic_batch_size
        if self.env is not None:
            sizes = {"batch_size": batch_size} if critic_batch_size is None else {"critic_batch_size": critic_batch_size}
            if critic_batch_size is not None and actor_batch_size is not None:
                sizes["actor_batch_size"] = actor_batch_size
            warn_about_batch_sizes(sizes, self.n_steps, self.env.num_envs, signature_defaults(type(self), sizes))
        if _init_setup_model:
            self._setup_model()

    def _setup_model(self) -> None:
        super()._setup_model()
        self.clip_range = FloatSchedule(self.clip_range)
        for name in ("clip_range_vf", "clip_range_cost_vf"):
            value = getattr(self, name)
            if value is not None:
                if isinstance(value, (float, int)) and value <= 0:
                    raise ValueError(f"`{name}` must be positive; pass None to turn value clipping off.")
                setattr(self, name, FloatSchedule(value))

    # ------------------------------------------------------------------------------------------
    # Hooks: what the algorithms change
    # ------------------------------------------------------------------------------------------
    #: the old policy's distribution on the whole rollout is computed before every update, and each batch gets its
    #: rows (``_batch_loss``'s ``old_distribution``); otherwise only when an exact KL check or full-batch step needs it
    uses_old_distribution: ClassVar[bool] = False

    def _cost_weight(self, jc: CostValue) -> float | th.Tensor:
        """The weight ``w`` of the cost advantage relative to the reward advantage, as in the mixed advantage
        ``(A_r − w·A_c)/(1 + w)``: λ for the Lagrangian methods, φ for IPO, 0 without a penalty state (k: a tensor).

        It is logged as ``train/cost_weight`` for every algorithm; an algorithm whose weight depends on the
        minibatch (P3O's active penalty, P2BPO's gate) reports it from ``_actor_loss`` as ``extra["cost_weight"]``.
        """
        return self._penalty_values()

    def _actor_loss(
        self, ratio: th.Tensor, log_ratio: th.Tensor, adv: th.Tensor, cost_adv: th.Tensor, clip_range: float, jc: CostValue
    ) -> tuple[th.Tensor, dict[str, th.Tensor]]:
        """Actor loss to minimise; by default PPO's clipped loss on ``(A_r − w·A_c)/(1 + w)`` (k constraints:
        ``cost_adv`` is ``(batch, k)``, ``jc`` k values). :return: the loss and extra per-minibatch quantities to
        average and log (tensors, detached; a tensor of k is logged per constraint)
        """
        mixed = mixed_advantage(adv, cost_adv, self._cost_weight(jc))
        return -clipped_surrogate(ratio, mixed, clip_range), {}

    def _batch_loss(
        self,
        batch: CostSamples,
        distribution: Distribution,
        old_distribution: TorchDistribution | None,
        clip_range: float,
        jc: CostValue,
    ) -> tuple[th.Tensor, dict[str, th.Tensor], th.Tensor]:
        """The actor's loss on one batch, the per-batch hook of both schedules: by default the ratio's
        ``_actor_loss`` plus the entropy term (``_actor_step_loss``); FOCOPS replaces it with its KL-indicator loss.

        :param batch: the batch (a minibatch, or the whole rollout for a full-batch step)
        :param distribution: the current policy's action distribution on the batch (with gradients)
        :param old_distribution: the old policy's torch distribution on the batch's rows (``uses_old_distribution``)
        :return: the loss, the per-batch statistics to log (detached 0-d tensors), and the approximate KL
        """
        actions = self._batch_actions(batch)
        return self._actor_step_loss(batch, distribution.log_prob(actions), distribution.entropy(), clip_range, jc)

    def _record_penalty_logs(self, jc: CostValue) -> None:
        """Algorithm-specific logs after the update (the multiplier, the penalty, ...)."""

    # ------------------------------------------------------------------------------------------
    # The shared update
    # ------------------------------------------------------------------------------------------
    def _actor_step_loss(
        self, rollout_data: CostSamples, log_prob: th.Tensor, entropy: th.Tensor | None, clip_range: float, jc: CostValue
    ) -> tuple[th.Tensor, dict[str, th.Tensor], th.Tensor]:
        """The actor's loss on one batch: the algorithm's ``_actor_loss`` plus the entropy term.

        :return: the loss, the per-batch statistics to log (detached 0-d tensors), and the approximate KL
        """
        log_ratio = log_prob - rollout_data.old_log_prob
        ratio = th.exp(th.clamp(log_ratio, max=MAX_LOG_RATIO))
        policy_loss, extra = self._actor_loss(
            ratio, log_ratio, rollout_data.advantages, rollout_data.cost_advantages, clip_range, jc
        )
        return self._with_entropy(policy_loss, log_prob, entropy, log_ratio, ratio, clip_range, extra)

    def _with_entropy(
        self,
        policy_loss: th.Tensor,
        log_prob: th.Tensor,
        entropy: th.Tensor | None,
        log_ratio: th.Tensor,
        ratio: th.Tensor,
        clip_range: float,
        extra: dict[str, th.Tensor],
    ) -> tuple[th.Tensor, dict[str, th.Tensor], th.Tensor]:
        """``policy_loss`` plus the entropy term, SB3's per-batch statistics (and ``extra``), and the approximate KL."""
        entropy_loss = -th.mean(-log_prob) if entropy is None else -th.mean(entropy)
        with th.no_grad():
            approx_kl = th.mean((th.exp(log_ratio) - 1) - log_ratio)
            batch_stats = {
                "policy_gradient_loss": policy_loss.detach(),
                "entropy_loss": entropy_loss.detach(),
                "clip_fraction": th.mean((th.abs(ratio - 1) > clip_range).float()),
                **self._per_constraint_statistics(extra),
            }
        return policy_loss + self.ent_coef * entropy_loss, batch_stats, approx_kl

    def _critic_losses(
        self,
        values: th.Tensor,
        cost_values: th.Tensor,
        rollout_data: CostSamples,
        clip_vf: float | None,
        clip_cost_vf: float | None,
    ) -> tuple[th.Tensor, th.Tensor]:
        """MSE losses of the reward and the cost critic on one batch."""
        value_loss = clipped_value_loss(values.flatten(), rollout_data.old_values, rollout_data.returns, clip_vf)
        returns = rollout_data.cost_returns  # (batch,), or (batch, k) for k constraints
        cost_value_loss = clipped_value_loss(
            cost_values.reshape(returns.shape), rollout_data.old_cost_values, returns, clip_cost_vf
        )
        return value_loss, cost_value_loss

    def train(self) -> None:
        """One update from the rollout buffer (``docs/algorithms/common.rst``, "One iteration").

        Advantages are normalised once, ``J_c`` is read and the penalty state updated once, then either the joint
        minibatch loop (``critic_batch_size=None``: actor and critics share each minibatch step, as OmniSafe)
        or the separate schedule (the actor's passes first, each checked against ``target_kl``, then the critics'
        passes, as SafePO-legacy).
        """
        jc = self._start_update()
        progress = self._current_progress_remaining
        clip_range = cast(Schedule, self.clip_range)(progress)
        clip_vf = None if self.clip_range_vf is None else cast(Schedule, self.clip_range_vf)(progress)
        clip_cost_vf = None if self.clip_range_cost_vf is None else cast(Schedule, self.clip_range_cost_vf)(progress)

        full = old_distribution = None
        full_batch_steps = self.critic_batch_size is not None and self.actor_batch_size is None
        if self.uses_old_distribution or self._exact_kl_check or full_batch_steps:
            full = next(self.rollout_buffer.get(None))
            with th.no_grad():  # the torch distribution: a snapshot (the SB3 wrapper is reused by later calls)
                old_distribution = self.policy.get_distribution(full.observations).distribution

        run = UpdateRecord()
        if self.critic_batch_size is None:
            self._train_joint(run, full, old_distribution, clip_range, clip_vf, clip_cost_vf, jc)
        else:
            self._train_actor(run, full, old_distribution, clip_range, jc)
            self._train_critics(run, clip_vf, clip_cost_vf)
        self._record_update_logs(run, clip_range, clip_vf, jc)

    @property
    def _exact_kl_check(self) -> bool:
        """Whether ``target_kl`` is checked with the exact KL over the whole rollout after each pass."""
        return self.target_kl is not None and self.kl_check != "sb3"

    def _check_kl(
        self, run: UpdateRecord, old_distribution: AnyDistribution | None, new_distribution: AnyDistribution | None
    ) -> bool:
        """Exact KL of the whole rollout after a pass; :return: True when it exceeds ``target_kl`` (stop)."""
        if old_distribution is None or new_distribution is None or self.target_kl is None or self.kl_check == "sb3":
            return False
        with th.no_grad():
            dims: Literal["mean", "sum"] = "mean" if self.kl_check == "per_epoch_exact_dim_mean" else "sum"
            run.kl = exact_kl(old_distribution, new_distribution, dims).item()
        if run.kl > self.target_kl:
            if self.verbose >= 1:
                print(f"Early stopping after actor pass {run.epochs_run}: KL {run.kl:.4f} > target_kl {self.target_kl}")
            return True
        return False

    def _batches(
        self, full: CostSamples | None, old_distribution: TorchDistribution | None, batch_size: int | None
    ) -> Iterator[tuple[CostSamples, TorchDistribution | None]]:
        """The batches of one pass with the old distribution's matching rows (here None: only FOCOPS's override
        needs them): shuffled minibatches of ``batch_size`` (SB3's buffer order), or the whole rollout (None)."""
        if batch_size is None:
            assert full is not None
            yield full, old_distribution
            return
        for batch in self.rollout_buffer.get(batch_size):
            yield batch, None

    def _train_joint(
        self,
        run: UpdateRecord,
        full: CostSamples | None,
        old_distribution: TorchDistribution | None,
        clip_range: float,
        clip_vf: float | None,
        clip_cost_vf: float | None,
        jc: CostValue,
    ) -> None:
        """``n_epochs`` passes of minibatches of ``batch_size``; each step trains actor and both critics."""
        cost_vf_coef = self.vf_coef if self.cost_vf_coef is None else self.cost_vf_coef
        for _ in range(self.n_epochs):
            run.approx_kls = []
            stop = False
            for batch, old_batch in self._batches(full, old_distribution, self.batch_size):
                distribution, values, cost_values = self.policy.distribution_and_values_with_cost(batch.observations)
                actor_loss, batch_stats, approx_kl = self._batch_loss(batch, distribution, old_batch, clip_range, jc)
                value_loss, cost_value_loss = self._critic_losses(values, cost_values, batch, clip_vf, clip_cost_vf)
                loss = actor_loss + self.vf_coef * value_loss + cost_vf_coef * cost_value_loss + self._critic_l2()
                run.add(batch_stats, approx_kl, value_loss=value_loss.detach(), cost_value_loss=cost_value_loss.detach())
                if self.kl_check == "sb3" and self.target_kl is not None and approx_kl.item() > 1.5 * self.target_kl:
                    stop = True
                    if self.verbose >= 1:
                        print(f"Early stopping at step {run.epochs_run} due to reaching max kl: {approx_kl.item():.2f}")
                    break
                run.loss = loss.detach()
                if self._gradient_step(loss):
                    run.actor_updates += 1
                    run.critic_updates += 1
                else:
                    run.skipped += 1
            self._n_updates += 1
            run.epochs_run += 1
            if self._exact_kl_check and not stop and full is not None:
                with th.no_grad():
                    stop = self._check_kl(run, old_distribution, self.policy.get_distribution(full.observations))
            if stop:
                break

    def _train_actor(
        self,
        run: UpdateRecord,
        full: CostSamples | None,
        old_distribution: TorchDistribution | None,
        clip_range: float,
        jc: CostValue,
    ) -> None:
        """``actor_epochs`` passes over the rollout (full-batch steps when ``actor_batch_size`` is None), the exact
        KL checked after each pass.

        With full-batch steps, the distribution computed for the KL check after a step is the one the next step
        uses for its loss (same parameters, same observations), so each step costs one forward pass, not two.
        """
        actor_epochs = self.n_epochs if self.actor_epochs is None else self.actor_epochs
        next_distribution = None
        for _ in range(actor_epochs):
            run.approx_kls = []
            for batch, old_batch in self._batches(full, old_distribution, self.actor_batch_size):
                distribution = next_distribution
                if distribution is None:
                    distribution = self.policy.get_distribution(batch.observations)
                next_distribution = None
                loss, batch_stats, approx_kl = self._batch_loss(batch, distribution, old_batch, clip_range, jc)
                run.add(batch_stats, approx_kl)
                run.loss = loss.detach()
                if self._gradient_step(loss):
                    run.actor_updates += 1
                else:
                    run.skipped += 1
            run.epochs_run += 1
            if self.actor_batch_size is None:
                assert full is not None
                # with gradients: this forward is also the next step's (nothing calls the policy in between, which
                # would overwrite the reused SB3 distribution object)
                next_distribution = self.policy.get_distribution(full.observations)
                if self._check_kl(run, old_distribution, next_distribution):
                    break
            elif self._exact_kl_check and full is not None:
                with th.no_grad():
                    kl_distribution = self.policy.get_distribution(full.observations)
                if self._check_kl(run, old_distribution, kl_distribution):
                    break
        self._n_updates += run.epochs_run

    def _train_critics(self, run: UpdateRecord, clip_vf: float | None, clip_cost_vf: float | None) -> None:
        """``critic_epochs`` passes of minibatches of ``critic_batch_size`` over both critics (no actor forward)."""
        cost_vf_coef = self.vf_coef if self.cost_vf_coef is None else self.cost_vf_coef
        critic_epochs = self.n_epochs if self.critic_epochs is None else self.critic_epochs
        for _ in range(critic_epochs):
            for rollout_data in self.rollout_buffer.get(self.critic_batch_size):
                values, cost_values = self.policy.predict_values_with_cost(rollout_data.observations)
                value_loss, cost_value_loss = self._critic_losses(values, cost_values, rollout_data, clip_vf, clip_cost_vf)
                loss = self.vf_coef * value_loss + cost_vf_coef * cost_value_loss + self._critic_l2()
                run.stats.setdefault("value_loss", []).append(value_loss.detach())
                run.stats.setdefault("cost_value_loss", []).append(cost_value_loss.detach())
                if self._gradient_step(loss):
                    run.critic_updates += 1
                else:
                    run.skipped += 1

    def _record_update_logs(self, run: UpdateRecord, clip_range: float, clip_vf: float | None, jc: CostValue) -> None:
        for key, values_ in run.stats.items():  # SB3's keys (policy_gradient_loss, value_loss, ...) and the algorithm's
            self.logger.record(f"train/{key}", th.stack(values_).float().mean().item())
        self.logger.record("train/approx_kl", th.stack(run.approx_kls).mean().item() if run.approx_kls else 0.0)
        if self._exact_kl_check:
            self.logger.record("train/kl", run.kl)
        self.logger.record("train/loss", run.loss.item())
        self.logger.record("train/n_epochs_run", run.epochs_run)
        self.logger.record("train/actor_updates", run.actor_updates)
        self.logger.record("train/critic_updates", run.critic_updates)
        self.logger.record("train/clip_range", clip_range)
        if clip_vf is not None:
            self.logger.record("train/clip_range_vf", clip_vf)
        if run.skipped:
            self.logger.record("train/skipped_nonfinite", run.skipped)
        self._record_shared_update_logs(jc)
        if "cost_weight" not in run.stats:
            self._record_cost_weight(self._cost_weight(jc))
        self._record_penalty_logs(jc)
