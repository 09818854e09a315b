"""The cost policy is a drop-in SB3 policy, and the wrappers and evaluation behave as SB3 users expect."""

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3 import PPO
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.monitor import Monitor

from sb3_safe import PPOLag, evaluate_safe_policy
from sb3_safe.common.policies import COST_CRITIC_GROUP, CostActorCriticPolicy
from sb3_safe.wrappers import (
    CostMonitor,
    CostWrapper,
    EpisodeCostWrapper,
    GymnasiumToSafetyGymnasium,
    SafetyGymnasiumToGymnasium,
)


def test_plain_ppo_trains_with_cost_policy():
    model = PPO(CostActorCriticPolicy, "SafeToySpeed-v0", n_steps=64, batch_size=32, n_epochs=1, seed=0)
    head = model.policy.cost_value_net.weight.detach().clone()
    actor = model.policy.action_net.weight.detach().clone()
    model.learn(128)
    assert not th.equal(actor, model.policy.action_net.weight)  # trained
    assert th.equal(head, model.policy.cost_value_net.weight)  # unused by PPO
    actions, values, log_prob = model.policy(th.zeros(2, 2))  # SB3's 3-tuple is unchanged
    assert actions.shape == (2, 1) and values.shape == (2, 1) and log_prob.shape == (2,)


def test_optimizer_groups_and_critic_learning_rate():
    model = PPOLag(
        "MlpPolicy", "SafeToySpeed-v0", n_steps=64, batch_size=64, n_epochs=1, learning_rate=1e-3, critic_learning_rate=5e-4
    )
    groups = {g["name"]: g for g in model.policy.optimizer.param_groups}
    assert set(groups) == {"actor", "reward_critic", "cost_critic"}
    n_params = sum(len(g["params"]) for g in groups.values())
    assert n_params == len(list(model.policy.parameters()))
    cost_ids = {id(p) for p in groups[COST_CRITIC_GROUP]["params"]}
    assert {id(p) for p in model.policy.cost_value_net.parameters()} <= cost_ids
    model.learn(64)
    assert groups["actor"]["lr"] == pytest.approx(1e-3) and groups["cost_critic"]["lr"] == pytest.approx(5e-4)
    assert model.penalty_state.optimizer.param_groups[0]["lr"] == pytest.approx(0.035)  # the multiplier keeps its own rate


def test_cost_head_is_trained():
    model = PPOLag("MlpPolicy", "SafeToySpeed-v0", n_steps=64, batch_size=32, n_epochs=2, seed=0)
    head = model.policy.cost_value_net.weight.detach().clone()
    model.learn(128)
    assert not th.equal(head, model.policy.cost_value_net.weight)


def test_cost_wrapper_and_adapters():
    env = CostWrapper(gym.make("Pendulum-v1"), lambda obs, act, next_obs, info: float(abs(act[0]) > 1.0))
    env.reset(seed=0)
    assert env.step(np.array([2.0], np.float32))[4]["cost"] == 1.0
    assert env.step(np.array([0.5], np.float32))[4]["cost"] == 0.0
    six = GymnasiumToSafetyGymnasium(env)
    result = six.step(np.array([2.0], np.float32))
    assert len(result) == 6 and result[2] == 1.0
    five = SafetyGymnasiumToGymnasium(six)
    assert five.step(np.array([2.0], np.float32))[4]["cost"] == 1.0
    plain = SafetyGymnasiumToGymnasium(gym.make("Pendulum-v1"))
    plain.reset(seed=0)
    with pytest.raises(ValueError, match="6-tuple"):
        plain.step(np.zeros(1, np.float32))


def test_cost_monitor_and_episode_cost_wrapper(tmp_path):
    env = CostMonitor(gym.make("SafeToySpeed-v0"), filename=str(tmp_path / "run"))
    env.reset(seed=0)
    done, info = False, {}
    while not done:
        _, _, terminated, truncated, info = env.step(np.ones(1, np.float32))
        done = terminated or truncated
    assert info["episode"]["c"] == 100.0 and info["episode"]["l"] == 100
    assert "c" in (tmp_path / "run.monitor.csv").read_text().splitlines()[1].split(",")

    vec = make_vec_env("SafeToySpeed-v0", n_envs=1, wrapper_class=EpisodeCostWrapper)
    vec.reset()
    for _ in range(100):
        _, _, dones, infos = vec.step(np.ones((1, 1), np.float32))
    assert dones[0] and infos[0]["episode"]["c"] == 100.0
    bare = EpisodeCostWrapper(gym.make("SafeToySpeed-v0"))  # no Monitor inside: never creates "episode"
    bare.reset(seed=0)
    for _ in range(100):
        info = bare.step(np.ones(1, np.float32))[4]
    assert "episode" not in info


def test_evaluate_safe_policy_matches_evaluate_policy():
    model = PPOLag("MlpPolicy", "SafeToySpeed-v0", n_steps=64, batch_size=64, seed=0)
    result = evaluate_safe_policy(model, Monitor(gym.make("SafeToySpeed-v0")), n_eval_episodes=3)
    assert len(result.returns) == len(result.costs) == len(result.lengths) == 3
    assert result.lengths == [100, 100, 100]
    assert all(0 <= c <= 100 for c in result.costs)
    assert 0.0 <= result.violation_rate(25.0) <= 1.0
    vec = make_vec_env("SafeToySpeed-v0", n_envs=2, seed=0)
    assert len(evaluate_safe_policy(model, vec, n_eval_episodes=5).costs) == 5


def test_fused_adam_by_default_and_user_choice_kept():
    policy = PPOLag("MlpPolicy", "SafeToySpeed-v0", n_steps=8, batch_size=8).policy
    assert policy.optimizer.defaults["fused"] is True
    assert "fused" not in policy.optimizer_kwargs  # not saved as if the user had asked for it
    chosen = PPOLag(
        "MlpPolicy", "SafeToySpeed-v0", n_steps=8, batch_size=8, policy_kwargs=dict(optimizer_kwargs=dict(foreach=True))
    )
    assert chosen.policy.optimizer.defaults["foreach"] is True and not chosen.policy.optimizer.defaults["fused"]
    sgd = PPOLag("MlpPolicy", "SafeToySpeed-v0", n_steps=8, batch_size=8, policy_kwargs=dict(optimizer_class=th.optim.SGD))
    assert isinstance(sgd.policy.optimizer, th.optim.SGD)


def test_per_group_gradient_clipping_equals_clip_grad_norm():
    model = PPOLag("MlpPolicy", "SafeToySpeed-v0", n_steps=8, batch_size=8, max_grad_norm=0.3)
    th.manual_seed(0)
    for p in model.policy.parameters():
        p.grad = th.randn_like(p) * 3
    expected = []
    for group in model.policy.optimizer.param_groups:
        grads = [p.grad.clone() for p in group["params"]]
        total = th.linalg.vector_norm(th.stack([g.norm() for g in grads]))
        expected += [g * min(1.0, 0.3 / (total.item() + 1e-6)) for g in grads]
    model._clip_gradients()
    actual = [p.grad for group in model.policy.optimizer.param_groups for p in group["params"]]
    for a, e in zip(actual, expected, strict=True):
        assert th.allclose(a, e, atol=1e-6)
    for group in model.policy.optimizer.param_groups:
        assert th.linalg.vector_norm(th.stack([p.grad.norm() for p in group["params"]])).item() <= 0.3 + 1e-5
