"""FOCOPS on worked numbers (docs/algorithms/focops.rst): the per-sample KL-indicator loss, the ν update of both
profiles, the old distribution's rows carried into each minibatch, and the reverse-KL early stop."""

import pytest
import torch as th
from torch.distributions import Bernoulli, Categorical, Normal

from sb3_safe import FOCOPS
from sb3_safe.common.surrogates import exact_kl
from sb3_safe.common.update import UpdateRecord
from sb3_safe.focops.focops import focops_loss, per_state_kl, take_distribution

# two samples: the first inside the KL bound η = 0.02, the second outside it
KL = [0.01, 0.03]
RATIO = [1.0, 1.2]
ADV, COST_ADV = [1.0, -1.0], [0.5, 0.5]


def _loss(nu=0.5, normalize=False, kl=None):
    kl = th.tensor(KL, requires_grad=True) if kl is None else kl
    ratio = th.tensor(RATIO, requires_grad=True)
    loss, active = focops_loss(kl, ratio, th.tensor(ADV), th.tensor(COST_ADV), nu, 1.5, 0.02, normalize)
    return loss, active, kl, ratio


def test_focops_loss_worked_numbers():
    """Â = A − ν·A_c = (0.75, −1.25); only sample 1 is inside η: L = ½·(0.01 − 1·0.75/1.5) = −0.245. OmniSafe's
    normalised form divides Â by 1 + ν: L = ½·(0.01 − 0.5/1.5) = −0.161667."""
    loss, active, kl, ratio = _loss()
    assert loss.item() == pytest.approx(-0.245) and active.item() == 0.5
    loss.backward()
    assert kl.grad.tolist() == pytest.approx([0.5, 0.0])  # the masked state contributes no gradient
    assert ratio.grad.tolist() == pytest.approx([-0.75 / 1.5 / 2, 0.0])
    assert _loss(normalize=True)[0].item() == pytest.approx(0.5 * (0.01 - 0.5 / 1.5))


def test_focops_indicator_is_per_sample_not_broadcast():
    """Both references compute ``(kl[:, None] − ρ·Â/λ)·1[kl ≤ η]`` on shapes (N, 1) and (N,): an (N, N) matrix
    whose mean is ``mean(1·kl) − frac_active·mean(ρ·Â)/λ`` = 0.005 − ½·(0.75 − 1.5)/2/1.5 = 0.13, not −0.245."""
    kl, ratio, mixed = th.tensor(KL), th.tensor(RATIO), th.tensor(ADV) - 0.5 * th.tensor(COST_ADV)
    broadcast = ((kl[:, None] - ratio * mixed / 1.5) * (kl[:, None] <= 0.02)).mean()
    assert broadcast.item() == pytest.approx(0.13)
    assert _loss()[0].item() == pytest.approx(-0.245)


def _model(**kwargs):
    return FOCOPS("MlpPolicy", "SafeToySpeed-v0", n_steps=100, batch_size=25, n_epochs=1, seed=0, **kwargs)


def test_nu_update_of_both_profiles():
    """Paper profile: SafePO-legacy's ν ← clip(ν + lr·(J_c − d), 0, 2) with the appendix's init 0.001 and lr 0.2;
    defaults: OmniSafe's Adam (first step exactly +lr = 0.035), clamped to [0, 2]."""
    paper = FOCOPS("MlpPolicy", "SafeToySpeed-v0", **{**FOCOPS.paper_profile, "n_steps": 100})
    nu = paper.penalty_state
    assert nu.value == pytest.approx(0.001)
    nu.update(28.0, 25.0)
    assert nu.value == pytest.approx(0.601)
    nu.update(40.0, 25.0)
    assert nu.value == 2.0
    nu.update(10.0, 25.0)
    assert nu.value == 0.0
    default = _model().penalty_state
    default.update(35.0, 25.0)
    assert default.value == pytest.approx(0.036)
    for _ in range(200):
        default.update(100.0, 25.0)
    assert default.value == 2.0


@pytest.mark.parametrize(
    "distribution",
    [
        Normal(th.randn(6, 2), th.rand(6, 2) + 0.1),
        Categorical(logits=th.randn(6, 4)),
        Bernoulli(logits=th.randn(6, 3)),
        [Categorical(logits=th.randn(6, 3)), Categorical(logits=th.randn(6, 2))],
    ],
    ids=["normal", "categorical", "bernoulli", "multicategorical"],
)
def test_take_distribution_and_per_state_kl(distribution):
    index = th.tensor([4, 0, 2])
    rows = take_distribution(distribution, index)
    kl = per_state_kl(distribution, distribution)
    assert kl.shape == (6,) and th.allclose(kl, th.zeros(6), atol=1e-6)
    other = take_distribution(distribution, th.tensor([1, 1, 1]))
    full_kl = per_state_kl(take_distribution(distribution, th.arange(6)), distribution)
    assert th.allclose(full_kl, th.zeros(6), atol=1e-6)
    assert per_state_kl(rows, other).shape == (3,) and (per_state_kl(rows, other) >= 0).all()
    # the per-state KL of the sliced rows equals the rows of the full per-state KL
    shifted = take_distribution(distribution, th.tensor([1, 2, 3, 4, 5, 0]))
    assert th.allclose(per_state_kl(distribution, shifted)[index], per_state_kl(rows, take_distribution(shifted, index)))


def test_minibatches_carry_the_old_distribution_rows():
    """Before any step the policy is the old one: every minibatch's per-state KL to its old rows is exactly 0, so
    the rows match the samples (a shuffled mismatch would give KL > 0)."""
    model = _model()
    model.learn(100)  # fills the buffer
    model.rollout_buffer.normalize_advantages()
    full = next(model.rollout_buffer.get(None))
    with th.no_grad():
        old = model.policy.get_distribution(full.observations).distribution
        batches = list(model._batches(full, old, 25))
        assert len(batches) == 4
        for batch, old_rows in batches:
            current = model.policy.get_distribution(batch.observations).distribution
            assert th.allclose(per_state_kl(current, old_rows), th.zeros(25), atol=1e-7)
            assert not th.allclose(batch.observations, full.observations[:25])  # shuffled


def test_reverse_kl_early_stop():
    """``kl_direction="reverse"`` checks KL(π_θ ‖ π_old) (SafePO-legacy's FOCOPS), the default KL(π_old ‖ π_θ)."""
    old = Normal(th.zeros(8, 2), th.ones(8, 2))
    new = Normal(th.full((8, 2), 0.3), th.full((8, 2), 0.5))
    for direction, expected in (("forward", exact_kl(old, new, "sum")), ("reverse", exact_kl(new, old, "sum"))):
        model = _model(kl_direction=direction, target_kl=0.02, kl_check="per_epoch_exact")  # the exact KL
        run = UpdateRecord()
        assert model._check_kl(run, old, new)
        assert run.kl == pytest.approx(expected.item())
    assert exact_kl(old, new).item() != pytest.approx(exact_kl(new, old).item())
    with pytest.raises(ValueError, match="kl_direction"):
        _model(kl_direction="backward")
    with pytest.raises(ValueError, match="temperature"):
        _model(temperature=0.0)


def test_discounted_jc_is_an_option_and_the_paper_profiles():
    """ν's J_c: the undiscounted episode cost by default (OmniSafe, ours; ``cost_limit`` is an undiscounted budget);
    with ``ep_cost_discounted`` the discounted cost Σ_t γ_c^t c_t (the FOCOPS paper, its authors' code, SafePO-legacy:
    the paper profile). By hand, γ_c = 0.9: episode (1, 2) → 1 + 0.9·2 = 2.8; episode (0, 3) → 2.7; the second
    env's episode (3, 1) → 3.9. The logged ``ep_cost_mean`` stays undiscounted; the discount restarts each episode."""
    import numpy as np
    from stable_baselines3.common.vec_env import DummyVecEnv

    from tests.test_cost_gae import ScriptedCostEnv

    assert FOCOPS.paper_profile["ep_cost_discounted"] is True
    first = [(1, False, False), (2, True, False), (0, False, False), (3, True, False)]
    second = [(3, False, False), (1, True, False)]
    costs = {}
    for discounted in (False, True):
        env = DummyVecEnv([lambda: ScriptedCostEnv(first), lambda: ScriptedCostEnv(second)])
        model = FOCOPS(
            "MlpPolicy", env, n_steps=4, batch_size=8, cost_gamma=0.9, ep_cost_source="last_rollout",
            ep_cost_discounted=discounted, seed=0,
        )  # fmt: skip
        assert model.ep_cost_discounted is discounted
        _, callback = model._setup_learn(8, None)
        callback.on_training_start(locals(), globals())
        assert model.collect_rollouts(model.env, callback, model.rollout_buffer, 4)
        costs[discounted] = (sorted(model._rollout_ep_costs), model.episode_cost_estimate(), sorted(model.ep_cost_buffer))
    undiscounted = [3.0, 3.0, 4.0, 4.0]  # env 1: (1+2), (0+3); env 2 twice: (3+1)
    assert costs[False] == (undiscounted, pytest.approx(3.5), undiscounted)
    assert costs[True][0] == pytest.approx([2.7, 2.8, 3.9, 3.9])
    assert costs[True][1] == pytest.approx(np.mean([2.8, 2.7, 3.9, 3.9]))
    assert costs[True][2] == undiscounted  # rollout/ep_cost_mean is the undiscounted cost
