"""Pieces of the shared update (``docs/algorithms/common.rst``, "One iteration"): the record of what one update
did, per-group gradient clipping, and the check of the update-schedule settings."""

from __future__ import annotations

import inspect
import warnings
from typing import Any

import numpy as np
import torch as th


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


def clip_grad_norm_per_group(param_groups: list[dict[str, Any]], max_norm: float) -> None:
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


def signature_defaults(cls: type, names: Any) -> dict[str, Any]:
    """The defaults of the constructor arguments ``names`` of ``cls`` (those that have one)."""
    parameters = inspect.signature(cls.__init__).parameters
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
