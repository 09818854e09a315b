"""MutableStepLimit semantics, propagation through VecEnvs, wrapper ordering with Monitor."""

import gymnasium as gym
from tests.marathon import marathon_helpers as helpers
import numpy as np
import pytest
from stable_baselines3 import A2C
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

import sb3_safe  # noqa: F401  (registers the Marathon ids)
from sb3_safe.callbacks import DynamicLimitCurriculum
from sb3_safe.marathon.step_limit import MutableStepLimit, make_marathon_env


def run_episode(env, seed=0):
    env.reset(seed=seed)
    steps = 0
    while True:
        _, _, terminated, truncated, info = env.step(env.action_space.sample())
        steps += 1
        if terminated or truncated:
            return steps, terminated, truncated, info


def test_truncates_at_limit_and_reports_info():
    env = make_marathon_env(helpers.FAKE_ID, 7)
    steps, terminated, truncated, info = run_episode(env)
    assert (steps, terminated, truncated) == (7, False, True)
    assert info["step_limit"] == {"limit": 7, "length": 7, "limit_reached": True, "terminated": False}
    env.set_step_limit(None)
    env_never = make_marathon_env(helpers.FAKE_ID, None, fall_at=30)
    steps, terminated, truncated, info = run_episode(env_never)
    assert (steps, terminated, truncated) == (30, True, False)
    assert info["step_limit"]["limit_reached"] is False and info["step_limit"]["limit"] is None


def test_fall_exactly_on_step_limit_is_reached_by_length_not_by_sb3_truncated():
    env = make_marathon_env(helpers.FAKE_ID, 5, fall_at=5)
    steps, terminated, truncated, info = run_episode(env)
    assert steps == 5 and terminated and truncated  # both flags from the env; SB3 reads it as a fall
    assert info["step_limit"]["limit_reached"] is True
    venv = DummyVecEnv([lambda: Monitor(make_marathon_env(helpers.FAKE_ID, 5, fall_at=5))])
    venv.reset()
    for _ in range(5):
        _, _, dones, infos = venv.step(np.zeros((1, 1)))
    assert dones[0]
    assert infos[0]["TimeLimit.truncated"] is False  # "sb3_truncated" misses it
    assert infos[0]["step_limit"]["limit_reached"] is True  # "length" counts it


@pytest.mark.parametrize("reached, expected_state", [("length", 1), ("sb3_truncated", 0)])
def test_reached_modes_in_the_callback(reached, expected_state):
    env = make_vec_env(lambda: make_marathon_env(helpers.FAKE_ID, 5, fall_at=5), n_envs=1)
    curriculum = DynamicLimitCurriculum([(2, 5), (1, 10)], reached=reached)
    A2C("MlpPolicy", env, n_steps=10, device="cpu").learn(10, callback=curriculum)
    assert curriculum.schedule.index == expected_state


def test_truncation_as_terminal():
    env = make_marathon_env(helpers.FAKE_ID, 4, truncation_as_terminal=True)
    steps, terminated, truncated, info = run_episode(env)
    assert (steps, terminated, truncated) == (4, True, False)
    assert info["step_limit"]["limit_reached"] is True and info["step_limit"]["terminated"] is False


def test_set_step_limit_now_and_next_reset():
    env = make_marathon_env(helpers.FAKE_ID, 10)
    env.reset(seed=0)
    for _ in range(6):
        env.step(env.action_space.sample())
    env.set_step_limit(4, when="now")  # lower than elapsed: the next step truncates
    _, _, _, truncated, info = env.step(env.action_space.sample())
    assert truncated and info["step_limit"]["length"] == 7 and info["step_limit"]["limit"] == 4
    env.set_step_limit(20, when="next_reset")
    assert env.get_step_limit() == 4
    steps, *_ = run_episode(env)
    assert steps == 20 and env.step_limit == 20


def test_increasing_limit_now_extends_the_running_episode():
    env = make_marathon_env(helpers.FAKE_ID, 5)
    env.reset(seed=0)
    for _ in range(4):
        env.step(env.action_space.sample())
    env.set_step_limit(8)
    steps = 4
    while True:
        *_, truncated, _ = env.step(env.action_space.sample())
        steps += 1
        if truncated:
            break
    assert steps == 8


@pytest.mark.parametrize("bad", [0, -3, 2.5, "10", True])
def test_bad_limits_are_rejected(bad):
    with pytest.raises((TypeError, ValueError)):
        make_marathon_env(helpers.FAKE_ID, bad)
    env = make_marathon_env(helpers.FAKE_ID, 10)
    with pytest.raises((TypeError, ValueError)):
        env.set_step_limit(bad)
    with pytest.raises(ValueError, match="when"):
        env.set_step_limit(5, when="later")


def test_step_limit_is_read_only():
    env = make_marathon_env(helpers.FAKE_ID, 10)
    with pytest.raises(AttributeError):
        env.step_limit = 3


def test_factory_has_no_time_limit_and_refuses_max_episode_steps():
    env = make_marathon_env("sb3_safe_test/ConstantVelocity-v0", 3)
    inner = env.env
    while isinstance(inner, gym.Wrapper):
        assert not isinstance(inner, gym.wrappers.TimeLimit)
        inner = inner.env
    with pytest.raises(TypeError, match="max_episode_steps"):
        make_marathon_env(helpers.FAKE_ID, 3, max_episode_steps=10)


def test_registered_marathon_id_is_unwrapped_by_the_factory():
    # the registered id builds a MutableStepLimit(1000) itself; the factory must not nest a second limit
    env = make_marathon_env("MarathonHopper-v5", 5000)
    chain, inner = [], env
    while isinstance(inner, gym.Wrapper):
        chain.append(type(inner))
        inner = inner.env
    assert chain.count(MutableStepLimit) == 1
    assert gym.spec("MarathonHopper-v5").max_episode_steps is None
    # rl-zoo3 style: the registered id with env_kwargs, no TimeLimit, the limit reachable through env_method
    venv = make_vec_env("MarathonHopper-v5", n_envs=1, env_kwargs={"limit": 125})
    assert venv.env_method("get_step_limit") == [125]
    assert not venv.envs[0].env.spec.max_episode_steps


def test_monitor_is_outside_the_limit_and_reports_cut_episodes():
    venv = make_vec_env(lambda: make_marathon_env(helpers.FAKE_ID, 6), n_envs=2)
    assert isinstance(venv.envs[0], Monitor) and isinstance(venv.envs[0].env, MutableStepLimit)
    venv.reset()
    lengths = []
    for _ in range(12):
        _, _, dones, infos = venv.step(np.zeros((2, 1)))
        lengths += [info["episode"]["l"] for done, info in zip(dones, infos, strict=True) if done]
    assert lengths == [6, 6, 6, 6]
    # the pitfall the factory avoids: wrapper_class puts the limit outside Monitor, Monitor never sees the cut
    outside = make_vec_env(
        lambda: gym.make(helpers.FAKE_ID), n_envs=1, wrapper_class=MutableStepLimit, wrapper_kwargs={"limit": 6}
    )
    outside.reset()
    for _ in range(6):
        _, _, dones, infos = outside.step(np.zeros((1, 1)))
    assert dones[0] and "episode" not in infos[0]


@pytest.mark.parametrize("vec_env_cls", [DummyVecEnv, SubprocVecEnv])
def test_limit_propagates_to_every_env(vec_env_cls):
    kwargs = {"start_method": "spawn"} if vec_env_cls is SubprocVecEnv else None
    venv = make_vec_env(
        lambda: make_marathon_env(helpers.FAKE_ID, 5), n_envs=2, vec_env_cls=vec_env_cls, vec_env_kwargs=kwargs
    )
    try:
        curriculum = DynamicLimitCurriculum([(4, 5), (2, 10), (1, 20)])
        # 2 envs x 10 steps = 4 episodes of 5 steps -> one advance to L=10
        A2C("MlpPolicy", venv, n_steps=10, device="cpu").learn(20, callback=curriculum)
        assert curriculum.schedule.step_limit == 10
        assert venv.get_attr("step_limit") == [10, 10]
        assert venv.env_method("get_step_limit") == [10, 10]
        # regression: set_attr writes an attribute on the outermost wrapper (Monitor); the effective limit stays
        venv.set_attr("step_limit", 3)
        assert venv.env_method("get_step_limit") == [10, 10]
        venv.reset()
        steps, dones = 0, np.zeros(2, dtype=bool)
        while not dones.any() and steps < 20:
            _, _, dones, infos = venv.step(np.zeros((2, 1)))
            steps += 1
        assert steps == 10 and dones.all() and all(info["step_limit"]["limit"] == 10 for info in infos)
    finally:
        venv.close()


def test_elapsed_time_feature():
    from sb3_safe.marathon.step_limit import ElapsedTimeFeature

    env = ElapsedTimeFeature(make_marathon_env(helpers.FAKE_ID, 3), scale=0.5)
    assert env.observation_space.shape == (2,) and env.observation_space.high[1] == np.inf
    obs, _ = env.reset(seed=0)
    assert obs[1] == 0.0 and env.observation_space.contains(obs)
    features = [env.step(env.action_space.sample())[0][1] for _ in range(3)]
    assert features == [0.5, 1.0, 1.5]
    assert env.reset(seed=1)[0][1] == 0.0
    # the feature does not depend on the limit: growing the limit keeps it valid
    env.get_wrapper_attr("set_step_limit")(10)
    assert [env.step(env.action_space.sample())[0][1] for _ in range(5)][-1] == 2.5
    with pytest.raises(TypeError, match="1-D Box"):
        ElapsedTimeFeature(_DiscreteObsEnv())


class _DiscreteObsEnv(gym.Env):
    observation_space = gym.spaces.Discrete(3)
    action_space = gym.spaces.Discrete(2)
