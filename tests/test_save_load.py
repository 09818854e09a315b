"""save → load → continue keeps the multiplier/penalty state; same seed → same run (all five algorithms)."""

import io
import zipfile

import pytest
import torch as th
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env

from sb3_safe.common.policies import CostActorCriticPolicy
from tests.algos import ALGO_IDS, ALGOS

KW = dict(n_steps=100, batch_size=50, n_epochs=2, learning_rate=3e-3, policy_kwargs=dict(net_arch=[16]), cost_limit=10.0)


def _env(seed=0):
    return make_vec_env("SafeToySpeed-v0", n_envs=2, seed=seed)


def _state(model):
    state = {k: v.clone() for k, v in model.penalty_state.state_dict().items()}
    params = [p.detach().clone() for p in model.policy.parameters()]
    return state, params


def _assert_same_state(a, b):
    for key in a[0]:
        assert th.equal(a[0][key], b[0][key]), key
    for p, q in zip(a[1], b[1], strict=True):
        assert th.equal(p, q)


def _continue(model, steps=400):
    # identical RNG and env state for both continuations (the env restarts from a seeded reset)
    model.set_random_seed(7)
    model.env.seed(7)
    model._last_obs = None
    model.learn(steps, reset_num_timesteps=False)
    return model


@pytest.mark.parametrize("algo", ALGOS, ids=ALGO_IDS)
def test_save_load_continue(algo, tmp_path):
    model = algo("MlpPolicy", _env(), seed=0, **KW)
    model.learn(800)
    model.cost_limit = 12.5  # changed during training (a cost-limit schedule would do this)
    path = tmp_path / "model.zip"
    model.save(path)
    with zipfile.ZipFile(path) as archive:
        names = set(archive.namelist())
    assert {"policy.pth", "policy.optimizer.pth", "penalty_state.pth"} <= names
    if model.penalty_state.optimizer is not None:
        assert "penalty_state.optimizer.pth" in names

    loaded = algo.load(path, env=_env())
    _assert_same_state(_state(model), _state(loaded))
    assert loaded.cost_limit == 12.5
    assert list(loaded.ep_cost_buffer) == list(model.ep_cost_buffer) and len(model.ep_cost_buffer) > 0
    assert float(loaded.penalty_state.last_jc) == float(model.penalty_state.last_jc)
    if model.penalty_state.optimizer is not None:
        a, b = model.penalty_state.optimizer.state_dict(), loaded.penalty_state.optimizer.state_dict()
        assert all(th.equal(a["state"][0][k], b["state"][0][k]) for k in a["state"][0])
    # the first updates after loading equal the ones without the round trip
    timesteps = model.num_timesteps
    _continue(model)
    _continue(loaded)
    assert loaded.num_timesteps == model.num_timesteps == timesteps + 400
    _assert_same_state(_state(model), _state(loaded))


@pytest.mark.parametrize("algo", ALGOS, ids=ALGO_IDS)
def test_policy_save_load_keeps_cost_head(algo, tmp_path):
    model = algo(
        "MlpPolicy", _env(), seed=0, n_steps=8, batch_size=8, policy_kwargs=dict(net_arch=dict(pi=[8], vf=[8], vc=[12, 4]))
    )
    model.policy.save(tmp_path / "policy.pth")
    policy = CostActorCriticPolicy.load(tmp_path / "policy.pth")
    assert [m.out_features for m in policy.cost_mlp if isinstance(m, th.nn.Linear)] == [12, 4]
    obs = th.zeros(3, 2)
    assert th.equal(policy.predict_cost_values(obs), model.policy.predict_cost_values(obs))


class _Trace(BaseCallback):
    def __init__(self):
        super().__init__()
        self.trace = []

    def _on_rollout_start(self):
        values = self.logger.name_to_value
        self.trace.append(
            (self.model.penalty_state.value, values.get("train/policy_gradient_loss"), values.get("train/cost_value_loss"))
        )

    def _on_step(self):
        return True


@pytest.mark.parametrize("algo", ALGOS, ids=ALGO_IDS)
def test_same_seed_same_run(algo):
    traces = []
    for _ in range(2):
        trace = _Trace()
        algo("MlpPolicy", _env(), seed=3, **KW).learn(1000, callback=trace, log_interval=1000)
        traces.append(trace.trace)
    assert traces[0] == traces[1]
    assert len({t[0] for t in traces[0]}) > 1 or algo.__name__ in ("IPO", "P3O")  # the multiplier moved


def test_load_corrupt_checkpoint(tmp_path):
    path = tmp_path / "broken.zip"
    path.write_bytes(b"not a zip file")
    with pytest.raises(ValueError, match="zip-file"):
        ALGOS[0].load(path)
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        archive.writestr("data", "{}")
    path.write_bytes(buffer.getvalue())
    with pytest.raises(ValueError, match="corrupt, incomplete, or not an sb3-safe PPOLag checkpoint"):
        ALGOS[0].load(path)
    # a P2BPO checkpoint loaded as PPOLag: the penalty state does not match
    ALGOS[4]("MlpPolicy", _env(), n_steps=8, batch_size=8).save(tmp_path / "p2bpo.zip")
    with pytest.raises(ValueError, match="Load it with the class that saved it"):
        ALGOS[1].load(tmp_path / "p2bpo.zip")
