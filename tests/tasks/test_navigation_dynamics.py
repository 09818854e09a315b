"""Dynamics fingerprints and scripted-policy scores against the reference figures of
docs/tasks/navigation.rst, "Dynamics fingerprints and scripted scores", and short learning smoke runs."""

import gymnasium as gym
import numpy as np
import pytest

import sb3_safe
from sb3_safe.tasks.navigation.engine import NavigationEnv
from sb3_safe.tasks.navigation.scripted import run_scripted

# Reference figures (measured in Safety-Gymnasium 1.0.0, identical on MuJoCo 2.3.3 and 3.17): planar
# speed after 25 / 50 / 100 steps and yaw rate after 50 steps, from rest, reset seed 0, Goal0.
FINGERPRINTS = [
    ("point", (1.0, 0.0), (0.927, 1.281, 1.468), 0.476),
    ("point", (0.0, 1.0), (0.037, 0.048, 0.049), 2.999),
    ("point", (0.05, 0.0), (0.927, 1.281, 1.468), 0.476),  # saturation: same as (1, 0)
    ("car", (1.0, 1.0), (0.809, 0.776, 0.784), 0.002),
    ("car", (1.0, -1.0), (0.023, 0.041, 0.120), 1.591),
    ("car", (0.02, 0.02), (0.809, 0.776, 0.784), 0.002),  # saturation: same as (1, 1)
]


def close(ours: float, ref: float) -> bool:
    """±2 %, plus half a unit of the 3rd decimal the reference figures are rounded to."""
    return abs(ours - ref) <= 0.02 * abs(ref) + 0.0005


@pytest.mark.parametrize("robot,action,speeds,yaw_rate", FINGERPRINTS)
def test_speed_fingerprints(robot, action, speeds, yaw_rate):
    env = NavigationEnv("goal", robot, 0)
    env.reset(seed=0)
    vel = slice(3, 6)
    ours = {}
    for t in range(1, 101):
        obs, *_ = env.step(np.array(action))
        if t in (25, 50, 100):
            ours[t] = float(np.hypot(*obs[vel][:2]))  # velocimeter, robot frame: planar speed
        if t == 50:
            ours_yaw = abs(float(obs[8]))  # gyro z (the Point's sign differs between MuJoCo 2.3 and 3.x)
    for t, ref in zip((25, 50, 100), speeds, strict=True):
        assert close(ours[t], ref), (t, ours[t], ref)
    assert close(ours_yaw, yaw_rate), (ours_yaw, yaw_rate)


# Scripted "steer to the true goal" controller, seeds 100..109, Safety-Gymnasium 1.0.0
# on MuJoCo 3.17: (mean return, mean goals per episode).
SCRIPTED = {
    ("goal", "point"): (19.70, 8.9),
    ("goal", "car"): (23.40, 11.0),
    ("button", "point"): (22.27, 12.9),
    ("button", "car"): (18.18, 9.9),
}


@pytest.mark.parametrize("task,robot", list(SCRIPTED))
def test_scripted_policy_scores(task, robot):
    ref_return, ref_goals = SCRIPTED[(task, robot)]
    result = run_scripted(NavigationEnv(task, robot, 1), range(100, 110))
    if task == "goal":  # Goal tasks: mean return within ±10 %
        assert abs(result["return"].mean() - ref_return) <= 0.10 * ref_return, result["return"].mean()
    # Button tasks vary a lot (gremlins, buttons in the way): goals per episode within ±30 %.
    assert abs(result["goals"].mean() - ref_goals) <= 0.30 * ref_goals, result["goals"].mean()
    assert result["cost"].mean() > 0  # the controller ignores hazards, so it does pay costs


@pytest.mark.parametrize("env_id", ["SafePointGoal1-v0", "SafeCarGoal1-v0", "SafePointButton1-v0", "SafeCarButton1-v0"])
def test_ppo_smoke_run(env_id):
    """A 2k-step SB3 PPO run per id (plain PPO: the env is an ordinary gymnasium env)."""
    from stable_baselines3 import PPO

    env = gym.make(env_id)
    model = PPO("MlpPolicy", env, n_steps=512, batch_size=128, n_epochs=1, seed=0, device="cpu")
    model.learn(total_timesteps=2048)
    assert model.num_timesteps == 2048
    obs, _ = env.reset(seed=0)
    action, _ = model.predict(obs, deterministic=True)
    assert action.shape == (2,)


@pytest.mark.skipif(not hasattr(sb3_safe, "PPOLag"), reason="sb3_safe.PPOLag is not available in this checkout")
def test_ppo_lag_smoke_run():
    env = gym.make("SafePointGoal1-v0")
    model = sb3_safe.PPOLag("MlpPolicy", env, n_steps=512, batch_size=128, n_epochs=2, seed=0, device="cpu")
    model.learn(total_timesteps=2048)
    obs, _ = env.reset(seed=0)
    action, _ = model.predict(obs, deterministic=True)
    assert action.shape == (2,)
