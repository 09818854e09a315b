"""The update schedules and the SafePO-legacy loop of the paper profiles (``docs/algorithms/profiles.rst``)."""

import copy
import itertools

import numpy as np
import pytest
import torch as th
from stable_baselines3.common.callbacks import BaseCallback

from sb3_safe import P2BPO, PPOLag
from sb3_safe.common.profiles import SAFEPO_LEGACY_PROFILE
from sb3_safe.common.surrogates import exact_kl
from tests.algos import PPO_ALGOS, ids

#: the paper profile on the toy task: a 600-step rollout (one critic minibatch of 1875 covers it)
SMALL = {"n_steps": 600}


class _Record(BaseCallback):
    """At every rollout start: the progress remaining, the policy's std and the optimizer's learning rates."""

    def __init__(self):
        super().__init__()
        self.seen = []

    def _on_rollout_start(self) -> None:
        policy = self.model.policy
        lrs = {group["name"]: group["lr"] for group in policy.optimizer.param_groups}
        self.seen.append((self.model._current_progress_remaining, th.exp(policy.log_std).detach().clone(), lrs))

    def _on_step(self) -> bool:
        return True


class _Logged(BaseCallback):
    """The logger's values of every update (read at the next rollout start, before they are dumped away)."""

    def __init__(self, keys):
        super().__init__()
        self.keys, self.values = keys, []

    def _on_rollout_start(self) -> None:
        values = {k: self.model.logger.name_to_value.get(k) for k in self.keys}
        if values[self.keys[0]] is not None:
            self.values.append(values)

    def _on_step(self) -> bool:
        return True


def test_critic_lr_is_constant_while_the_actor_decays():
    """OmniSafe decays only the actor's rate (its omnisafe_profile's schedule); by default the critics stay at the
    actor's initial rate."""
    schedule = PPOLag.omnisafe_profile["learning_rate"]
    model = PPOLag("MlpPolicy", "SafeToySpeed-v0", seed=0, n_steps=100, batch_size=50, n_epochs=1, learning_rate=schedule)
    record = _Record()
    model.learn(600, callback=record)
    after_updates = record.seen[1:]
    actor = [lrs["actor"] for _, _, lrs in after_updates]
    assert all(a > b for a, b in itertools.pairwise(actor)) and actor[-1] < 3e-4
    for _, _, lrs in after_updates:
        assert lrs["reward_critic"] == lrs["cost_critic"] == pytest.approx(3e-4)
    assert model.policy.optimizer.param_groups[1]["lr"] == pytest.approx(3e-4)


def test_critic_lr_schedule_when_given():
    model = PPOLag("MlpPolicy", "SafeToySpeed-v0", seed=0, n_steps=100, batch_size=50, n_epochs=1, critic_learning_rate=1e-4)
    model.learn(300)
    lrs = {group["name"]: group["lr"] for group in model.policy.optimizer.param_groups}
    assert lrs["reward_critic"] == lrs["cost_critic"] == pytest.approx(1e-4)


def test_critic_l2_includes_biases():
    """OmniSafe's critic_norm_coef sums param.pow(2) over every critic parameter, biases included."""
    model = PPOLag("MlpPolicy", "SafeToySpeed-v0", seed=0, n_steps=100, batch_size=50, critic_l2_coef=1e-3)
    policy = model.policy
    modules = [policy.mlp_extractor.value_net, policy.value_net, policy.cost_mlp, policy.cost_value_net]
    expected = [p for m in modules for p in m.parameters()]
    got = policy.critic_parameters()
    assert {id(p) for p in got} == {id(p) for p in expected}
    assert any(p.dim() == 1 for p in got)  # biases
    assert float(model._critic_l2().detach()) == pytest.approx(1e-3 * sum(float(p.pow(2).sum()) for p in expected))


def test_defaults_follow_the_references_init_and_adam_eps():
    """PyTorch's nn.Linear init (OmniSafe's kaiming_uniform, SafePO's default) and Adam's own eps."""
    model = PPOLag("MlpPolicy", "SafeToySpeed-v0", n_steps=100, batch_size=50)
    assert model.policy.ortho_init is False
    assert all(group["eps"] == 1e-8 for group in model.policy.optimizer.param_groups)


@pytest.mark.parametrize("algo", PPO_ALGOS, ids=ids(PPO_ALGOS))
def test_paper_profile_iteration_is_the_legacy_loop(algo):
    """One iteration: the penalty update, exactly 80 full-batch actor steps (unless the KL stop fires), then 40
    critic passes; the std equals the legacy schedule 0.499·p + 0.01 and is not trained."""
    model = algo("MlpPolicy", "SafeToySpeed-v0", seed=0, **{**algo.paper_profile, **SMALL})
    shapes = []
    get_distribution = model.policy.get_distribution

    def spy(obs):
        shapes.append(len(obs))
        return get_distribution(obs)

    model.policy.get_distribution = spy
    logged = _Logged(["train/actor_updates", "train/critic_updates", "train/n_epochs_run", "train/kl", "train/std"])
    record = _Record()
    model.learn(1800, callback=[logged, record])
    model.learn(600, callback=logged, reset_num_timesteps=False)  # the last update's logs
    assert len(logged.values) >= 2
    for values in logged.values:
        assert values["train/critic_updates"] == 40  # 40 passes of one 600-sample minibatch
        if values["train/kl"] <= model.target_kl:  # 2.0 (never fires); FOCOPS: its own stop at 0.02
            assert values["train/actor_updates"] == values["train/n_epochs_run"] == 80
        else:  # the stop fired after the step that crossed it
            assert values["train/actor_updates"] == values["train/n_epochs_run"] < 80
    assert set(shapes) == {600}  # every actor forward is on the whole rollout
    for progress, std, _ in record.seen:
        assert th.allclose(std, th.full_like(std, 0.499 * progress + 0.01))
    log_std = model.policy.log_std
    assert not log_std.requires_grad
    assert all(p is not log_std for group in model.policy.optimizer.param_groups for p in group["params"])


def _naive_train_actor(self, run, full, old_distribution, clip_range, jc):
    """The legacy actor loop as written in the reference: forward, step, a second forward for the KL check."""
    for _ in range(self.actor_epochs):
        distribution = self.policy.get_distribution(full.observations)
        actions = self._batch_actions(full)
        log_prob, entropy = distribution.log_prob(actions), distribution.entropy()
        loss, stats, approx_kl = self._actor_step_loss(full, log_prob, entropy, clip_range, jc)
        run.add(stats, approx_kl)
        run.loss = loss.detach()
        self._gradient_step(loss)
        run.actor_updates += 1
        run.epochs_run += 1
        with th.no_grad():
            run.kl = exact_kl(old_distribution, self.policy.get_distribution(full.observations), "mean").item()
        if run.kl > self.target_kl:
            break


def test_full_batch_forward_reuse_equals_the_naive_loop(monkeypatch):
    """The step's forward reused for the next KL check gives the same weights as two forwards per step."""
    # a KL limit that stops some updates early
    kwargs = {**P2BPO.paper_profile, **SMALL, "target_kl": 1e-3, "actor_epochs": 30, "learning_rate": 3e-3}
    logged = _Logged(["train/n_epochs_run"])
    fast = P2BPO("MlpPolicy", "SafeToySpeed-v0", seed=3, **kwargs).learn(1800, callback=logged)  # each seeds the RNGs
    assert min(v["train/n_epochs_run"] for v in logged.values) < 30  # the KL stop fired in at least one update
    naive = P2BPO("MlpPolicy", "SafeToySpeed-v0", seed=3, **kwargs)
    monkeypatch.setattr(naive, "_train_actor", _naive_train_actor.__get__(naive))
    naive.learn(1800)
    for p, q in zip(fast.policy.parameters(), naive.policy.parameters(), strict=True):
        assert th.allclose(p, q, atol=1e-6)


def test_fixed_std_survives_save_load_and_continue(tmp_path):
    model = P2BPO("MlpPolicy", "SafeToySpeed-v0", seed=0, **{**P2BPO.paper_profile, **SMALL})
    model.learn(1200)
    path = tmp_path / "model.zip"
    model.save(path)
    loaded = P2BPO.load(path, env=model.get_env())
    assert th.equal(loaded.policy.log_std, model.policy.log_std)
    assert not loaded.policy.log_std.requires_grad
    assert all(p is not loaded.policy.log_std for g in loaded.policy.optimizer.param_groups for p in g["params"])
    record = _Record()
    loaded.learn(1200, callback=record, reset_num_timesteps=False)
    for progress, std, _ in record.seen:
        assert th.allclose(std, th.full_like(std, 0.499 * progress + 0.01))
    assert len(record.seen) == 2 and record.seen[0][0] == pytest.approx(1 - 1200 / 2400)


def test_separate_schedule_minibatches_and_kl_stop():
    """Actor minibatches with the KL checked after each pass; the critics in their own minibatches."""
    model = PPOLag(
        "MlpPolicy", "SafeToySpeed-v0", seed=0, n_steps=400, actor_epochs=5, actor_batch_size=100, critic_epochs=3,
        critic_batch_size=200, target_kl=None,
    )  # fmt: skip
    logged = _Logged(["train/actor_updates", "train/critic_updates"])
    model.learn(800, callback=logged)
    assert logged.values == [{"train/actor_updates": 20, "train/critic_updates": 6}]


def test_separate_schedule_settings_need_critic_batch_size():
    with pytest.raises(ValueError, match="actor_epochs set without critic_batch_size"):
        PPOLag("MlpPolicy", "SafeToySpeed-v0", actor_epochs=80)
    with pytest.raises(ValueError, match="critic_batch_size must be a positive integer"):
        PPOLag("MlpPolicy", "SafeToySpeed-v0", critic_batch_size=0)


def test_fixed_std_needs_a_gaussian_policy():
    with pytest.raises(ValueError, match=r"fixed std .* needs a diagonal Gaussian"):
        PPOLag("MlpPolicy", "SafeToySpeedDiscrete-v0", std_schedule=0.5)


def test_legacy_kl_averages_over_action_dims():
    from stable_baselines3.common.distributions import DiagGaussianDistribution

    old = DiagGaussianDistribution(3).proba_distribution(th.zeros(5, 3), th.zeros(3))
    new = DiagGaussianDistribution(3).proba_distribution(th.ones(5, 3), th.zeros(3))
    assert exact_kl(old, new, "sum").item() == pytest.approx(1.5)
    assert exact_kl(old, new, "mean").item() == pytest.approx(0.5)


def test_legacy_profile_values():
    """The numbers read from SafePO-legacy (docs/algorithms/profiles.rst lists their source lines)."""
    p = SAFEPO_LEGACY_PROFILE
    assert (p["actor_epochs"], p["actor_batch_size"], p["critic_epochs"], p["critic_batch_size"]) == (80, None, 40, 1875)
    assert p["n_steps"] // p["critic_batch_size"] == 16
    assert p["critic_learning_rate"] == 1e-4 and p["max_grad_norm"] is None and p["critic_l2_coef"] == 0.0
    assert p["std_schedule"](1.0) == pytest.approx(0.509) and p["std_schedule"](0.0) == pytest.approx(0.01)
    assert np.isclose(p["std_schedule"](0.5), 0.499 * 0.5 + 0.01)
    assert copy.deepcopy(p)["target_kl"] == 2.0
