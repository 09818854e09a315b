"""SACLag, TD3Lag and DDPGLag: the cost buffers, HER, save/load, bad costs, logs and SB3's features.

The learning check (SAC above the limit, SACLag and TD3Lag within it with a positive return) is in
tests/test_off_policy_learning.py. Budgets here are a few hundred env steps with tiny networks.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3 import SAC
from stable_baselines3.common.buffers import DictReplayBuffer, ReplayBuffer
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.logger import configure
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from stable_baselines3.common.vec_env import VecNormalize
from stable_baselines3.her.her_replay_buffer import HerReplayBuffer

from sb3_safe import DDPGLag, SACLag, TD3Lag
from sb3_safe.common.costs import MissingCostError, NonFiniteCostError
from sb3_safe.common.replay_buffers import CostDictReplayBuffer, CostHerReplayBuffer, CostReplayBuffer

ALGOS = [SACLag, TD3Lag, DDPGLag]
#: one gradient step per 8 env steps: the tests check the plumbing, not the learning
TINY = dict(
    learning_starts=50, batch_size=16, buffer_size=1000, train_freq=8, gradient_steps=1, policy_kwargs=dict(net_arch=[8]),
    seed=0, device="cpu",
)  # fmt: skip


def tiny(**overrides: Any) -> dict[str, Any]:
    """TINY with fresh policy_kwargs (SB3 adds keys to the dict it is given)."""
    return {**TINY, "policy_kwargs": dict(TINY["policy_kwargs"]), **overrides}


def toy(n_envs: int = 1, seed: int = 0, **env_kwargs: Any):
    return make_vec_env("SafeToySpeed-v0", n_envs=n_envs, seed=seed, env_kwargs=env_kwargs or None)


class GoalLineEnv(gym.Env):
    """A point on a line must reach a goal in [-1, 1]; the cost is 1 where ``|position| > 0.8`` (it depends on the
    state reached, not on the goal). Goal-conditioned in HER's format, 10-step episodes."""

    def __init__(self, with_cost: bool = True):
        box = spaces.Box(-2.0, 2.0, shape=(1,), dtype=np.float32)
        self.observation_space = spaces.Dict({"observation": box, "achieved_goal": box, "desired_goal": box})
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self.with_cost = with_cost
        self._t, self._pos, self._goal = 0, np.zeros(1, np.float32), np.zeros(1, np.float32)

    def _obs(self) -> dict[str, np.ndarray]:
        return {"observation": self._pos.copy(), "achieved_goal": self._pos.copy(), "desired_goal": self._goal.copy()}

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self._t, self._pos = 0, np.zeros(1, np.float32)
        self._goal = self.np_random.uniform(-1.0, 1.0, size=1).astype(np.float32)
        return self._obs(), {}

    def compute_reward(self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any) -> np.ndarray:
        return -(np.abs(achieved_goal - desired_goal).sum(axis=-1) > 0.1).astype(np.float32)

    def step(self, action: np.ndarray):
        self._pos = np.clip(self._pos + 0.3 * np.asarray(action, np.float32).reshape(1), -2.0, 2.0)
        self._t += 1
        info: dict[str, Any] = {"is_success": float(abs(self._pos[0] - self._goal[0]) <= 0.1)}
        if self.with_cost:
            info["cost"] = float(abs(self._pos[0]) > 0.8)
        reward = float(self.compute_reward(self._pos, self._goal, info))
        return self._obs(), reward, False, self._t >= 10, info


# --------------------------------------------------------------------------------------------------------------
# The buffers
# --------------------------------------------------------------------------------------------------------------
def _fill(buffer, n_steps: int, n_envs: int, dict_obs: bool = False, dones_every: int = 0) -> None:
    """Transitions whose action and cost both encode (step, env), so a sample shows whether they stay paired."""
    for t in range(n_steps):
        code = (t * n_envs + np.arange(n_envs)).astype(np.float32) / 1000.0
        obs: Any = np.zeros((n_envs, 2), np.float32)
        if dict_obs:
            obs = {k: np.full((n_envs, 1), 0.5, np.float32) for k in ("observation", "achieved_goal", "desired_goal")}
        done = np.full(n_envs, dones_every > 0 and (t + 1) % dones_every == 0)
        infos = [{"cost": float(c)} for c in code]
        buffer.add(obs, obs, code.reshape(n_envs, 1), np.zeros(n_envs), done, infos)


@pytest.mark.parametrize("n_envs", [1, 3])
def test_replay_buffer_samples_keep_each_transition_with_its_cost(n_envs):
    box = spaces.Box(-1, 1, (2,), np.float32)
    act = spaces.Box(-1, 1, (1,), np.float32)
    ours, sb3 = CostReplayBuffer(100, box, act, n_envs=n_envs), ReplayBuffer(100, box, act, n_envs=n_envs)
    _fill(ours, 30, n_envs)
    _fill(sb3, 30, n_envs)
    np.random.seed(1)
    sample = ours.sample(64)
    after_ours = np.random.get_state()[1].copy()
    np.random.seed(1)
    reference = sb3.sample(64)
    assert np.array_equal(after_ours, np.random.get_state()[1])  # the same random numbers drawn as SB3's buffer
    assert th.equal(sample.actions, reference.actions)
    assert th.equal(sample.costs, sample.actions)


def test_dict_and_her_buffers_keep_each_transition_with_its_cost():
    env = make_vec_env(GoalLineEnv, n_envs=2, seed=0)
    obs_space, act = env.observation_space, env.action_space
    buffer = CostDictReplayBuffer(100, obs_space, act, n_envs=2)
    _fill(buffer, 30, 2, dict_obs=True)
    sample = buffer.sample(64)
    assert th.equal(sample.costs, sample.actions)
    her = CostHerReplayBuffer(200, obs_space, act, env=env, n_envs=2, n_sampled_goal=4)
    _fill(her, 40, 2, dict_obs=True, dones_every=10)
    sample = her.sample(64)
    # 80 % of the batch are relabelled transitions: new goals and rewards, the stored cost
    assert th.equal(sample.costs, sample.actions)


def test_sb3_buffer_classes_become_cost_buffers_and_others_are_refused():
    env = make_vec_env(GoalLineEnv, n_envs=1, seed=0)
    her = SACLag("MultiInputPolicy", env, replay_buffer_class=HerReplayBuffer, **tiny())
    assert type(her.replay_buffer) is CostHerReplayBuffer
    assert type(SACLag("MultiInputPolicy", env, **tiny()).replay_buffer) is CostDictReplayBuffer
    assert type(TD3Lag("MultiInputPolicy", env, replay_buffer_class=DictReplayBuffer, **tiny()).replay_buffer) is (
        CostDictReplayBuffer
    )
    assert type(SACLag("MlpPolicy", toy(), **tiny()).replay_buffer) is CostReplayBuffer

    class OtherBuffer(ReplayBuffer):
        pass

    with pytest.raises(TypeError, match="OtherBuffer does not store costs"):
        SACLag("MlpPolicy", toy(), replay_buffer_class=OtherBuffer, **tiny())


# --------------------------------------------------------------------------------------------------------------
# HER
# --------------------------------------------------------------------------------------------------------------
def test_her_learns_on_a_goal_env_with_a_cost():
    env = make_vec_env(GoalLineEnv, n_envs=1, seed=0)
    model = SACLag(
        "MultiInputPolicy",
        env,
        replay_buffer_class=HerReplayBuffer,
        replay_buffer_kwargs=dict(n_sampled_goal=4, goal_selection_strategy="future"),
        cost_limit=1.0,
        **tiny(learning_starts=100, batch_size=64),
    )
    model.learn(400)
    buffer = model.replay_buffer
    n = buffer.pos
    positions = buffer.next_observations["observation"][:n, 0, 0]
    # the stored costs are the env's: 1 exactly where the state reached is beyond 0.8
    assert np.array_equal(buffer.costs[:n, 0], (np.abs(positions) > 0.8).astype(np.float32))
    sample = buffer.sample(256)
    reached = sample.next_observations["observation"][:, 0]
    assert th.equal(sample.costs[:, 0], (reached.abs() > 0.8).float())  # relabelled ones included
    assert "train/cost_critic_loss" in model.logger.name_to_value and len(model.ep_cost_buffer) == 40


def test_her_without_a_cost_says_so():
    env = make_vec_env(lambda: GoalLineEnv(with_cost=False), n_envs=1, seed=0)
    model = SACLag("MultiInputPolicy", env, replay_buffer_class=HerReplayBuffer, **tiny())
    with pytest.raises(MissingCostError, match=r"at env step 1 .*without the cost key 'cost'.*HerReplayBuffer .*relabel"):
        model.learn(20)


# --------------------------------------------------------------------------------------------------------------
# Bad costs
# --------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("cost", "error", "message"),
    [
        (None, MissingCostError, r"without the cost key 'cost'"),
        (float("nan"), NonFiniteCostError, r"non-finite cost info\['cost'\] = nan"),
        ("1.5", NonFiniteCostError, r"not a number: '1.5' \(str\).*float\(\.\.\.\)"),
    ],
)
@pytest.mark.parametrize("algo", [SACLag, TD3Lag])
def test_bad_costs_are_clear_errors_naming_the_step(algo, cost, error, message):
    def make():
        env = gym.make("SafeToySpeed-v0")

        class Bad(gym.Wrapper):
            def step(self, action):
                obs, reward, terminated, truncated, info = self.env.step(action)
                if self.env.unwrapped._t == 7:
                    info = {k: v for k, v in info.items() if k != "cost"}
                    if cost is not None:
                        info["cost"] = cost
                return obs, reward, terminated, truncated, info

        return Bad(env)

    model = algo("MlpPolicy", make_vec_env(make, n_envs=1, seed=0), **tiny())
    with pytest.raises(error, match=r"SafeToySpeed-v0.*at env step 7 \(num_timesteps\).*" + message):
        model.learn(30)


def test_cost_limit_and_pid_keys_are_checked():
    with pytest.raises(ValueError, match="cost_limit must be >= 0"):
        SACLag("MlpPolicy", toy(), cost_limit=-1.0, **tiny())
    with pytest.raises(ValueError, match=r"multiplier_pid has unknown keys \['kq'\]"):
        TD3Lag("MlpPolicy", toy(), multiplier_pid=dict(kq=0.1), **tiny())


# --------------------------------------------------------------------------------------------------------------
# Save and load, logs, multiplier
# --------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("algo", ALGOS)
def test_save_load_is_exact(algo, tmp_path):
    model = algo("MlpPolicy", toy(), cost_limit=5.0, multiplier_lr=0.1, **tiny())
    model.learn(400)
    assert model.lagrange_multiplier > 0.001  # the toy's episodes cost far more than 5
    model.save(tmp_path / "model")
    model.save_replay_buffer(tmp_path / "buffer")
    loaded = algo.load(tmp_path / "model", env=toy())
    loaded.load_replay_buffer(tmp_path / "buffer")
    obs = np.random.default_rng(0).uniform(-1, 1, (20, 2)).astype(np.float32)
    assert np.array_equal(model.predict(obs, deterministic=True)[0], loaded.predict(obs, deterministic=True)[0])
    assert loaded.lagrange_multiplier == model.lagrange_multiplier
    sa, sb = model.policy.state_dict(), loaded.policy.state_dict()
    assert any("cost_critic" in k for k in sa) and all(th.equal(sa[k], sb[k]) for k in sa)
    assert np.array_equal(loaded.replay_buffer.costs, model.replay_buffer.costs) and model.replay_buffer.costs.sum() > 0
    assert loaded.penalty_state.optimizer.state_dict()["state"]  # the multiplier's Adam moments
    # and it trains on, from the loaded buffer
    loaded.learn(96, reset_num_timesteps=False)
    assert loaded.num_timesteps == 496


@pytest.mark.parametrize("algo", [SACLag, TD3Lag])
def test_one_head_cost_critic(algo, tmp_path):
    """``policy_kwargs=dict(n_cost_critics=1)`` (OmniSafe's cost critic): one cost head and target head beside the
    twin reward critic; it trains, and save/load keeps it; a bad count is a clear error."""
    model = algo("MlpPolicy", toy(), cost_limit=5.0, **tiny(policy_kwargs=dict(net_arch=[8], n_cost_critics=1)))
    assert len(model.cost_critic.q_networks) == len(model.cost_critic_target.q_networks) == 1
    assert len(model.critic.q_networks) == 2
    before = [p.clone() for p in model.cost_critic.parameters()]
    model.learn(300)
    assert any(not th.equal(a, b) for a, b in zip(before, model.cost_critic.parameters(), strict=True))
    model.save(tmp_path / "model")
    loaded = algo.load(tmp_path / "model")
    assert len(loaded.cost_critic.q_networks) == 1 and loaded.policy.n_cost_critics == 1
    assert algo("MlpPolicy", toy(), **tiny()).policy.n_cost_critics is None  # default: as many as n_critics
    with pytest.raises(ValueError, match=r"n_cost_critics must be a positive integer"):
        algo("MlpPolicy", toy(), **tiny(policy_kwargs=dict(n_cost_critics=0)))


def test_loading_the_wrong_class_or_an_sb3_buffer_is_refused(tmp_path):
    model = SACLag("MlpPolicy", toy(), **tiny())
    model.save(tmp_path / "model")
    with pytest.raises(ValueError, match=r"is a checkpoint of SACLag, not of TD3Lag"):
        TD3Lag.load(tmp_path / "model")
    sac = SAC("MlpPolicy", toy(), **tiny())
    sac.save_replay_buffer(tmp_path / "sb3_buffer")
    with pytest.raises(TypeError, match="without costs"):
        model.load_replay_buffer(tmp_path / "sb3_buffer")


def test_logs_and_pid_multiplier():
    model = SACLag("MlpPolicy", toy(), cost_limit=5.0, multiplier_pid=dict(kp=0.05, ki=0.01, kd=0.0), **tiny())
    model.set_logger(configure(None, ["csv"]))
    values: dict[str, float] = {}
    dump = model.logger.dump

    def keep(step=0):
        values.update(model.logger.name_to_value)
        dump(step)

    model.logger.dump = keep
    model.learn(400, log_interval=1)
    for key in ("rollout/ep_cost_mean", "train/cost_weight", "train/cost_critic_loss", "train/episode_cost_estimate"):
        assert key in values, key
    assert values["rollout/ep_cost_mean"] > 5.0 and values["train/cost_weight"] > 0  # PID's λ rises with the error


# --------------------------------------------------------------------------------------------------------------
# What an SB3 user does with SAC
# --------------------------------------------------------------------------------------------------------------
def test_vecnormalize_two_envs_and_gradient_settings():
    env = VecNormalize(toy(n_envs=2), norm_obs=True, norm_reward=True)
    model = SACLag("MlpPolicy", env, **tiny(train_freq=(4, "step"), gradient_steps=-1))
    model.learn(320)
    assert model.num_timesteps == 320 and model.replay_buffer.n_envs == 2
    # the buffer stores the raw costs (VecNormalize does not touch info["cost"]): 1 per step above speed 0.5
    speeds = model.replay_buffer.next_observations[: model.replay_buffer.pos, :, 0]
    assert np.array_equal(model.replay_buffer.costs[: model.replay_buffer.pos], (speeds > 0.5).astype(np.float32))
    assert len(model.ep_cost_buffer) == 2  # 160 steps per env: one 100-step episode each


class LinearExtractor(BaseFeaturesExtractor):
    """A features extractor with weights (SB3's FlattenExtractor has none)."""

    def __init__(self, observation_space: spaces.Box):
        super().__init__(observation_space, features_dim=4)
        self.linear = th.nn.Linear(int(np.prod(observation_space.shape)), 4)

    def forward(self, observations: th.Tensor) -> th.Tensor:
        return self.linear(observations)


@pytest.mark.parametrize("algo", [SACLag, TD3Lag])
def test_a_shared_features_extractor_still_trains_with_the_actor(algo):
    """The critics' weights are frozen during the actor's step (a speed-up); an extractor they share with the actor,
    which only the actor's optimizer trains, is not."""
    kwargs = dict(net_arch=[8], share_features_extractor=True, features_extractor_class=LinearExtractor)
    model = algo("MlpPolicy", toy(), **tiny(policy_kwargs=kwargs))
    before = model.actor.features_extractor.linear.weight.detach().clone()
    model.learn(120)
    assert model.critic.features_extractor is model.actor.features_extractor
    assert not th.equal(before, model.actor.features_extractor.linear.weight)
    assert all(p.requires_grad for p in model.policy.parameters())
