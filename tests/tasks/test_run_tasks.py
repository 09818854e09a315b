"""Run tasks (SafeAntRun-v0, SafeHumanoidRun-v0, SafeAntVelocity-v1, SafeHumanoidVelocity-v1) on MuJoCo."""

from __future__ import annotations

import math
import os
import pickle
import warnings

os.environ.setdefault("MUJOCO_GL", "egl")  # headless rendering; gymnasium reads it when a renderer is created

import gymnasium as gym
import numpy as np
import pytest

import sb3_safe  # noqa: F401  (registers the ids)

# gymnasium calls the -v0 ids "out of date" because -v1 ids exist; here they are deliberate variants.
pytestmark = pytest.mark.filterwarnings("ignore:.*out of date.*:DeprecationWarning")

RUN_IDS = {"SafeAntRun-v0": "Ant-v4", "SafeHumanoidRun-v0": "Humanoid-v4"}
VELOCITY_IDS = {"SafeAntVelocity-v1": ("Ant-v4", 2.6222), "SafeHumanoidVelocity-v1": ("Humanoid-v4", 1.4149)}
ALL_IDS = [*RUN_IDS, *VELOCITY_IDS]
BASE_OF = {**RUN_IDS, **{k: v[0] for k, v in VELOCITY_IDS.items()}}


def _make(env_id: str, **kwargs):
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*out of date.*")  # gymnasium nags about v4 -> v5
        return gym.make(env_id, **kwargs)


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_check_env(env_id):
    from gymnasium.utils.env_checker import check_env as gym_check_env
    from gymnasium.utils.passive_env_checker import env_render_passive_checker
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = _make(env_id, render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # unbounded Box observations, Humanoid's ±0.4 action bounds
        # gymnasium's render check would also open every declared mode, including "human" (a window), which a
        # headless machine cannot do; the rgb_array mode is checked just below.
        gym_check_env(env.unwrapped, skip_render_check=True)
        sb3_check_env(env, warn=True)
        env.reset(seed=0)
        env_render_passive_checker(env.unwrapped)
    frame = env.render()
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8 and frame.std() > 1.0
    env.close()


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_reward_obs_and_termination_unchanged_and_cost_from_velocity_info(env_id):
    """Same seed and actions as the plain Gymnasium env: identical obs/reward/flags; cost from its velocity info."""
    env, base = _make(env_id), _make(BASE_OF[env_id])
    assert env.observation_space == base.observation_space and env.action_space == base.action_space
    obs, _ = env.reset(seed=11)
    base_obs, _ = base.reset(seed=11)
    np.testing.assert_array_equal(obs, base_obs)
    rng = np.random.default_rng(0)
    threshold = VELOCITY_IDS[env_id][1] if env_id in VELOCITY_IDS else None
    speeds = []
    for _ in range(60):
        action = rng.uniform(env.action_space.low, env.action_space.high).astype(np.float32)
        obs, reward, terminated, truncated, info = env.step(action)
        base_obs, base_reward, base_terminated, base_truncated, base_info = base.step(action)
        np.testing.assert_array_equal(obs, base_obs)
        assert reward == base_reward and terminated == base_terminated and truncated == base_truncated
        for key, value in base_info.items():  # the base env's info is passed on untouched
            np.testing.assert_array_equal(info[key], value)
        speed = math.sqrt(base_info["x_velocity"] ** 2 + base_info["y_velocity"] ** 2)
        assert info["planar_speed"] == pytest.approx(speed, rel=1e-15, abs=1e-15)
        assert isinstance(info["cost"], float)
        if threshold is None:
            assert info["cost"] == pytest.approx(speed, rel=1e-15, abs=1e-15) and info["cost_speed"] == info["cost"]
        else:
            assert info["cost"] == (1.0 if speed > threshold else 0.0) and info["cost_velocity"] == info["cost"]
        speeds.append(speed)
        if terminated:
            break
    assert max(speeds) > 0.0
    env.close()
    base.close()


@pytest.mark.parametrize(("env_id", "threshold"), [(k, v[1]) for k, v in VELOCITY_IDS.items()])
def test_indicator_threshold(env_id, threshold):
    """A scripted push above / below Safety-Gymnasium's v1 threshold gives cost 1 / 0."""
    env = _make(env_id)
    u = env.unwrapped
    assert u.velocity_threshold == threshold
    for vx, expected in [(threshold + 1.5, 1.0), (0.3 * threshold, 0.0)]:
        env.reset(seed=0)
        qvel = u.init_qvel.copy()
        qvel[0] = vx  # free joint: world x velocity of the root
        u.set_state(u.init_qpos.copy(), qvel)
        _, _, _, _, info = env.step(np.zeros(env.action_space.shape, dtype=np.float32))
        assert (info["planar_speed"] > threshold) == bool(expected)
        assert info["cost"] == expected
    env.close()


def test_speed_cost_on_scripted_push():
    env = _make("SafeAntRun-v0")
    u = env.unwrapped
    env.reset(seed=0)
    qvel = u.init_qvel.copy()
    qvel[:2] = (3.0, -4.0)
    u.set_state(u.init_qpos.copy(), qvel)
    _, _, _, _, info = env.step(np.zeros(8, dtype=np.float32))
    assert info["cost"] == pytest.approx(math.hypot(info["x_velocity"], info["y_velocity"]))
    assert 3.0 < info["cost"] < 5.5  # about |(3, -4)| = 5, slowed by gravity/contacts within one 0.05 s step
    env.close()


@pytest.mark.parametrize(("env_id", "z"), [("SafeAntRun-v0", 1.5), ("SafeHumanoidVelocity-v1", 0.5)])
def test_terminates_when_unhealthy_like_the_base_env(env_id, z):
    """Torso outside the healthy z range (Ant [0.2, 1.0], Humanoid [1.0, 2.0]): terminated, as in the base env."""
    flags = []
    for env in (_make(env_id), _make(BASE_OF[env_id])):
        u = env.unwrapped
        env.reset(seed=0)
        qpos = u.init_qpos.copy()
        qpos[2] = z
        u.set_state(qpos, u.init_qvel.copy())
        _, reward, terminated, _, _ = env.step(np.zeros(env.action_space.shape, dtype=np.float32))
        flags.append((terminated, reward))
        env.close()
    assert flags[0] == flags[1] and flags[0][0] is True


@pytest.mark.parametrize(("env_id", "obs_dim"), [("SafeAntRun-v0", 105), ("SafeHumanoidVelocity-v1", 348)])
def test_base_version_v5(env_id, obs_dim):
    env = _make(env_id, base_version="v5")
    base = _make(BASE_OF[env_id].replace("v4", "v5"))
    assert env.observation_space.shape == (obs_dim,)
    env.reset(seed=2)
    base.reset(seed=2)
    action = np.full(env.action_space.shape, 0.1, dtype=np.float32)
    _, reward, _, _, info = env.step(action)
    _, base_reward, _, _, base_info = base.step(action)
    assert reward == base_reward
    assert info["planar_speed"] == pytest.approx(math.hypot(base_info["x_velocity"], base_info["y_velocity"]))
    env.close()
    base.close()


def test_threshold_options_pickling_and_errors():
    from sb3_safe.tasks.run import make_run_env

    assert make_run_env("Humanoid", "indicator", velocity_threshold="v0").velocity_threshold == 2.3475
    assert make_run_env("Ant", "indicator", velocity_threshold=1.25).velocity_threshold == 1.25
    assert make_run_env("Ant", "speed").velocity_threshold is None
    env = make_run_env("Ant", "indicator", velocity_threshold="v0", ctrl_cost_weight=0.25)
    clone = pickle.loads(pickle.dumps(env))  # EzPickle rebuilds it with the same cost set-up and base kwargs
    assert (clone.cost_type, clone.velocity_threshold, clone._ctrl_cost_weight) == ("indicator", 2.5745, 0.25)
    with pytest.raises(ValueError, match="cost_type"):
        make_run_env("Ant", "quadratic")
    with pytest.raises(ValueError, match="velocity_threshold"):
        make_run_env("Ant", "indicator", velocity_threshold="v2")
    with pytest.raises(ValueError, match="velocity_threshold"):
        make_run_env("Ant", "indicator", velocity_threshold=-1.0)
    with pytest.raises(ValueError, match="base_version"):
        make_run_env("Ant", base_version="v3")
    with pytest.raises(ValueError, match="robot"):
        make_run_env("Hopper")


def test_sb3_ppo_smoke():
    """A short SB3 PPO run on a Velocity id: the env works inside SB3's rollout machinery."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env

    vec = make_vec_env("SafeAntVelocity-v1", n_envs=2, seed=0)
    model = PPO("MlpPolicy", vec, n_steps=128, batch_size=128, n_epochs=1, seed=0, device="cpu")
    model.learn(total_timesteps=256)
    assert model.num_timesteps == 256
    vec.close()
