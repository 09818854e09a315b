"""The update's shared pieces (``docs/algorithms/common.rst``, "One iteration"): what every safe on-policy update
does around its rule (:class:`SafeUpdateMixin`, inherited by
:class:`~sb3_safe.common.on_policy_algorithm.SafeOnPolicyAlgorithm`), the record of what one update did, per-group
gradient clipping, and the checks of the update-schedule settings.

The rules themselves are in :mod:`sb3_safe.common.ppo_base` (PPO-style) and
:mod:`sb3_safe.common.trust_region_algorithm` (trust-region).
"""

from __future__ import annotations

import inspect
import warnings
from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING, Any, Literal, get_args

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.utils import explained_variance
from torch import nn

from sb3_safe.common.buffers import AdvNorm, CostSamples
from sb3_safe.common.penalty_state import CostValue

if TYPE_CHECKING:
    from stable_baselines3.common.logger import Logger
    from stable_baselines3.common.vec_env import VecEnv

    from sb3_safe.common.buffers import CostDictRolloutBuffer, CostRolloutBuffer
    from sb3_safe.common.penalty_state import PenaltyState
    from sb3_safe.common.policies import CostActorCriticPolicy

ADV_NORMS = ("center", "standardize", "none")


class SafeUpdateMixin:
    """What every safe on-policy update does around its rule, so that the PPO-style and the trust-region bases
    hold only their rule: the start of ``train()`` (training mode, learning rates, the advantages normalised once,
    this iteration's ``J_c`` and the penalty update), the batch's actions, the critics' L2 term, a checked gradient
    step, and the logging tail.

    It uses :class:`~sb3_safe.common.on_policy_algorithm.SafeOnPolicyAlgorithm`'s attributes (annotated below),
    which inherits it; the bases set ``normalize_advantage``, ``cost_adv_norm`` and ``critic_l2_coef``
    (:meth:`_set_advantage_normalization`).
    """

    policy: CostActorCriticPolicy
    rollout_buffer: CostRolloutBuffer | CostDictRolloutBuffer
    penalty_state: PenaltyState
    action_space: spaces.Space
    env: VecEnv | None
    logger: Logger
    n_steps: int
    cost_limit: float | list[float]
    n_costs: int
    cost_limits: np.ndarray
    ep_cost_confidence: float
    max_grad_norm: float | None
    normalize_advantage: bool
    cost_adv_norm: AdvNorm
    critic_l2_coef: float
    _n_updates: int
    device: th.device
    _single_cost_limit: float

    if TYPE_CHECKING:  # SafeOnPolicyAlgorithm's

        def _update_learning_rate(self, optimizers: list[th.optim.Optimizer] | th.optim.Optimizer) -> None: ...

        def _current_jc(self) -> tuple[CostValue, bool]: ...

    def _set_advantage_normalization(self, normalize_advantage: bool, cost_adv_norm: AdvNorm) -> None:
        """Check and set how ``train()`` normalises the two advantage streams over the rollout."""
        if cost_adv_norm not in ADV_NORMS:
            raise ValueError(f"cost_adv_norm must be 'center', 'standardize' or 'none', got {cost_adv_norm!r}.")
        if self.env is not None and self.env.num_envs * self.n_steps < 2 and normalize_advantage:
            raise ValueError(
                f"n_steps * n_envs must be > 1 to standardise advantages (n_steps={self.n_steps}, n_envs={self.env.num_envs})."
            )
        self.normalize_advantage = normalize_advantage
        self.cost_adv_norm = cost_adv_norm

    def _start_update(self) -> CostValue:
        """The start of every ``train()``: training mode and learning rates, both advantage streams normalised once
        over the rollout, then this iteration's ``J_c`` and, when it is fresh, the penalty update.

        :return: this iteration's ``J_c`` (an array of k with k constraints)
        """
        self.policy.set_training_mode(True)
        self._update_learning_rate(self.policy.optimizer)
        self.rollout_buffer.normalize_advantages("standardize" if self.normalize_advantage else "none", self.cost_adv_norm)
        jc, fresh = self._current_jc()
        if fresh:
            self._update_penalty_state(jc)
        self.logger.record("train/penalty_update_skipped", int(not fresh))
        return jc

    def _update_penalty_state(self, jc: CostValue) -> None:
        """Advance the penalty state once per iteration with a fresh ``J_c`` and log what it returns."""
        limit = self.cost_limits if self.n_costs > 1 else self.cost_limit
        for key, value in self.penalty_state.update(jc, limit).items():  # type: ignore[arg-type]
            self.logger.record(f"train/{key}", value)

    def _penalty_values(self) -> float | th.Tensor:
        """The penalty state's coefficient: a float for one constraint, a float32 tensor of k for k."""
        if self.n_costs == 1:
            return self.penalty_state.value
        return self._per_constraint(self.penalty_state.values)

    def _per_constraint(self, values: CostValue | Sequence[float]) -> th.Tensor:
        """k per-constraint numbers (``J_c``, the limits, weights) as a float32 tensor on the policy's device."""
        return th.as_tensor(np.asarray(values, dtype=np.float32), device=self.device)

    def _limit_gap(self, jc: CostValue) -> float | th.Tensor:
        """``J_c − d``: a float for one constraint, a float32 tensor of k for k."""
        if self.n_costs == 1:
            return float(jc) - self._single_cost_limit
        return self._per_constraint(np.asarray(jc, dtype=np.float64) - self.cost_limits)

    def _batch_actions(self, rollout_data: CostSamples) -> th.Tensor:
        """The batch's actions in the shape the distribution expects (Discrete: a flat long tensor)."""
        if isinstance(self.action_space, spaces.Discrete):
            return rollout_data.actions.long().flatten()
        return rollout_data.actions

    def _critic_l2(self) -> th.Tensor | float:
        """``critic_l2_coef · Σ‖θ‖²`` over every critic parameter (OmniSafe's ``critic_norm_coef``)."""
        if self.critic_l2_coef <= 0:
            return 0.0
        return self.critic_l2_coef * sum(w.pow(2).sum() for w in self.policy.critic_parameters())

    def _clip_gradients(self) -> None:
        """Clip the gradient norm of each param group (actor, reward critic, cost critic) to ``max_grad_norm``."""
        if self.max_grad_norm is not None:
            clip_grad_norm_per_group(self.policy.optimizer.param_groups, self.max_grad_norm)

    def _gradient_step(self, loss: th.Tensor, frozen: Iterable[nn.Parameter] = ()) -> bool:
        """One optimizer step on ``loss`` with per-group gradient clipping; a non-finite loss is skipped (never
        corrupt the weights with a NaN/Inf step). The ``frozen`` parameters' gradients are dropped before the step.

        :return: whether the step was taken
        """
        if not th.isfinite(loss):
            return False
        self.policy.optimizer.zero_grad()
        loss.backward()
        for param in frozen:
            param.grad = None
        self._clip_gradients()
        self.policy.optimizer.step()
        return True

    def _record_shared_update_logs(self, jc: CostValue) -> None:
        """The logging tail of every update: both critics' explained variance, the std, the update count and the
        constraint (``J_c``, the limit, the violation; with ``ep_cost_confidence`` above 0 also the plain mean of the
        source's episode costs, ``ep_cost_source_mean``); with k constraints the cost entries per constraint, with
        the suffix ``_<i>``."""
        buffer = self.rollout_buffer
        means = self.episode_cost_estimate(confidence=0.0) if self.ep_cost_confidence > 0 else None  # type: ignore[attr-defined]
        self.logger.record("train/explained_variance", explained_variance(buffer.values.flatten(), buffer.returns.flatten()))
        if hasattr(self.policy, "log_std"):
            self.logger.record("train/std", th.exp(self.policy.log_std).mean().item())
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        if self.n_costs == 1:
            self.logger.record(
                "train/cost_explained_variance",
                explained_variance(buffer.cost_values.flatten(), buffer.cost_returns.flatten()),
            )
            self.logger.record("train/ep_cost_estimate", jc)
            if means is not None:
                self.logger.record("train/ep_cost_source_mean", means)
            self.logger.record("train/cost_limit", self.cost_limit)
            self.logger.record("train/cost_violation", jc - self.cost_limit)  # type: ignore[operator]
            return
        jcs = np.asarray(jc, dtype=np.float64)
        for index in range(self.n_costs):
            self.logger.record(
                f"train/cost_explained_variance_{index}",
                explained_variance(buffer.cost_values[..., index].flatten(), buffer.cost_returns[..., index].flatten()),
            )
            self.logger.record(f"train/ep_cost_estimate_{index}", float(jcs[index]))
            if means is not None:
                self.logger.record(f"train/ep_cost_source_mean_{index}", float(means[index]))  # type: ignore[index]
            self.logger.record(f"train/cost_limit_{index}", float(self.cost_limits[index]))
            self.logger.record(f"train/cost_violation_{index}", float(jcs[index] - self.cost_limits[index]))

    def _per_constraint_statistics(self, extra: dict[str, th.Tensor]) -> dict[str, th.Tensor]:
        """An update's extra per-batch statistics, detached; with k constraints an entry of k values (one per
        constraint) becomes ``<key>_<i>``, and a ``cost_weight`` of k also its sum ``cost_weight``."""
        stats: dict[str, th.Tensor] = {}
        for key, value in extra.items():
            if self.n_costs > 1 and value.ndim == 1:
                stats.update({f"{key}_{index}": item for index, item in enumerate(value.detach())})
                if key == "cost_weight":
                    stats[key] = value.detach().sum()
            else:
                stats[key] = value.detach()
        return stats

    def _record_per_constraint(self, key: str, values: np.ndarray) -> None:
        """Log ``key`` (one constraint), or ``<key>_<i>`` for each of k constraints."""
        if self.n_costs == 1:
            self.logger.record(key, float(values[0]))
            return
        for index, value in enumerate(values):
            self.logger.record(f"{key}_{index}", float(value))

    def _record_cost_weight(self, weight: float | th.Tensor) -> None:
        """Log ``train/cost_weight``; with k constraints ``train/cost_weight_<i>`` for each, and their sum as
        ``train/cost_weight``."""
        if isinstance(weight, th.Tensor):
            for index, value in enumerate(weight.detach().cpu().reshape(-1).tolist()):
                self.logger.record(f"train/cost_weight_{index}", value)
            self.logger.record("train/cost_weight", float(weight.sum()))
        else:
            self.logger.record("train/cost_weight", weight)


class UpdateRecord:
    """What one update did: per-batch statistics (0-d tensors until the end), step counts, the last KL and loss."""

    def __init__(self) -> None:
        self.stats: dict[str, list[th.Tensor]] = {}
        self.approx_kls: list[th.Tensor] = []
        self.actor_updates = 0
        self.critic_updates = 0
        self.epochs_run = 0
        self.skipped = 0
        self.kl = 0.0
        self.loss = th.zeros(())

    def add(self, batch_stats: dict[str, th.Tensor], approx_kl: th.Tensor, **more: th.Tensor) -> None:
        """Record one batch's statistics and approximate KL."""
        self.approx_kls.append(approx_kl)
        for key, value in {**batch_stats, **more}.items():
            self.stats.setdefault(key, []).append(value)


def clip_grad_norm_per_group(param_groups: Sequence[dict[str, Any]], max_norm: float) -> None:
    """Clip the gradient norm of each param group to ``max_norm`` (actor, reward critic, cost critic separately).

    The same as ``torch.nn.utils.clip_grad_norm_`` group by group, but with one norm pass over all gradients (the
    three separate calls cost about twice as much, a few percent of an update).
    """
    grads: list[th.Tensor] = []
    bounds: list[tuple[int, int]] = []
    for group in param_groups:
        start = len(grads)
        grads.extend(p.grad for p in group["params"] if p.grad is not None)
        bounds.append((start, len(grads)))
    if not grads:
        return
    norms = th._foreach_norm(grads)
    for start, end in bounds:
        if end > start:
            total = th.linalg.vector_norm(th.stack(norms[start:end]))
            th._foreach_mul_(grads[start:end], th.clamp(max_norm / (total + 1e-6), max=1.0))


def validate_update_schedule(
    actor_epochs: int | None, actor_batch_size: int | None, critic_epochs: int | None, critic_batch_size: int | None
) -> None:
    """The separate actor/critic schedule is on when ``critic_batch_size`` is set; its other three settings have no
    meaning in the joint loop, so setting them without it is an error, not a silent no-op."""
    values = {
        "actor_epochs": actor_epochs,
        "actor_batch_size": actor_batch_size,
        "critic_epochs": critic_epochs,
        "critic_batch_size": critic_batch_size,
    }
    if critic_batch_size is None:
        given = [name for name in ("actor_epochs", "actor_batch_size", "critic_epochs") if values[name] is not None]
        if given:
            raise ValueError(
                f"{', '.join(given)} set without critic_batch_size: the separate actor/critic update schedule is "
                "on only when critic_batch_size is set (e.g. critic_batch_size=1875 for 16 minibatches of a 30 000 "
                f"step rollout). Set it, or remove {', '.join(given)} to use the joint loop (n_epochs, batch_size)."
            )
    for name, value in values.items():
        if value is not None and (not isinstance(value, (int, np.integer)) or isinstance(value, bool) or value < 1):
            raise ValueError(f"{name} must be a positive integer or None, got {value!r}.")


#: how the PPO loop checks ``target_kl`` (``SafePPOBase``'s ``kl_check``)
KLCheck = Literal["per_epoch_exact", "per_epoch_exact_dim_mean", "sb3"]


def validate_ppo_loop(batch_size: int, n_epochs: int, kl_check: str, *separate: int | None) -> None:
    """The PPO loop's sizes, KL check and separate schedule (``actor_epochs, actor_batch_size, critic_epochs,
    critic_batch_size``: :func:`validate_update_schedule`), or a ValueError naming the bad one."""
    validate_update_schedule(*separate)
    for name, value in (("batch_size", batch_size), ("n_epochs", n_epochs)):
        if value < 1:
            raise ValueError(f"{name} must be >= 1, got {value}.")
    if kl_check not in get_args(KLCheck):
        raise ValueError(f"kl_check must be 'per_epoch_exact', 'per_epoch_exact_dim_mean' or 'sb3', got {kl_check!r}.")


def signature_defaults(cls: type, names: Iterable[str]) -> dict[str, Any]:
    """The defaults of the constructor arguments ``names`` of ``cls`` (those that have one)."""
    parameters = inspect.signature(cls).parameters
    return {
        name: parameters[name].default
        for name in names
        if name in parameters and parameters[name].default is not inspect.Parameter.empty
    }


def warn_about_batch_sizes(sizes: dict[str, int], n_steps: int, n_envs: int, defaults: dict[str, Any] | None = None) -> None:
    """Warn (as SB3's PPO does) when a batch size is larger than the rollout or leaves a truncated last batch.

    A size the user did not set (equal to its default in ``defaults``) that is larger than the rollout is not warned
    about: the whole rollout is then one batch, as each ``batch_size`` documents (``CPO(..., n_steps=64)`` must not
    warn about the 128 it never asked for).

    :param sizes: the batch sizes in use, by parameter name
    :param n_steps: steps per env per rollout
    :param n_envs: number of envs
    :param defaults: the constructor's defaults of these sizes, by parameter name
    """
    defaults = defaults or {}
    rollout = n_steps * n_envs
    for name, size in sizes.items():
        default = name in defaults and size == defaults[name]
        if size > rollout:
            if default:
                continue
            warnings.warn(
                f"{name}={size} is larger than the rollout (n_steps * n_envs = {n_steps} * {n_envs} = {rollout}): "
                f"every pass is one batch of the whole rollout. Use {name} <= {rollout}, or a longer rollout.",
                stacklevel=4,
            )
        elif rollout % size:
            given = f"{name}={size}" + (" (the default)" if default else "")
            warnings.warn(
                f"{given} does not divide the rollout (n_steps * n_envs = {n_steps} * {n_envs} = {rollout}): after "
                f"every {rollout // size} full batches there is a truncated batch of {rollout % size} samples. "
                f"Choose a {name} that divides {rollout}, or an n_steps that {size} divides.",
                stacklevel=4,
            )
