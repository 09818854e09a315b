"""Each penalty / multiplier rule and each actor loss on the worked numbers of the algorithm pages (docs/algorithms/),
with autograd checks."""

import math

import numpy as np
import pytest
import torch as th

from sb3_safe import CPPOPID, IPO, P2BPO, P3O, PPOLag
from sb3_safe.common.penalty_state import LagrangeMultiplier, PIDLagrangeMultiplier
from sb3_safe.ipo.ipo import ipo_cost_weight
from sb3_safe.p2bpo.p2bpo import p2bpo_barrier

CLIP = 0.2


def _model(cls, **kwargs):
    return cls("MlpPolicy", "SafeToySpeed-v0", n_steps=8, batch_size=8, **kwargs)


def _cost_surrogate_gradient(model, jc, cost_adv=(1.0, -1.0)):
    """∂L/∂S_C of the model's actor loss at ρ = 1 with zero reward advantages (so only the cost term acts).

    With S_C = mean(ρ·A_c), ∂L/∂ρ_i = (∂L/∂S_C)·A_c_i/N, so ∂L/∂S_C = N·∂L/∂ρ_0 / A_c_0."""
    cost_adv = th.tensor(cost_adv)
    ratio = th.ones_like(cost_adv, requires_grad=True)
    loss, _ = model._actor_loss(ratio, th.zeros_like(ratio), th.zeros_like(cost_adv), cost_adv, CLIP, jc)
    loss.backward()
    return loss.item(), ratio.grad[0].item() * len(cost_adv) / cost_adv[0].item()


# --- multiplier and penalty updates ------------------------------------------------------------------
def test_lagrange_adam_first_step_is_lr():
    lam = LagrangeMultiplier(init=0.001, lr=0.035)
    lam.update(jc=35.0, cost_limit=25.0)
    assert lam.value == pytest.approx(0.036)
    lam = LagrangeMultiplier(init=0.001, lr=0.035)
    lam.update(jc=0.0, cost_limit=25.0)
    assert lam.value == 0.0  # clamped at 0, never negative


def test_lagrange_sgd_step_and_upper_bound():
    lam = LagrangeMultiplier(init=0.5, lr=0.01, optimizer="SGD", upper_bound=0.55)
    lam.update(jc=28.0, cost_limit=25.0)
    assert lam.value == pytest.approx(0.53)
    lam.update(jc=50.0, cost_limit=25.0)
    assert lam.value == pytest.approx(0.55)


def test_pid_worked_example_and_delay_artifact():
    pid = PIDLagrangeMultiplier()
    logs = pid.update(jc=35.0, cost_limit=25.0)
    assert float(pid.integral) == pytest.approx(0.101)
    assert float(pid.p_ema) == pytest.approx(0.5)
    assert float(pid.c_ema) == pytest.approx(1.75)
    assert logs["pid_d"] == pytest.approx(0.01 * 1.75)
    assert pid.value == pytest.approx(0.1685)
    # the derivative's history is seeded with 0: for the first d_delay updates D = c_ema itself,
    # from update 11 on D = c_ema - c_ema(t - 10)
    c_emas = [1.75]
    for _ in range(10):
        logs = pid.update(jc=35.0, cost_limit=25.0)
        c_emas.append(float(pid.c_ema))
    assert logs["pid_d"] == pytest.approx(0.01 * (c_emas[10] - c_emas[0]))


def test_pid_clamps():
    pid = PIDLagrangeMultiplier(sum_norm=False, diff_norm=True, ki=1.0)
    for _ in range(5):
        pid.update(jc=100.0, cost_limit=25.0)
    assert float(pid.integral) == 1.0 and pid.value == 1.0
    pid = PIDLagrangeMultiplier(sum_norm=False, kp=100.0, ki=100.0, multiplier_max=100.0)
    pid.update(jc=1e6, cost_limit=25.0)
    assert pid.value == 100.0
    pid = PIDLagrangeMultiplier()
    pid.update(jc=0.0, cost_limit=25.0)
    assert pid.value == 0.0 and float(pid.integral) == 0.0


def test_ipo_cost_weight_table():
    assert ipo_cost_weight(20.0, 25.0, 0.01, 1.0) == pytest.approx(0.002)
    assert ipo_cost_weight(24.995, 25.0, 0.01, 1.0) == 1.0  # 2 > cap
    assert ipo_cost_weight(30.0, 25.0, 0.01, 1.0) == 1.0  # infeasible
    assert ipo_cost_weight(25.0, 25.0, 0.01, 1.0) == 1.0  # boundary: 1e-8 guard then cap


# --- actor losses and their gradient w.r.t. the cost surrogate -------------------------------------
def test_ppo_lag_mixed_advantage_gradient():
    model = _model(PPOLag)
    model.penalty_state.raw.data.fill_(0.5)
    _, grad = _cost_surrogate_gradient(model, jc=30.0)
    assert grad == pytest.approx(0.5 / 1.5)  # λ/(1+λ)


def test_cppo_pid_forms():
    model = _model(CPPOPID)
    model.penalty_state.multiplier.fill_(0.25)
    assert _cost_surrogate_gradient(model, jc=30.0)[1] == pytest.approx(0.25 / 1.25)
    model = _model(CPPOPID, sum_norm=False, diff_norm=True)
    model.penalty_state.multiplier.fill_(0.25)
    assert _cost_surrogate_gradient(model, jc=30.0)[1] == pytest.approx(0.25)  # (1 − λ)A_r − λA_c


def test_ipo_gradient_and_infeasible_finite():
    model = _model(IPO)
    assert _cost_surrogate_gradient(model, jc=20.0)[1] == pytest.approx(0.002 / 1.002)
    for mode in ("mixed", "separate", "log_barrier"):
        model = _model(IPO, loss_form=mode)
        loss, grad = _cost_surrogate_gradient(model, jc=1e6)
        assert math.isfinite(loss) and math.isfinite(grad) and grad > 0


def test_ipo_log_barrier_gradient():
    # L = −S_R − κ·log(d − J_c − S_C/(1−γ)): ∂L/∂S_C = κ/((1−γ)(d − J_c)) at S_C = 0
    model = _model(IPO, loss_form="log_barrier")
    loss, grad = _cost_surrogate_gradient(model, jc=20.0)
    assert loss == pytest.approx(-0.01 * math.log(5.0), rel=1e-5)
    assert grad == pytest.approx(0.01 / (0.01 * 5.0), rel=1e-5)


def test_p3o_worked_numbers_and_gradient():
    model = _model(P3O)
    cost_adv = th.tensor([0.05, 0.05])
    ratio = th.ones(2, requires_grad=True)
    zeros = th.zeros(2)
    loss, extra = model._actor_loss(ratio, zeros, zeros, cost_adv, CLIP, jc=22.0)  # S_C = 0.05, J_c − d = −3
    assert loss.item() == 0.0 and extra["penalty_active_frac"].item() == 0.0
    loss, _ = model._actor_loss(ratio, zeros, zeros, cost_adv, CLIP, jc=27.0)  # J_c − d = +2
    assert loss.item() == pytest.approx(41.0)
    loss.backward()
    assert ratio.grad.tolist() == pytest.approx([20 * 0.05 / 2] * 2)  # κ·∂S_C/∂ρ_i
    loss, grad = _cost_surrogate_gradient(_model(P3O), jc=1e12)
    assert math.isfinite(loss) and grad == pytest.approx(20.0)
    # the paper's (1 − γ) factor: J_c − d = +2 contributes only 0.02
    loss, _ = _model(P3O, violation_scale="1-gamma")._actor_loss(ratio, zeros, zeros, cost_adv, CLIP, jc=27.0)
    assert loss.item() == pytest.approx(20 * (0.05 + 0.02))


@pytest.mark.parametrize(
    "form,barrier,factor", [("chi_inside", 0.097408, 0.31123), ("chi_outside", 0.065663, 0.36553)], ids=["R1", "R2"]
)
def test_p2bpo_worked_numbers(form, barrier, factor):
    # β = 10, γ = 0.99, χ = 0.5, S_C = 0, J_c − d = 10 → x = 0.1
    model = _model(P2BPO, barrier_form=form)
    model.penalty_state.raw.data.fill_(0.5)
    b, _ = p2bpo_barrier(th.tensor(0.1), 0.5, 10.0, form)
    assert b.item() == pytest.approx(barrier, abs=1e-6)
    loss, grad = _cost_surrogate_gradient(model, jc=35.0)
    assert loss == pytest.approx(barrier / 1.5, abs=1e-6)  # overall factor 1/(1+χ)
    assert grad == pytest.approx(factor / 1.5, abs=1e-5)


def test_p2bpo_gate():
    model = _model(P2BPO)
    chi = 0.5
    model.penalty_state.raw.data.fill_(chi)
    full = chi / (1 + chi)
    # boundary: x = 0 ⇔ J_c = d → gate ½
    assert _cost_surrogate_gradient(model, jc=25.0)[1] == pytest.approx(0.5 * full, rel=1e-5)
    # clearly feasible: positive but small penalty and gradient
    loss, grad = _cost_surrogate_gradient(model, jc=-475.0)  # x = 0.01·(−500) = −5
    assert 0 < loss < 0.01 and 0 < grad < 0.01 * full
    # violating: gradient → χ/(1+χ)
    loss, grad = _cost_surrogate_gradient(model, jc=2525.0)  # x = +25
    assert grad == pytest.approx(full, rel=1e-3) and math.isfinite(loss)
    assert math.isfinite(_cost_surrogate_gradient(model, jc=1e12)[1])
    # χ = 0: B = ln2/β, no gradient
    model.penalty_state.raw.data.fill_(0.0)
    loss, grad = _cost_surrogate_gradient(model, jc=35.0)
    assert loss == pytest.approx(math.log(2) / 10) and grad == 0.0


def test_p2bpo_chi_dynamics():
    model = _model(P2BPO)
    values = []
    for _ in range(5):
        model.penalty_state.update(35.0, model.cost_limit)
        values.append(model.chi)
    assert all(b > a for a, b in zip([0.001, *values], values, strict=False))
    for _ in range(200):
        model.penalty_state.update(10.0, model.cost_limit)
        assert model.chi >= 0.0
    assert model.chi == 0.0


def test_loss_gradient_against_autograd_random():
    """The analytic cost weight of every mixed-advantage algorithm matches autograd on random data."""
    rng = np.random.default_rng(0)
    cost_adv = tuple(rng.normal(size=16))
    for cls, weight in [(PPOLag, 0.3), (CPPOPID, 0.3)]:
        model = _model(cls)
        if cls is PPOLag:
            model.penalty_state.raw.data.fill_(weight)
        else:
            model.penalty_state.multiplier.fill_(weight)
        _, grad = _cost_surrogate_gradient(model, 30.0, cost_adv)
        assert grad == pytest.approx(weight / (1 + weight), rel=1e-5)
