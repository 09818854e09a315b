"""``SafePPOBase``: the PPO-style update shared by PPO-Lag, CPPO-PID, IPO, P3O and P2BPO.

One iteration (algorithms.md §1.5): normalise both advantage streams over the whole rollout, take
this iteration's ``J_c``, update the penalty state once (``_update_dual``), then run PPO epochs whose
actor loss is the algorithm's own (``_actor_loss``) and whose critic losses are shared: MSE of the
reward critic, MSE of the cost critic, and an optional L2 penalty on the critics' weights.
The algorithms differ only in ``_setup_dual``, ``_update_dual`` (optional) and ``_actor_loss``.
"""

from __future__ import annotations

from typing import Any, Literal

import torch as th
from gymnasium import spaces
from stable_baselines3.common.distributions import Distribution
from stable_baselines3.common.type_aliases import GymEnv, Schedule
from stable_baselines3.common.utils import FloatSchedule, LinearSchedule, explained_variance
from torch.nn import functional as F

from sb3_safe.common.buffers import AdvNorm
from sb3_safe.common.on_policy_algorithm import EpCostSource, SafeOnPolicyAlgorithm
from sb3_safe.common.policies import CostActorCriticPolicy

KLCheck = Literal["per_epoch_exact", "sb3"]

#: ratio = exp(log_ratio) with log_ratio clamped here in the unclipped cost surrogates (algorithms.md §7)
MAX_LOG_RATIO = 20.0

#: SafePO-legacy's loop settings that the P2BPO paper's baselines ran with (its ``paper_profile`` dicts build on this)
SAFEPO_LEGACY_PROFILE: dict[str, Any] = {
    "ep_cost_source": "last_rollout",
    "cost_adv_norm": "standardize",
    "n_steps": 30_000,
    "critic_learning_rate": 1e-3,
}

#: the actor's default learning rate: 3e-4 decayed linearly to 0 over training (OmniSafe, SafePO)
DEFAULT_LEARNING_RATE = LinearSchedule(3e-4, 0.0, 1.0)


def clipped_surrogate(ratio: th.Tensor, advantages: th.Tensor, clip_range: float) -> th.Tensor:
    """PPO's clipped surrogate ``mean(min(ρ·A, clip(ρ, 1±ε)·A))`` (to maximise)."""
    return th.min(advantages * ratio, advantages * th.clamp(ratio, 1 - clip_range, 1 + clip_range)).mean()


def pessimistic_cost_surrogate(ratio: th.Tensor, cost_advantages: th.Tensor, clip_range: float) -> th.Tensor:
    """``mean(max(ρ·A_c, clip(ρ)·A_c))``: the cost surrogate of SafePO-legacy and the P3O paper."""
    return th.max(cost_advantages * ratio, cost_advantages * th.clamp(ratio, 1 - clip_range, 1 + clip_range)).mean()


def cost_surrogate(ratio: th.Tensor, cost_advantages: th.Tensor, clip_range: float, mode: str = "none") -> th.Tensor:
    """The cost surrogate ``S_C``: ``mean(ρ·A_c)`` (``mode="none"``, OmniSafe's P3O) or the pessimistic
    ``mean(max(ρ·A_c, clip(ρ)·A_c))`` (``mode="pessimistic"``, the P3O paper, SafePO-legacy)."""
    if mode == "none":
        return (ratio * cost_advantages).mean()
    if mode == "pessimistic":
        return pessimistic_cost_surrogate(ratio, cost_advantages, clip_range)
    raise ValueError(f"Unknown cost-ratio clipping {mode!r}: use 'none' or 'pessimistic'.")


def exact_kl(old: Distribution, new: Distribution) -> th.Tensor:
    """Mean over states of ``KL(π_old(·|s) ‖ π_new(·|s))``, summed over action dimensions."""
    old_dist, new_dist = old.distribution, new.distribution
    if isinstance(old_dist, list):  # MultiCategorical
        kl = sum(th.distributions.kl_divergence(o, n) for o, n in zip(old_dist, new_dist, strict=True))  # type: ignore[arg-type]
    else:
        kl = th.distributions.kl_divergence(old_dist, new_dist)
        if kl.dim() > 1:  # per-dimension (Gaussian, Bernoulli)
            kl = kl.sum(dim=-1)
    return kl.mean()  # type: ignore[union-attr]


class SafePPOBase(SafeOnPolicyAlgorithm):
    """PPO for constrained MDPs; the shared base of the five safe algorithms.

    Defaults are OmniSafe's (algorithms.md §1.8): 20 000 steps per rollout, minibatches of 64,
    linear actor learning-rate decay from 3e-4, exact-KL early stop at 0.02 after each pass,
    gradient clipping at 40 per param group, critic L2 1e-3, no entropy bonus.

    :param policy: The policy model to use (MlpPolicy, CnnPolicy, MultiInputPolicy)
    :param env: The environment to learn from (if registered in gymnasium, can be str); it must put the
        per-step cost in ``info[cost_info_key]``
    :param learning_rate: actor learning rate, a float or a schedule of the progress remaining (1 to 0)
    :param n_steps: steps per env per rollout
    :param batch_size: minibatch size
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
    :param critic_l2_coef: L2 penalty on the critics' weights (OmniSafe's ``critic_norm_coef``)
    :param max_grad_norm: gradient-norm clip, applied per param group (actor, reward critic, cost critic)
    :param use_sde: use generalized State Dependent Exploration
    :param sde_sample_freq: sample a new gSDE noise matrix every n steps (-1: once per rollout)
    :param target_kl: KL limit for early stopping of the epochs (None: no limit)
    :param kl_check: ``"per_epoch_exact"`` (exact KL over the whole rollout after each pass, as the
        references) or ``"sb3"`` (SB3's approximate KL per minibatch against 1.5·target_kl)
    :param cost_limit: d, the limit on the undiscounted episode cost
    :param cost_gamma: discount of the cost stream (None: ``gamma``)
    :param cost_gae_lambda: GAE λ of the cost stream (None: ``gae_lambda``)
    :param cost_info_key: the ``info`` key holding the per-step cost
    :param ep_cost_source: ``"window"`` (last ``stats_window_size`` episodes) or ``"last_rollout"``
    :param critic_learning_rate: learning rate of the critics (None: the actor's schedule)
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
        learning_rate: float | Schedule = DEFAULT_LEARNING_RATE,
        n_steps: int = 20_000,
        batch_size: int = 64,
        n_epochs: int = 40,
        gamma: float = 0.99,
        gae_lambda: float = 0.95,
        clip_range: float | Schedule = 0.2,
        clip_range_vf: float | Schedule | None = None,
        clip_range_cost_vf: float | Schedule | None = None,
        normalize_advantage: bool = True,
        cost_adv_norm: AdvNorm = "center",
        ent_coef: float = 0.0,
        vf_coef: float = 1.0,
        cost_vf_coef: float | None = None,
        critic_l2_coef: float = 1e-3,
        max_grad_norm: float = 40.0,
        use_sde: bool = False,
        sde_sample_freq: int = -1,
        target_kl: float | None = 0.02,
        kl_check: KLCheck = "per_epoch_exact",
        cost_limit: float = 25.0,
        cost_gamma: float | None = None,
        cost_gae_lambda: float | None = None,
        cost_info_key: str = "cost",
        ep_cost_source: EpCostSource = "window",
        critic_learning_rate: float | Schedule | None = None,
        rollout_buffer_class: Any = None,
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
            critic_learning_rate=critic_learning_rate,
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
        if batch_size < 1:
            raise ValueError(f"batch_size must be >= 1, got {batch_size}.")
        if n_epochs < 1:
            raise ValueError(f"n_epochs must be >= 1, got {n_epochs}.")
        if kl_check not in ("per_epoch_exact", "sb3"):
            raise ValueError(f"kl_check must be 'per_epoch_exact' or 'sb3', got {kl_check!r}.")
        if cost_adv_norm not in ("center", "standardize", "none"):
            raise ValueError(f"cost_adv_norm must be 'center', 'standardize' or 'none', got {cost_adv_norm!r}.")
        if self.env is not None and self.env.num_envs * self.n_steps < 2 and normalize_advantage:
            raise ValueError(
                f"n_steps * n_envs must be > 1 to standardise advantages (n_steps={self.n_steps}, n_envs={self.env.num_envs})."
            )
        self.batch_size = batch_size
        self.n_epochs = n_epochs
        self.clip_range = clip_range
        self.clip_range_vf = clip_range_vf
        self.clip_range_cost_vf = clip_range_cost_vf
        self.normalize_advantage = normalize_advantage
        self.cost_adv_norm: AdvNorm = cost_adv_norm
        self.cost_vf_coef = cost_vf_coef
        self.critic_l2_coef = critic_l2_coef
        self.target_kl = target_kl
        self.kl_check: KLCheck = kl_check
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
    # Hooks: what the five algorithms change
    # ------------------------------------------------------------------------------------------
    def _update_dual(self, jc: float) -> None:
        """Advance the penalty state once per iteration with a fresh ``J_c`` and log what it returns."""
        for key, value in self.dual.update(jc, self.cost_limit).items():
            self.logger.record(f"train/{key}", value)

    def _cost_weight(self, jc: float) -> float:
        """The weight of the cost advantage in the mixed advantage ``(A_r − w·A_c)/(1 + w)``."""
        return self.dual.value

    def _actor_loss(
        self, ratio: th.Tensor, log_ratio: th.Tensor, adv: th.Tensor, cost_adv: th.Tensor, clip_range: float, jc: float
    ) -> tuple[th.Tensor, dict[str, th.Tensor]]:
        """Actor loss to minimise; by default PPO's clipped loss on ``(A_r − w·A_c)/(1 + w)``.

        :return: the loss and extra per-minibatch quantities to average and log (tensors, detached)
        """
        weight = self._cost_weight(jc)
        mixed = (adv - weight * cost_adv) / (1.0 + weight)
        return -clipped_surrogate(ratio, mixed, clip_range), {}

    def _record_penalty_logs(self, jc: float) -> None:
        """Algorithm-specific logs after the update (the multiplier, the penalty, ...)."""

    # ------------------------------------------------------------------------------------------
    # The shared update
    # ------------------------------------------------------------------------------------------
    def _value_loss(self, values: th.Tensor, old_values: th.Tensor, returns: th.Tensor, clip: Any) -> th.Tensor:
        if clip is not None:
            values = old_values + th.clamp(values - old_values, -clip, clip)
        return F.mse_loss(returns, values)

    def _clip_gradients(self) -> None:
        """Clip the gradient norm of each param group (actor, reward critic, cost critic) to ``max_grad_norm``.

        The same as ``clip_grad_norm_`` group by group, but with one norm pass over all gradients (the three
        separate calls cost about twice as much, a few percent of an update).
        """
        grads: list[th.Tensor] = []
        bounds: list[tuple[int, int]] = []
        for group in self.policy.optimizer.param_groups:
            start = len(grads)
            grads.extend(p.grad for p in group["params"] if p.grad is not None)
            bounds.append((start, len(grads)))
        if not grads:
            return
        norms = th._foreach_norm(grads)
        for start, end in bounds:
            if end > start:
                total = th.linalg.vector_norm(th.stack(norms[start:end]))
                th._foreach_mul_(grads[start:end], th.clamp(self.max_grad_norm / (total + 1e-6), max=1.0))

    def train(self) -> None:  # noqa: C901
        """One update from the rollout buffer (algorithms.md §1.5)."""
        self.policy.set_training_mode(True)
        self._update_learning_rate(self.policy.optimizer)
        clip_range = self.clip_range(self._current_progress_remaining)  # type: ignore[operator]
        clip_range_vf = None if self.clip_range_vf is None else self.clip_range_vf(self._current_progress_remaining)  # type: ignore[operator]
        clip_range_cost_vf = (
            None if self.clip_range_cost_vf is None else self.clip_range_cost_vf(self._current_progress_remaining)  # type: ignore[operator]
        )
        cost_vf_coef = self.vf_coef if self.cost_vf_coef is None else self.cost_vf_coef

        # 1. advantages normalised once over the rollout; 2. J_c and the dual update, once
        self.rollout_buffer.normalize_advantages("standardize" if self.normalize_advantage else "none", self.cost_adv_norm)
        jc, fresh = self._current_jc()
        if fresh:
            self._update_dual(jc)
        self.logger.record("train/dual_update_skipped", int(not fresh))

        exact_kl_check = self.target_kl is not None and self.kl_check == "per_epoch_exact"
        if exact_kl_check:
            full = next(self.rollout_buffer.get(None))
            with th.no_grad():
                old_distribution = self.policy.get_distribution(full.observations)

        critic_weights = self.policy.critic_parameters() if self.critic_l2_coef > 0 else []
        # Per-minibatch statistics stay 0-d tensors until the end: no float conversion inside the loop.
        stats: dict[str, list[th.Tensor]] = {}
        approx_kl_divs: list[th.Tensor] = []
        n_skipped = 0
        epochs_run = 0
        kl = 0.0
        continue_training = True
        loss = th.zeros(())
        for epoch in range(self.n_epochs):
            approx_kl_divs = []
            for rollout_data in self.rollout_buffer.get(self.batch_size):
                actions = rollout_data.actions
                if isinstance(self.action_space, spaces.Discrete):
                    actions = rollout_data.actions.long().flatten()

                values, cost_values, log_prob, entropy = self.policy.evaluate_actions_with_cost(
                    rollout_data.observations, actions
                )
                log_ratio = log_prob - rollout_data.old_log_prob
                ratio = th.exp(th.clamp(log_ratio, max=MAX_LOG_RATIO))

                policy_loss, extra = self._actor_loss(
                    ratio, log_ratio, rollout_data.advantages, rollout_data.cost_advantages, clip_range, jc
                )
                value_loss = self._value_loss(values.flatten(), rollout_data.old_values, rollout_data.returns, clip_range_vf)
                cost_value_loss = self._value_loss(
                    cost_values.flatten(), rollout_data.old_cost_values, rollout_data.cost_returns, clip_range_cost_vf
                )
                entropy_loss = -th.mean(-log_prob) if entropy is None else -th.mean(entropy)
                loss = policy_loss + self.ent_coef * entropy_loss + self.vf_coef * value_loss + cost_vf_coef * cost_value_loss
                if critic_weights:
                    loss = loss + self.critic_l2_coef * sum(w.pow(2).sum() for w in critic_weights)

                with th.no_grad():
                    approx_kl_div = th.mean((th.exp(log_ratio) - 1) - log_ratio)
                    approx_kl_divs.append(approx_kl_div)
                    minibatch_stats = {
                        "policy_gradient_loss": policy_loss,
                        "value_loss": value_loss,
                        "cost_value_loss": cost_value_loss,
                        "entropy_loss": entropy_loss,
                        "clip_fraction": th.mean((th.abs(ratio - 1) > clip_range).float()),
                        **extra,
                    }
                    for key, value in minibatch_stats.items():
                        stats.setdefault(key, []).append(value.detach())

                if self.kl_check == "sb3" and self.target_kl is not None and approx_kl_div.item() > 1.5 * self.target_kl:
                    continue_training = False
                    if self.verbose >= 1:
                        print(f"Early stopping at step {epoch} due to reaching max kl: {approx_kl_div.item():.2f}")
                    break

                if not th.isfinite(loss):
                    # Never corrupt the weights with a NaN/Inf step (algorithms.md §7)
                    n_skipped += 1
                    continue
                self.policy.optimizer.zero_grad()
                loss.backward()
                self._clip_gradients()
                self.policy.optimizer.step()

            self._n_updates += 1
            epochs_run += 1
            if exact_kl_check:
                with th.no_grad():
                    kl = exact_kl(old_distribution, self.policy.get_distribution(full.observations)).item()
                if kl > self.target_kl:  # type: ignore[operator]
                    continue_training = False
                    if self.verbose >= 1:
                        print(f"Early stopping after epoch {epoch}: KL {kl:.4f} > target_kl {self.target_kl}")
            if not continue_training:
                break

        buffer = self.rollout_buffer
        for key, values_ in stats.items():  # SB3's keys (policy_gradient_loss, value_loss, ...) and the algorithm's
            self.logger.record(f"train/{key}", th.stack(values_).float().mean().item())
        self.logger.record("train/approx_kl", th.stack(approx_kl_divs).mean().item() if approx_kl_divs else 0.0)
        if exact_kl_check:
            self.logger.record("train/kl", kl)
        self.logger.record("train/loss", loss.item())
        self.logger.record("train/explained_variance", explained_variance(buffer.values.flatten(), buffer.returns.flatten()))
        self.logger.record(
            "train/cost_explained_variance",
            explained_variance(buffer.cost_values.flatten(), buffer.cost_returns.flatten()),
        )
        if hasattr(self.policy, "log_std"):
            self.logger.record("train/std", th.exp(self.policy.log_std).mean().item())
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/n_epochs_run", epochs_run)
        self.logger.record("train/clip_range", clip_range)
        if clip_range_vf is not None:
            self.logger.record("train/clip_range_vf", clip_range_vf)
        if n_skipped:
            self.logger.record("train/skipped_nonfinite", n_skipped)
        self.logger.record("train/ep_cost_estimate", jc)
        self.logger.record("train/cost_limit", self.cost_limit)
        self.logger.record("train/cost_violation", jc - self.cost_limit)
        self._record_penalty_logs(jc)
