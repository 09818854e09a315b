"""save → load → continue keeps the multiplier/penalty state; same seed → same run (every algorithm)."""

import io
import zipfile

import pytest
import torch as th
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env

from sb3_safe import PPOLag
from sb3_safe.common.policies import CostActorCriticPolicy
from sb3_safe.common.trust_region_algorithm import SafeTrustRegionBase
from tests.algos import ALGO_IDS, ALGOS, tiny


def _kw(algo):
    """Short runs with visible updates: a larger step, a limit the toy task violates, a wider trust region."""
    wider = {"target_kl": 0.05} if issubclass(algo, SafeTrustRegionBase) else {}
    return tiny(algo, n_steps=100, batch_size=50, learning_rate=3e-3, cost_limit=10.0, **wider)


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
    # identical RNG and env state for both continuations (the env restarts from a seeded reset; the trust-region
    # methods' conjugate gradient starts from 1e-4·randn, so the torch generator is part of the state)
    model.set_random_seed(7)
    model.env.seed(7)
    model._last_obs = None
    model.learn(steps, reset_num_timesteps=False)
    return model


@pytest.mark.parametrize("algo", ALGOS, ids=ALGO_IDS)
def test_save_load_continue(algo, tmp_path):
    model = algo("MlpPolicy", _env(), seed=0, **_kw(algo))
    model.learn(800)
    model.cost_limit = 12.5  # changed during training (a cost-limit schedule would do this)
    path = tmp_path / "model.zip"
    model.save(path)
    with zipfile.ZipFile(path) as archive:
        names = set(archive.namelist())
    assert {"policy.pth", "policy.optimizer.pth", "penalty_state.pth"} <= names
    assert ("penalty_state.optimizer.pth" in names) == (model.penalty_state.optimizer is not None)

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
    KEYS = ("train/policy_gradient_loss", "train/cost_value_loss", "train/cost_weight", "train/kl")

    def __init__(self):
        super().__init__()
        self.trace = []

    def _on_rollout_start(self):
        values = self.logger.name_to_value
        self.trace.append((self.model.penalty_state.value, *(values.get(key) for key in self.KEYS)))

    def _on_step(self):
        return True


@pytest.mark.parametrize("algo", ALGOS, ids=ALGO_IDS)
def test_same_seed_same_run(algo):
    runs = []
    for _ in range(2):
        trace = _Trace()
        model = algo("MlpPolicy", _env(), seed=3, **_kw(algo)).learn(1000, callback=trace, log_interval=1000)
        runs.append((trace.trace, [p.detach().clone() for p in model.policy.parameters()]))
    assert runs[0][0] == runs[1][0]
    assert all(th.equal(p, q) for p, q in zip(runs[0][1], runs[1][1], strict=True))
    without_trained_state = ("IPO", "P3O", "CPO", "PCPO", "UnconstrainedPPO")  # a weight from J_c, or none
    assert len({t[0] for t in runs[0][0]}) > 1 or algo.__name__ in without_trained_state  # the multiplier moved


def test_load_corrupt_checkpoint(tmp_path):
    """A file that is not a zip, a zip that is not a saved model, a truncated zip: messages that say so."""
    path = tmp_path / "broken.zip"
    path.write_bytes(b"not a zip file")
    with pytest.raises(ValueError, match="not a readable zip"):
        PPOLag.load(path)
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        archive.writestr("other.txt", "{}")
    path.write_bytes(buffer.getvalue())
    with pytest.raises(ValueError, match="not a complete saved model"):
        PPOLag.load(path)
    # issue 12.2: a truncated zip gave SB3's bare "AssertionError: No data found"
    PPOLag("MlpPolicy", _env(), n_steps=8, batch_size=8).save(tmp_path / "ok.zip")
    whole = (tmp_path / "ok.zip").read_bytes()
    (tmp_path / "cut.zip").write_bytes(whole[: len(whole) // 2])
    with pytest.raises(ValueError, match="truncated"):
        PPOLag.load(tmp_path / "cut.zip")
    with pytest.raises(FileNotFoundError, match="no checkpoint"):
        PPOLag.load(tmp_path / "missing.zip")


def test_load_with_the_wrong_class_is_refused(tmp_path):
    """Issue 12.2: PPOLag.load of a P2BPO zip gave a PPOLag holding P2BPO's χ (and P2BPO.load of a PPOLag zip
    loaded too); SB3's PPO.load of a PPOLag zip failed with "Key dual is an invalid object name"."""
    from stable_baselines3 import PPO

    from sb3_safe import P2BPO

    P2BPO("MlpPolicy", _env(), n_steps=8, batch_size=8).save(tmp_path / "p2bpo.zip")
    PPOLag("MlpPolicy", _env(), n_steps=8, batch_size=8).save(tmp_path / "ppolag.zip")
    PPO("MlpPolicy", _env(), n_steps=8, batch_size=8).save(tmp_path / "ppo.zip")
    with pytest.raises(ValueError, match=r"checkpoint of P2BPO, not of PPOLag.*sb3_safe\.P2BPO\.load"):
        PPOLag.load(tmp_path / "p2bpo.zip")
    with pytest.raises(ValueError, match=r"checkpoint of PPOLag, not of P2BPO"):
        P2BPO.load(tmp_path / "ppolag.zip")
    with pytest.raises(ValueError, match=r"saved by sb3-safe's PPOLag: load it with sb3_safe\.PPOLag\.load"):
        PPO.load(tmp_path / "ppolag.zip")
    with pytest.raises(ValueError, match=r"not a checkpoint of an sb3-safe algorithm.*stable_baselines3\.PPO\.load"):
        PPOLag.load(tmp_path / "ppo.zip")
    # the right class still loads, also with a policy_kwargs check
    assert PPOLag.load(tmp_path / "ppolag.zip").penalty_state.value == pytest.approx(0.001)


def test_load_with_an_env_of_other_spaces(tmp_path):
    """Issue 12.2: an env whose spaces differ was reported as "the file is corrupt"."""
    PPOLag("MlpPolicy", _env(), n_steps=8, batch_size=8).save(tmp_path / "m.zip")
    other = make_vec_env("SafeToySpeedDiscrete-v0", n_envs=1)
    with pytest.raises(ValueError, match=r"env's action space .* differs from the one the checkpoint"):
        PPOLag.load(tmp_path / "m.zip", env=other)


def test_checkpoint_of_an_earlier_version_is_named_as_such(tmp_path):
    """A zip written before checkpoints recorded their class (policy: our cost policy) is not called SB3's PPO's."""
    from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm

    model = PPOLag("MlpPolicy", _env(), n_steps=8, batch_size=8)
    OnPolicyAlgorithm.save(model, tmp_path / "old.zip")  # SB3's save: no class record
    with pytest.raises(ValueError, match="saved by an earlier version of sb3-safe"):
        PPOLag.load(tmp_path / "old.zip")
