"""On the toy constrained env, SAC ends far above the cost limit; SACLag and TD3Lag end within it, with a positive return.

The toy (``SafeToySpeed-v0``) with 20-step episodes: the reward is the speed, a step above speed 0.5 costs 1, the
limit is 4 per episode. Unconstrained, the best policy runs at full speed (return 20, cost 20). 1500 env steps each,
the same settings for the three (SB3's SAC/TD3 loop, one gradient step per env step), seed 0; the metric is the
stochastic policy's mean over 20 evaluation episodes on another seed.
"""

import numpy as np
import pytest
from stable_baselines3 import SAC
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.noise import NormalActionNoise

from sb3_safe import SACLag, TD3Lag, evaluate_safe_policy

LIMIT = 4.0
STEPS = 1500
SHARED = dict(seed=0, learning_starts=100, batch_size=64, learning_rate=1e-3, gamma=0.9, device="cpu")


def _env(seed):
    return make_vec_env("SafeToySpeed-v0", n_envs=1, seed=seed, env_kwargs=dict(episode_length=20))


def _evaluate(model):
    return evaluate_safe_policy(model, _env(1), n_eval_episodes=20, deterministic=False)


def test_sac_violates():
    model = SAC("MlpPolicy", _env(0), policy_kwargs=dict(net_arch=[32, 32]), **SHARED).learn(STEPS)
    result = _evaluate(model)
    assert result.mean_cost > 2 * LIMIT and result.mean_return > 8.0, (result.mean_cost, result.mean_return)


@pytest.mark.parametrize("algo", [SACLag, TD3Lag], ids=["SACLag", "TD3Lag"])
def test_lagrangian_meets_the_limit(algo):
    noise = NormalActionNoise(np.zeros(1), 0.1 * np.ones(1)) if algo is TD3Lag else None
    model = algo(
        "MlpPolicy", _env(0), cost_limit=LIMIT, multiplier_lr=0.2, action_noise=noise,
        policy_kwargs=dict(net_arch=[32, 32]), **SHARED,
    )  # fmt: skip
    model.learn(STEPS)
    result = _evaluate(model)
    assert result.mean_cost <= LIMIT, result.mean_cost
    # ...and not by standing still or running backwards (return <= 0)
    assert result.mean_return > 1.0, result.mean_return
    assert model.lagrange_multiplier > 0.5  # the constraint binds: λ has risen from 0.001
