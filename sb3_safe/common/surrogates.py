"""The surrogate objectives and the KL of the PPO-style updates (``docs/algorithms/common.rst``, "Surrogates").

``S_R`` (PPO's clipped reward surrogate), the cost surrogate ``S_C`` in its unclipped and pessimistic forms, the
factor of ``J_c − d`` in a penalty's violation, and the exact KL between the old and the new policy.
"""

from __future__ import annotations

from typing import Literal

import torch as th
from stable_baselines3.common.distributions import Distribution
from torch.nn import functional as F

#: a torch action distribution as SB3's ``Distribution.distribution`` holds it (a list for MultiDiscrete)
TorchDistribution = th.distributions.Distribution | list[th.distributions.Distribution]
#: an SB3 ``Distribution`` or the torch distribution it holds
AnyDistribution = Distribution | TorchDistribution

#: ratio = exp(log_ratio) with log_ratio clamped here: an unclipped cost surrogate ρ·A_c stays finite
MAX_LOG_RATIO = 20.0


def clipped_surrogate(ratio: th.Tensor, advantages: th.Tensor, clip_range: float) -> th.Tensor:
    """PPO's clipped surrogate ``mean(min(ρ·A, clip(ρ, 1±ε)·A))`` (to maximise)."""
    return th.min(advantages * ratio, advantages * th.clamp(ratio, 1 - clip_range, 1 + clip_range)).mean()


def pessimistic_cost_surrogate(ratio: th.Tensor, cost_advantages: th.Tensor, clip_range: float) -> th.Tensor:
    """``mean(max(ρ·A_c, clip(ρ)·A_c))``: the cost surrogate of SafePO-legacy and the P3O paper; with cost
    advantages ``(batch, k)`` one surrogate per constraint, shape ``(k,)``."""
    if cost_advantages.ndim > 1:
        ratio = ratio.unsqueeze(-1)
        clipped = th.clamp(ratio, 1 - clip_range, 1 + clip_range)
        return th.max(cost_advantages * ratio, cost_advantages * clipped).mean(dim=0)
    return th.max(cost_advantages * ratio, cost_advantages * th.clamp(ratio, 1 - clip_range, 1 + clip_range)).mean()


def cost_surrogate(ratio: th.Tensor, cost_advantages: th.Tensor, clip_range: float, mode: str = "none") -> th.Tensor:
    """The cost surrogate ``S_C``: ``mean(ρ·A_c)`` (``mode="none"``, OmniSafe's P3O) or the pessimistic
    ``mean(max(ρ·A_c, clip(ρ)·A_c))`` (``mode="pessimistic"``, the P3O paper, SafePO-legacy); with cost
    advantages ``(batch, k)`` one per constraint, shape ``(k,)``."""
    if mode == "none":
        if cost_advantages.ndim > 1:
            return (ratio.unsqueeze(-1) * cost_advantages).mean(dim=0)
        return (ratio * cost_advantages).mean()
    if mode == "pessimistic":
        return pessimistic_cost_surrogate(ratio, cost_advantages, clip_range)
    raise ValueError(f"Unknown cost-ratio clipping {mode!r}: use 'none' or 'pessimistic'.")


def weighted_cost(cost_terms: th.Tensor, weight: float | th.Tensor) -> th.Tensor:
    """``w·x`` for one constraint (``weight`` a float), ``Σ_i w_i·x_i`` over the last axis for k (``weight`` a
    tensor of k): the weighted cost advantage of a mixed advantage ``(A_r − Σ_i w_i·A_c,i)/(1 + Σ_i w_i)``, or
    the weighted sum of k cost surrogates (``docs/algorithms/constraints.rst``)."""
    if isinstance(weight, th.Tensor):
        return (cost_terms * weight).sum(dim=-1)
    return weight * cost_terms


def total_weight(weight: float | th.Tensor) -> float | th.Tensor:
    """``w`` for one constraint, ``Σ_i w_i`` for k: the normaliser ``1 + Σ_i w_i`` of a mixed advantage."""
    return weight.sum() if isinstance(weight, th.Tensor) else weight


def mixed_advantage(advantages: th.Tensor, cost_advantages: th.Tensor, weight: float | th.Tensor) -> th.Tensor:
    """The Lagrangian's mixed advantage ``(A_r − w·A_c)/(1 + w)``; with k constraints (``weight`` a tensor of k,
    ``cost_advantages`` ``(batch, k)``) ``(A_r − Σ_i w_i·A_c,i)/(1 + Σ_i w_i)``."""
    return (advantages - weighted_cost(cost_advantages, weight)) / (1.0 + total_weight(weight))


def clipped_value_loss(values: th.Tensor, old_values: th.Tensor, returns: th.Tensor, clip: float | None) -> th.Tensor:
    """A critic's MSE loss, its values clipped to ``old ± clip`` first (SB3's PPO ``clip_range_vf``; None: off)."""
    if clip is not None:
        values = old_values + th.clamp(values - old_values, -clip, clip)
    return F.mse_loss(returns, values)


def resolve_violation_scale(scale: float | str, gamma: float) -> float:
    """The factor ``s`` of ``J_c − d`` in a penalty's violation ``S_C + s·(J_c − d)`` (P3O, P2BPO): a number, or
    ``"1-gamma"`` for ``1 − γ`` (which puts the episode-cost gap on the scale of a per-step advantage)."""
    if scale == "1-gamma":
        return 1.0 - gamma
    if isinstance(scale, (int, float)) and not isinstance(scale, bool):
        return float(scale)
    raise ValueError(f"violation_scale must be a number or '1-gamma', got {scale!r}.")


def exact_kl(old: AnyDistribution, new: AnyDistribution, dims: Literal["sum", "mean"] = "sum") -> th.Tensor:
    """Mean over states of ``KL(π_old(·|s) ‖ π_new(·|s))``.

    ``old`` and ``new`` are SB3 ``Distribution`` objects or the torch distributions they hold
    (``Distribution.distribution``). Keep the *torch* distribution of the old policy: a policy's SB3
    ``Distribution`` object is reused by every ``get_distribution`` call, so an old one held across a later call
    would silently hold the new policy's distribution (and the KL would be 0).

    :param dims: how a factorised distribution's per-dimension KLs combine: ``"sum"`` (the KL of the joint
        distribution; OmniSafe) or ``"mean"`` (averaged over action dimensions, as SafePO-legacy's
        ``kl_divergence(...).mean()``)
    """
    old_dist, new_dist = _torch_distribution(old), _torch_distribution(new)
    if isinstance(old_dist, list) or isinstance(new_dist, list):  # MultiCategorical
        assert isinstance(old_dist, list) and isinstance(new_dist, list)
        kls = [th.distributions.kl_divergence(o, n) for o, n in zip(old_dist, new_dist, strict=True)]
        kl = kls[0]
        for term in kls[1:]:
            kl = kl + term
    else:
        kl = th.distributions.kl_divergence(old_dist, new_dist)
        if kl.dim() > 1:  # per-dimension (Gaussian, Bernoulli)
            kl = kl.sum(dim=-1) if dims == "sum" else kl.mean(dim=-1)
    return kl.mean()


def _torch_distribution(distribution: AnyDistribution) -> TorchDistribution:
    """The torch distribution an SB3 ``Distribution`` holds (a torch distribution itself is returned as it is)."""
    return distribution.distribution if isinstance(distribution, Distribution) else distribution
