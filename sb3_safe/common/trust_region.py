"""The mathematics of the trust-region steps of CPO, PCPO and TRPOLag (``docs/algorithms/cpo.rst``).

Pure functions on flat parameter-space vectors, so each is tested on worked numbers:

* :func:`fisher_vector_product` builds ``v ↦ (H + damping·I)·v`` from the KL between the old and the current
  policy (its Hessian at the old parameters is the Fisher matrix ``H``), with sb3-contrib's ``flat_grad``;
  :func:`conjugate_gradient` solves ``(H + damping·I)·x = g`` with sb3-contrib's conjugate-gradient solver;
* :func:`cpo_step` is the closed-form solution of CPO's linear-quadratic problem through its dual;
* :func:`pcpo_step` is PCPO's reward step followed by the projection onto the linearised constraint;
* :func:`backtracking_line_search` shrinks a step until it meets the KL, reward and cost conditions.

Sign convention: ``g`` is the gradient of the reward surrogate (to *increase*), ``b`` the gradient of the
cost surrogate (to keep down), ``c`` the constraint value (> 0: violated), ``x = H⁻¹g``, ``p = H⁻¹b``,
``q = gᵀH⁻¹g``, ``r = gᵀH⁻¹b``, ``s = bᵀH⁻¹b``, ``δ`` the trust-region size (``target_kl``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Literal

import torch as th
from sb3_contrib.common.utils import conjugate_gradient_solver, flat_grad
from torch import nn

#: the small number the references add to denominators (OmniSafe and SafePO-legacy: 1e-8)
EPS = 1e-8

Projection = Literal["kl", "l2"]


def fisher_vector_product(kl: th.Tensor, params: Sequence[nn.Parameter], damping: float) -> Callable[[th.Tensor], th.Tensor]:
    """The damped Fisher-vector product ``v ↦ (H + damping·I)·v``, ``H`` the Hessian of ``kl`` in ``params``.

    ``kl`` must be the KL between a fixed copy of the policy and the current one (with gradients), evaluated at
    equal parameters: its gradient is zero there and its Hessian is the Fisher information matrix. The KL's
    gradient is built once (with ``create_graph``) and reused by every product, as sb3-contrib's TRPO does.
    """
    grad_kl = th.cat([g.reshape(-1) for g in th.autograd.grad(kl, list(params), create_graph=True)])

    def product(vector: th.Tensor) -> th.Tensor:
        return flat_grad((grad_kl * vector).sum(), params, retain_graph=True) + damping * vector

    return product


def conjugate_gradient(fvp: Callable[[th.Tensor], th.Tensor], b: th.Tensor, max_iter: int) -> th.Tensor:
    """Approximately solve ``fvp(x) = b`` with sb3-contrib's conjugate-gradient solver.

    The solver starts from ``1e-4·randn`` (not 0), drawn from torch's global generator: a run is reproducible
    for a given seed, and two solves of the same system differ by about 1e-4 (``docs/algorithms/cpo.rst``,
    "What differs from the references").
    """
    return conjugate_gradient_solver(fvp, b, max_iter=max_iter)


def trust_region_scale(q: float, target_kl: float) -> float:
    """The step length ``√(2δ/q)`` that puts ``√(2δ/q)·x`` on the trust region's boundary (``½ xᵀHx = δ``)."""
    return math.sqrt(2.0 * target_kl / (q + EPS))


@dataclass
class CPOSolution:
    """The solution of CPO's approximate problem ``max gᵀd s.t. c + bᵀd ≤ 0, ½ dᵀHd ≤ δ``.

    ``case``: 4 (the cost gradient vanishes and the constraint is met: a TRPO step), 3 (the whole trust region is
    feasible: a TRPO step), 2 (feasible, the constraint's boundary cuts the trust region), 1 (infeasible, but part
    of the trust region is feasible: recovery on the boundary), 0 (no feasible point in the trust region: a pure
    cost-decreasing step). ``lambda_star`` and ``nu_star`` are the dual variables of the KL and the cost
    constraint; the step is ``(x − ν*·p)/λ*`` (cases 1–4) or ``−√(2δ/s)·p`` (case 0).
    """

    step: th.Tensor
    case: int
    lambda_star: float
    nu_star: float
    A: float
    B: float


def cpo_case(b_squared_norm: float, c: float, q: float, r: float, s: float, target_kl: float) -> tuple[int, float, float]:
    """The case of CPO's problem (see :class:`CPOSolution`) and ``A = q − r²/s``, ``B = 2δ − c²/s``."""
    if b_squared_norm <= 1e-6 and c < 0:
        return 4, 0.0, 0.0
    A = q - r * r / (s + EPS)
    B = 2.0 * target_kl - c * c / (s + EPS)
    if c < 0:
        return (3 if B < 0 else 2), A, B
    return (1 if B >= 0 else 0), A, B


def _dual_branches(A: float, B: float, q: float, r: float, s: float, c: float, target_kl: float) -> tuple[float, float, bool]:
    """λ* of cases 1 and 2: the better of the dual's two branches, each maximised on its own interval.

    With ``ν(λ) = (λc + r)₊/s``, the branch ``a`` (cost constraint active, ``λc + r > 0``) has the dual value
    ``f_a(λ) = −½(A/λ + Bλ) + rc/s`` and the branch ``b`` (inactive) ``f_b(λ) = −½(q/λ + 2δλ)``; each is concave
    in λ > 0 with its maximum at ``√(A/B)`` resp. ``√(q/2δ)``, so the constrained maximiser is that point clipped
    to the branch's interval. ``A ≥ 0`` holds for exact inverses (Cauchy-Schwarz); a slightly negative ``A`` from
    conjugate gradient is taken as 0. :return: ``(λ*, ν*, whether branch a won)``
    """
    A = max(A, 0.0)

    def f_a(lam: float) -> float:
        return -0.5 * (A / (lam + EPS) + B * lam) + r * c / (s + EPS)

    def f_b(lam: float) -> float:
        return -0.5 * (q / (lam + EPS) + 2.0 * target_kl * lam)

    # the branch boundary λc + r = 0, i.e. λ = −r/c (c = 0: the sign of r decides for every λ)
    if c != 0:
        boundary = -r / c
    else:
        boundary = -math.inf if r > 0 else math.inf
    if c < 0:  # branch a: λ ∈ [0, −r/c], branch b: λ ∈ [−r/c, ∞)
        interval_a, interval_b = (0.0, boundary), (max(boundary, 0.0), math.inf)
    else:  # branch a: λ ∈ [−r/c, ∞), branch b: λ ∈ [0, −r/c]
        interval_a, interval_b = (max(boundary, 0.0), math.inf), (0.0, boundary)
    lam_a = math.sqrt(A / B) if B > 0 else math.inf
    lam_b = math.sqrt(q / (2.0 * target_kl))
    candidates = []
    for branch_a, lam, (low, high), f in ((True, lam_a, interval_a, f_a), (False, lam_b, interval_b, f_b)):
        if low <= high:  # a non-empty interval
            lam = min(max(lam, low), high)
            if math.isfinite(lam):
                candidates.append((f(lam), branch_a, lam))
    if not candidates:  # cannot happen for s > 0; keep the TRPO multiplier
        candidates.append((0.0, False, lam_b))
    _, branch_a, lam_star = max(candidates)
    nu_star = max(lam_star * c + r, 0.0) / (s + EPS)
    return lam_star, nu_star, branch_a


def cpo_step(
    x: th.Tensor, p: th.Tensor, q: float, r: float, s: float, c: float, target_kl: float, b_squared_norm: float
) -> CPOSolution:
    """CPO's step (Achiam et al. 2017, section 6.1 and appendix 10.2) from ``x = H⁻¹g`` and ``p = H⁻¹b``.

    The paper writes the closed form for the gradient of the *loss*; here ``g`` is the gradient of the reward
    surrogate, so ``r`` has the opposite sign: ``ν* = (λ*c + r)₊/s`` and the active branch is ``λc + r > 0``.
    ``docs/algorithms/cpo.rst``, "The dual solution" derives it and gives the worked numbers of the tests.
    """
    q = max(q, 0.0)
    case, A, B = cpo_case(b_squared_norm, c, q, r, s, target_kl)
    if case in (3, 4):
        lam_star = math.sqrt(q / (2.0 * target_kl))
        return CPOSolution(x / (lam_star + EPS), case, lam_star, 0.0, A, B)
    if case == 0:
        nu_star = math.sqrt(2.0 * target_kl / (s + EPS))
        return CPOSolution(-nu_star * p, case, 0.0, nu_star, A, B)
    lam_star, nu_star, branch_a = _dual_branches(A, B, q, r, s, c, target_kl)
    if branch_a and A <= 1e-8 * q:
        # g and b parallel in the H-metric: only the cost constraint binds (λ* = 0) and the optimum is the limit of
        # (x − ν*p)/λ* as λ* → 0, the point −(c/s)·p on the cost boundary (the quotient itself is 0/0 here)
        return CPOSolution(-(c / (s + EPS)) * p, case, 0.0, r / (s + EPS), A, B)
    return CPOSolution((x - nu_star * p) / (lam_star + EPS), case, lam_star, nu_star, A, B)


def pcpo_step(
    x: th.Tensor, p: th.Tensor, b: th.Tensor, q: float, c: float, target_kl: float, projection: Projection = "kl"
) -> tuple[th.Tensor, float, float]:
    """PCPO's step (Yang et al. 2020, eq. 6 and 7): the TRPO reward step, then the projection onto the
    linearised constraint set ``{d : c + bᵀd ≤ 0}`` in the KL (``H``) or the L2 norm.

    ``d½ = √(2δ/q)·x``; ``d = d½ − max(0, (c + bᵀd½)/(bᵀL⁻¹b))·L⁻¹b`` with ``L = H`` (``"kl"``: ``L⁻¹b = p``) or
    ``L = I`` (``"l2"``: ``L⁻¹b = b``).

    :return: the step, the reward step's length ``√(2δ/q)`` and the projection's coefficient (≥ 0)
    """
    scale = trust_region_scale(q, target_kl)
    half = scale * x
    if projection == "kl":
        direction = p
    elif projection == "l2":
        direction = b
    else:
        raise ValueError(f"projection must be 'kl' or 'l2', got {projection!r}.")
    coefficient = max(0.0, (c + float(b @ half)) / (float(b @ direction) + EPS))
    return half - coefficient * direction, scale, coefficient


@dataclass
class LineSearchPoint:
    """What a candidate step does to the surrogates and the policy: the reward surrogate's improvement (> 0:
    better), the cost surrogate's change (> 0: more cost) and the KL between the old and the new policy."""

    reward_improvement: float
    cost_change: float
    kl: float

    def finite(self) -> bool:
        return all(math.isfinite(v) for v in (self.reward_improvement, self.cost_change, self.kl))


def backtracking_line_search(
    evaluate: Callable[[float], LineSearchPoint],
    max_iter: int,
    shrink: float,
    kl_limit: float,
    require_improvement: bool = True,
    cost_change_limit: float | None = None,
) -> tuple[float, int, LineSearchPoint | None]:
    """Try the fractions ``1, shrink, shrink², …`` of a step; accept the first whose point is finite, has
    ``kl ≤ kl_limit``, a reward improvement ``≥ 0`` (when ``require_improvement``) and a cost change
    ``≤ cost_change_limit`` (when given).

    :param evaluate: the point of the step scaled by a fraction
    :return: the accepted fraction (0.0 when none was), its 1-based iteration (0: none) and its point (the last
        one tried when none was accepted)
    """
    fraction = 1.0
    point = None
    for iteration in range(1, max_iter + 1):
        point = evaluate(fraction)
        if (
            point.finite()
            and point.kl <= kl_limit
            and (not require_improvement or point.reward_improvement >= 0)
            and (cost_change_limit is None or point.cost_change <= cost_change_limit)
        ):
            return fraction, iteration, point
        fraction *= shrink
    return 0.0, 0, point


def constraint_value(jc: float, cost_limit: float, scale: float | str, mean_episode_length: float | None) -> float:
    """CPO's and PCPO's ``c = s·(J_c − d)``: ``violation_scale`` a number (OmniSafe: 1) or ``"1/ep_len"``
    (SafePO-legacy: ``(J_c − d)/mean episode length``, the gap per step)."""
    if scale == "1/ep_len":
        if mean_episode_length is None or not mean_episode_length > 0:
            raise ValueError("violation_scale='1/ep_len' needs the mean length of the finished episodes.")
        return (jc - cost_limit) / (mean_episode_length + EPS)
    if isinstance(scale, (int, float)) and not isinstance(scale, bool):
        return float(scale) * (jc - cost_limit)
    raise ValueError(f"violation_scale must be a number or '1/ep_len', got {scale!r}.")
