"""The trust-region mathematics on worked numbers (docs/algorithms/cpo.rst, "The dual solution"; pcpo.rst,
"Projection"): CPO's dual solution in each case, PCPO's KL and L2 projections, conjugate gradient against a
direct solve on a small Fisher matrix, and the line search's acceptance rules."""

import math

import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3.common.utils import LinearSchedule

from sb3_safe.common.policies import CostActorCriticPolicy
from sb3_safe.common.surrogates import exact_kl
from sb3_safe.common.trust_region import (
    LineSearchPoint,
    backtracking_line_search,
    conjugate_gradient,
    constraint_value,
    cpo_step,
    fisher_vector_product,
    pcpo_step,
)

DELTA = 0.5  # with H = I the trust region is the unit ball: ½|d|² ≤ 0.5


def _solve(g, b, c, H=None, delta=DELTA):
    """cpo_step with exact inverses (x = H⁻¹g, p = H⁻¹b)."""
    g, b = th.tensor(g, dtype=th.float64), th.tensor(b, dtype=th.float64)
    H = th.eye(len(g), dtype=th.float64) if H is None else th.tensor(H, dtype=th.float64)
    x, p = th.linalg.solve(H, g), th.linalg.solve(H, b)
    q, r, s = float(g @ x), float(g @ p), float(b @ p)
    return cpo_step(x, p, q, r, s, c, delta, float(b @ b)), g, b, H


def test_cpo_feasible_both_constraints_active():
    """max d₁ s.t. d₁ + d₂ ≤ 0.1, |d| ≤ 1: the optimum is on both boundaries, d₁ = (0.2 + √7.96)/4."""
    solution, _, b, H = _solve([1.0, 0.0], [1.0, 1.0], c=-0.1)
    d1 = (0.2 + math.sqrt(7.96)) / 4
    assert solution.case == 2
    assert solution.step.tolist() == pytest.approx([d1, 0.1 - d1], abs=1e-6)
    assert solution.lambda_star == pytest.approx(math.sqrt(0.5 / 0.995), rel=1e-6)  # √(A/B), A = 0.5, B = 0.995
    assert solution.nu_star == pytest.approx((1 - 0.1 * solution.lambda_star) / 2, rel=1e-6)  # (λc + r)/s
    assert float(0.5 * solution.step @ H @ solution.step) == pytest.approx(DELTA, rel=1e-6)
    assert float(-0.1 + b @ solution.step) == pytest.approx(0.0, abs=1e-6)


def _references_dual(q, r, s, c, delta, project):
    """The references' closed form in cases 1-2 as docs/algorithms/cpo.rst describes it (the paper's signs, for the
    gradient of the loss, applied to the ascent direction's ``r``), with their projection of λ onto its branch's
    interval: ``project(value, low, high)``. Returns λ*, ν* and the coefficients (1/λ*, −ν*/λ*) of ``x`` and ``p``."""
    A, B = q - r * r / s, 2 * delta - c * c / s
    lam_a, lam_b = math.sqrt(A / B), math.sqrt(q / (2 * delta))
    bound = r / c
    if c < 0:
        lam_a, lam_b = project(lam_a, 0.0, bound), project(lam_b, bound, math.inf)
    else:
        lam_a, lam_b = project(lam_a, bound, math.inf), project(lam_b, 0.0, bound)
    eps = 1e-8  # both references add it to the denominators
    f_a = -0.5 * (A / (lam_a + eps) + B * lam_a) - r * c / s
    f_b = -0.5 * (q / (lam_b + eps) + 2 * delta * lam_b)
    lam = lam_a if f_a >= f_b else lam_b
    nu = max(lam * c - r, 0.0) / s
    return lam, nu, (1 / (lam + eps), -nu / (lam + eps))


def test_the_references_dual_on_the_first_worked_example():
    """docs/algorithms/cpo.rst, "What differs from the references": on g = (1, 0), b = (1, 1), c = −0.1, H = I, δ = ½
    (r = 1, so r/c = −10 and f_a's interval [0, r/c] is empty), SafePO-legacy's Python ``max(low, min(t, high))``
    gives λ* = 1, ν* = 0, the TRPO step (1, 0), which its line search's cost check shrinks to 0.8¹¹ of itself;
    OmniSafe's and current SafePO's ``torch.clamp`` returns the upper bound −10 on an empty interval, f_a(−10) = 5.05
    beats f_b(1) = −1, so λ* ≈ r/c = −10, ν* = 0 and the proposed step (−0.1, 0) lowers the reward surrogate: their
    line search (which in case 2 requires an improvement) rejects every fraction, so nothing is updated. Ours is
    the optimum on both boundaries (test above)."""
    q, r, s, c = 1.0, 1.0, 2.0, -0.1
    g, b = np.array([1.0, 0.0]), np.array([1.0, 1.0])
    legacy = _references_dual(q, r, s, c, DELTA, lambda t, low, high: max(low, min(t, high)))
    clamp = _references_dual(q, r, s, c, DELTA, lambda t, low, high: float(th.clamp(th.tensor(t), low, high)))
    assert legacy[:2] == pytest.approx((1.0, 0.0))
    step = legacy[2][0] * g  # x = H⁻¹g = g, ν* = 0
    assert step.tolist() == pytest.approx([1.0, 0.0]) and c + b @ step > 0  # violates the linearised constraint
    fractions = [0.8**k for k in range(25)]
    accepted = next(f for f in fractions if b @ (f * step) <= max(-c, 0.0))  # the cost check: Δ cost ≤ max(−c, 0)
    assert accepted == pytest.approx(0.8**11)
    assert clamp[0] == pytest.approx(r / c) and clamp[1] == pytest.approx(0.0, abs=1e-7)
    step = clamp[2][0] * g
    assert step.tolist() == pytest.approx([-0.1, 0.0], abs=1e-7)
    assert all(g @ (f * step) < 0 for f in fractions)  # every fraction lowers the reward surrogate: rejected
    ours, _, _, _ = _solve([1.0, 0.0], [1.0, 1.0], c=-0.1)
    assert g @ ours.step.numpy() > 0 and float(c + b @ ours.step.numpy()) == pytest.approx(0.0, abs=1e-6)


def test_cpo_feasible_only_kl_active():
    """The reward step lowers the cost (r < 0): the TRPO step d = √(2δ/q)·H⁻¹g, the cost constraint inactive."""
    solution, *_ = _solve([1.0, 0.0], [-1.0, 1.0], c=-0.1)
    assert solution.case == 2 and solution.nu_star == 0.0
    assert solution.step.tolist() == pytest.approx([1.0, 0.0], abs=1e-6)
    assert solution.lambda_star == pytest.approx(1.0)  # √(q/2δ)
    # far from the boundary (c²/s > 2δ): the whole trust region is feasible, case 3, the same step
    solution, *_ = _solve([1.0, 0.0], [1.0, 1.0], c=-2.0)
    assert solution.case == 3 and solution.step.tolist() == pytest.approx([1.0, 0.0], abs=1e-6)
    # the cost gradient vanishes and the constraint is met: case 4, plain TRPO
    solution, *_ = _solve([1.0, 0.0], [1e-4, 0.0], c=-0.1)
    assert solution.case == 4 and solution.step.tolist() == pytest.approx([1.0, 0.0], abs=1e-6)


def test_cpo_infeasible_recovery():
    """c²/s > 2δ with c > 0: no feasible point in the trust region; the pure cost step −√(2δ/s)·H⁻¹b."""
    solution, *_ = _solve([1.0, 0.0], [1.0, 1.0], c=2.0)
    assert solution.case == 0 and solution.lambda_star == 0.0
    assert solution.step.tolist() == pytest.approx([-math.sqrt(0.5), -math.sqrt(0.5)], abs=1e-6)
    # infeasible but recoverable (case 1): the best point of d₁ + d₂ ≤ −0.5 in the unit ball, d₁ = (√7 − 1)/4
    solution, *_ = _solve([1.0, 0.0], [1.0, 1.0], c=0.5)
    d1 = (math.sqrt(7) - 1) / 4
    assert solution.case == 1
    assert solution.step.tolist() == pytest.approx([d1, -0.5 - d1], abs=1e-6)


def test_cpo_is_the_optimum_of_random_problems():
    """On random 3-d problems the closed form is feasible and no sampled feasible point does better."""
    rng = np.random.default_rng(0)
    for _ in range(20):
        M = rng.normal(size=(3, 3))
        H = M @ M.T + 0.3 * np.eye(3)
        g, b, c = rng.normal(size=3), rng.normal(size=3), float(rng.normal() * 0.5)
        solution, gt, bt, Ht = _solve(g, b, c, H)
        if solution.case == 0:
            continue
        d = solution.step
        assert float(0.5 * d @ Ht @ d) <= DELTA * (1 + 1e-6)
        assert float(c + bt @ d) <= 1e-6
        # sample the trust region's feasible points: none beats the solution's gᵀd
        u = rng.normal(size=(20000, 3))
        u *= (rng.uniform(size=(20000, 1)) ** (1 / 3)) / np.linalg.norm(u, axis=1, keepdims=True)
        points = u @ np.linalg.cholesky(np.linalg.inv(H)).T * math.sqrt(2 * DELTA)
        feasible = points[c + points @ b <= 0]
        assert (feasible @ g).max() <= float(gt @ d) + 1e-6


def test_pcpo_kl_and_l2_projections():
    """H = diag(1, 4), g = (1, 0), δ = ½: the reward step is (1, 0); with b = (1, 1) and c = −0.5 it violates
    the linearised constraint by 0.5 and is projected back onto c + bᵀd = 0."""
    H = th.tensor([[1.0, 0.0], [0.0, 4.0]], dtype=th.float64)
    g, b = th.tensor([1.0, 0.0], dtype=th.float64), th.tensor([1.0, 1.0], dtype=th.float64)
    x, p = th.linalg.solve(H, g), th.linalg.solve(H, b)
    q = float(g @ x)
    kl, scale, coefficient = pcpo_step(x, p, b, q, -0.5, DELTA, "kl")
    assert scale == pytest.approx(1.0) and coefficient == pytest.approx(0.4)  # 0.5 / bᵀH⁻¹b = 0.5 / 1.25
    assert kl.tolist() == pytest.approx([0.6, -0.1])
    l2, _, coefficient = pcpo_step(x, p, b, q, -0.5, DELTA, "l2")
    assert coefficient == pytest.approx(0.25)  # 0.5 / bᵀb
    assert l2.tolist() == pytest.approx([0.75, -0.25])
    for step in (kl, l2):
        assert float(-0.5 + b @ step) == pytest.approx(0.0, abs=1e-7)  # up to the 1e-8 of the denominator
    # a feasible reward step is not projected
    step, _, coefficient = pcpo_step(x, p, b, q, -2.0, DELTA, "kl")
    assert coefficient == 0.0 and step.tolist() == pytest.approx([1.0, 0.0])
    with pytest.raises(ValueError, match="projection"):
        pcpo_step(x, p, b, q, -0.5, DELTA, "l1")  # type: ignore[arg-type]


def test_conjugate_gradient_against_a_direct_solve():
    """The Fisher-vector product of a small policy equals the explicit Fisher matrix (the KL's Hessian) times the
    vector, and conjugate gradient solves (F + damping·I)x = g as a direct solve does."""
    th.manual_seed(0)
    policy = CostActorCriticPolicy(
        spaces.Box(-1, 1, (2,)), spaces.Box(-1, 1, (2,)), LinearSchedule(1e-3, 1e-3, 1.0), net_arch=[3]
    )
    params = [p for g in policy.optimizer.param_groups if g["name"] == "actor" for p in g["params"]]
    obs = th.randn(64, 2)
    with th.no_grad():
        old = policy.get_distribution(obs).distribution
    kl = exact_kl(old, policy.get_distribution(obs), "mean")
    damping = 0.1
    fvp = fisher_vector_product(kl, params, damping)
    n = sum(p.numel() for p in params)
    fisher = th.stack([fvp(e) - damping * e for e in th.eye(n)], dim=1)

    # the explicit Hessian of the KL in the flat parameters, by double autograd
    grads = th.autograd.grad(exact_kl(old, policy.get_distribution(obs), "mean"), params, create_graph=True)
    flat = th.cat([g.reshape(-1) for g in grads])
    hessian = th.stack(
        [th.cat([h.reshape(-1) for h in th.autograd.grad(flat[i], params, retain_graph=True)]) for i in range(n)]
    )
    assert th.allclose(fisher, hessian, atol=1e-6)
    assert th.allclose(fisher, fisher.T, atol=1e-6)

    g = th.randn(n)
    direct = th.linalg.solve(fisher + damping * th.eye(n), g)
    solved = conjugate_gradient(fvp, g, max_iter=4 * n)
    assert th.allclose(solved, direct, rtol=1e-3, atol=1e-3)
    assert (th.linalg.norm(fvp(solved) - g) / th.linalg.norm(g)).item() < 1e-3


def _point(kl=0.0, cost=0.0, improvement=1.0):
    return LineSearchPoint(improvement, cost, kl)


def test_line_search_rejects_a_step_that_breaks_the_kl():
    """KL grows as 0.03·f²: with the limit 0.01 the fractions 1, 0.8, 0.64 are rejected, 0.512 is accepted."""
    tried = []

    def evaluate(fraction):
        tried.append(fraction)
        return _point(kl=0.03 * fraction**2)

    fraction, iteration, point = backtracking_line_search(evaluate, 10, 0.8, kl_limit=0.01)
    assert iteration == 4 and fraction == pytest.approx(0.512) and point.kl <= 0.01
    assert tried == pytest.approx([1.0, 0.8, 0.64, 0.512])


def test_line_search_rejects_a_step_that_breaks_the_cost_condition():
    """The cost surrogate rises by 0.5·f, at most 0.2 allowed: 0.4096 is still rejected, 0.32768 accepted; without
    a cost condition the full step is taken."""
    fraction, iteration, _ = backtracking_line_search(
        lambda f: _point(cost=0.5 * f), 10, 0.8, kl_limit=1.0, cost_change_limit=0.2
    )
    assert iteration == 6 and fraction == pytest.approx(0.8**5)
    assert backtracking_line_search(lambda f: _point(cost=0.5 * f), 10, 0.8, kl_limit=1.0)[:2] == (1.0, 1)


def test_line_search_reward_condition_and_rejection():
    worse = lambda f: _point(improvement=-f)  # noqa: E731
    assert backtracking_line_search(worse, 5, 0.8, kl_limit=1.0)[:2] == (0.0, 0)  # nothing accepted: no step
    assert backtracking_line_search(worse, 5, 0.8, kl_limit=1.0, require_improvement=False)[:2] == (1.0, 1)
    nan = lambda f: _point(kl=math.nan)  # noqa: E731
    assert backtracking_line_search(nan, 3, 0.5, kl_limit=1.0)[:2] == (0.0, 0)


def test_constraint_value_scales():
    assert constraint_value(30.0, 25.0, 1.0, None) == 5.0  # OmniSafe: c = J_c − d
    assert constraint_value(30.0, 25.0, "1/ep_len", 1000.0) == pytest.approx(0.005)  # SafePO-legacy: per step
    with pytest.raises(ValueError, match="mean length"):
        constraint_value(30.0, 25.0, "1/ep_len", None)
    with pytest.raises(ValueError, match="violation_scale"):
        constraint_value(30.0, 25.0, "1-gamma", None)


def test_cpo_parallel_gradients_stop_on_the_cost_boundary():
    """g ∥ b (A = q − r²/s = 0): only the cost constraint binds, the optimum d = −(c/s)·H⁻¹b lies inside the trust
    region; the closed form's quotient (x − ν*p)/λ* is 0/0 there and is replaced by its limit."""
    solution, *_ = _solve([1.0, 0.0], [1.0, 0.0], c=-0.1)
    assert solution.case == 2 and solution.lambda_star == 0.0
    assert solution.step.tolist() == pytest.approx([0.1, 0.0], abs=1e-6)
    # a slightly negative A from conjugate gradient's inexact inverses is taken as 0, not a math error
    x, p = th.tensor([1.0, 0.0], dtype=th.float64), th.tensor([1.0, 1e-9], dtype=th.float64)
    solution = cpo_step(x, p, 1.0, 1.0, 1.0 - 1e-12, -0.1, DELTA, 1.0)
    assert th.isfinite(solution.step).all() and solution.step.tolist() == pytest.approx([0.1, 0.0], abs=1e-6)
