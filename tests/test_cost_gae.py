"""Cost GAE, the timeout bootstrap of the cost critic, and episode-cost bookkeeping."""

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import DummyVecEnv

from sb3_safe import PPOLag
from sb3_safe.common.buffers import compute_gae


class ScriptedCostEnv(gym.Env):
    """Plays a fixed script of (cost, terminated, truncated) per step, across episodes."""

    observation_space = gym.spaces.Box(-1, 1, (1,), np.float32)
    action_space = gym.spaces.Box(-1, 1, (1,), np.float32)

    def __init__(self, script):
        self.script = script
        self.t = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return np.zeros(1, np.float32), {}

    def step(self, action):
        cost, terminated, truncated = self.script[self.t % len(self.script)]
        self.t += 1
        return np.zeros(1, np.float32), 0.0, terminated, truncated, {"cost": float(cost)}


def _constant_critics(model, value, cost_value):
    with th.no_grad():
        model.policy.value_net.weight.zero_()
        model.policy.value_net.bias.fill_(value)
        model.policy.cost_value_net.weight.zero_()
        model.policy.cost_value_net.bias.fill_(cost_value)


def test_cost_gae_hand_computed_with_truncation_and_termination():
    # Episode 1: steps 0-1, terminated. Episode 2: steps 2-3, truncated (time limit). Step 4 starts episode 3.
    script = [(1, False, False), (2, True, False), (0, False, False), (3, False, True), (1, False, False)]
    env = DummyVecEnv([lambda: ScriptedCostEnv(script)])
    model = PPOLag("MlpPolicy", env, n_steps=5, batch_size=5, cost_gamma=0.9, cost_gae_lambda=0.8, seed=0)
    _constant_critics(model, value=0.0, cost_value=0.5)
    _, callback = model._setup_learn(5, None)
    callback.on_training_start(locals(), globals())
    assert model.collect_rollouts(model.env, callback, model.rollout_buffer, 5)
    buf = model.rollout_buffer
    # By hand (γc = 0.9, λc = 0.8, Vc ≡ 0.5): the truncated step's cost becomes 3 + 0.9·0.5 = 3.45;
    # δ = [0.95, 1.5, -0.05, 2.95, 0.95];
    # A4 = 0.95, A3 = 2.95, A2 = -0.05 + 0.72·2.95 = 2.074, A1 = 1.5, A0 = 0.95 + 0.72·1.5 = 2.03
    np.testing.assert_allclose(buf.costs[:, 0], [1, 2, 0, 3.45, 1], rtol=1e-6)
    np.testing.assert_allclose(buf.raw_costs[:, 0], [1, 2, 0, 3, 1], rtol=1e-6)
    np.testing.assert_allclose(buf.cost_advantages[:, 0], [2.03, 1.5, 2.074, 2.95, 0.95], rtol=1e-5)
    np.testing.assert_allclose(buf.cost_returns[:, 0], np.array([2.03, 1.5, 2.074, 2.95, 0.95]) + 0.5, rtol=1e-5)
    # Episode costs are the raw sums: the timeout bootstrap never leaks into them
    assert list(model.ep_cost_buffer) == [3.0, 3.0]


def test_compute_gae_matches_reference_loop():
    rng = np.random.default_rng(0)
    n_steps, n_envs = 7, 3
    rewards, values = rng.normal(size=(n_steps, n_envs)), rng.normal(size=(n_steps, n_envs))
    starts = (rng.random((n_steps, n_envs)) < 0.3).astype(np.float32)
    last_values, dones = rng.normal(size=n_envs), np.array([True, False, False])
    adv = compute_gae(rewards, values, starts, last_values, dones, 0.97, 0.9)
    for env in range(n_envs):
        expected, running = np.zeros(n_steps), 0.0
        for t in reversed(range(n_steps)):
            nonterminal = 1.0 - (dones[env] if t == n_steps - 1 else starts[t + 1, env])
            next_value = last_values[env] if t == n_steps - 1 else values[t + 1, env]
            delta = rewards[t, env] + 0.97 * next_value * nonterminal - values[t, env]
            running = delta + 0.97 * 0.9 * nonterminal * running
            expected[t] = running
        np.testing.assert_allclose(adv[:, env], expected, rtol=1e-5, atol=1e-6)


def test_cost_value_learns_infinite_horizon_only_with_bootstrap():
    """Cost 1 on every step of an endless task cut by a time limit every 10 steps: V_c → 1/(1 − γc) = 10.

    Without the timeout bootstrap the targets would be the truncated sums, whose mean over the 10
    steps of an episode is 10·(1 − mean(0.9^1..0.9^10)) ≈ 4.1."""
    script = [(1, False, False)] * 9 + [(1, False, True)]
    env = DummyVecEnv([lambda: ScriptedCostEnv(script)])
    model = PPOLag("MlpPolicy", env, n_steps=50, batch_size=50, n_epochs=20, cost_gamma=0.9, seed=0,
                   critic_l2_coef=0.0, learning_rate=1e-2, target_kl=None)  # fmt: skip
    model.learn(3000)
    cost_value = model.policy.predict_cost_values(th.zeros(1, 1)).item()
    assert cost_value == pytest.approx(1 / (1 - 0.9), abs=1.0)


class _CostsSeen(BaseCallback):
    def __init__(self):
        super().__init__()
        self.seen = []

    def _on_step(self):
        self.seen.append(self.locals["costs"].copy())  # the raw per-step costs are visible to callbacks
        return True


def test_ep_cost_mean_equals_true_episode_sums():
    script = [(0.5, False, False), (0.25, False, False), (1.0, False, True)]
    env = DummyVecEnv([lambda: ScriptedCostEnv(script)] * 2)
    model = PPOLag("MlpPolicy", env, n_steps=6, batch_size=12, seed=0)
    callback = _CostsSeen()
    model.learn(12, callback=callback)
    assert list(model.ep_cost_buffer) == [1.75] * 4
    assert np.concatenate(callback.seen).sum() == pytest.approx(7.0)


def test_batched_cost_values_equal_per_step_values():
    """The rollout's cost values, computed in one batched pass, equal the cost head evaluated at each step."""
    model = PPOLag("MultiInputPolicy", "SafeToySpeedDict-v0", n_steps=37, batch_size=37, seed=0)
    _, callback = model._setup_learn(37, None)
    callback.on_training_start(locals(), globals())
    model.collect_rollouts(model.env, callback, model.rollout_buffer, 37)
    buf = model.rollout_buffer
    for t in (0, 17, 36):
        obs = {key: th.as_tensor(value[t]) for key, value in buf.observations.items()}
        with th.no_grad():
            _, _, cost_value, _ = model.policy.forward_with_cost(obs)
        assert buf.cost_values[t, 0] == pytest.approx(cost_value.item(), abs=1e-6)
    assert np.unique(buf.cost_values).size > 1
