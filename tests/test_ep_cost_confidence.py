"""``ep_cost_confidence``: J_c as an upper confidence bound on the mean episode cost (docs/algorithms/common.rst,
"The episode-cost estimate J_c"), for every on-policy algorithm, one constraint or several."""

import numpy as np
import pytest
from stable_baselines3.common.vec_env import DummyVecEnv

from tests.algos import ALGO_IDS, ALGOS, tiny
from tests.test_cost_gae import ScriptedCostEnv

FIRST = [(1, False, False), (2, True, False), (0, False, False), (3, True, False)]  # episodes of cost 3 and 3
SECOND = [(3, False, False), (1, True, False)]  # episodes of cost 4, twice in 4 steps
COSTS = [3.0, 3.0, 4.0, 4.0]


def _collected(algo, **kwargs):
    env = DummyVecEnv([lambda: ScriptedCostEnv(FIRST), lambda: ScriptedCostEnv(SECOND)])
    model = algo("MlpPolicy", env, **tiny(algo, n_steps=4, batch_size=8, ep_cost_source="last_rollout", seed=0, **kwargs))
    _, callback = model._setup_learn(8, None)
    callback.on_training_start(locals(), globals())
    assert model.collect_rollouts(model.env, callback, model.rollout_buffer, 4)
    assert sorted(model._rollout_ep_costs) == COSTS
    return model


@pytest.mark.parametrize("algo", ALGOS, ids=ALGO_IDS)
def test_the_bound_is_the_mean_plus_z_standard_errors_and_the_penalty_rule_uses_it(algo):
    """By hand: costs 3, 3, 4, 4 → mean 3.5, sample std √(1/3), SE √(1/3)/2; z = 2 → 3.5 + √(1/3)."""
    plain = _collected(algo)
    assert plain.ep_cost_confidence == 0.0
    assert plain.episode_cost_estimate() == pytest.approx(3.5)
    bounded = _collected(algo, ep_cost_confidence=2.0)
    expected = 3.5 + np.sqrt(1 / 3)
    assert bounded.episode_cost_estimate() == pytest.approx(expected)
    jc, fresh = bounded._current_jc()  # what the penalty rule of every algorithm is fed
    assert fresh and jc == pytest.approx(expected)
    bounded.train()  # the update logs the bound it used and the plain mean beside it
    logged = bounded.logger.name_to_value
    assert logged["train/ep_cost_estimate"] == pytest.approx(expected)
    assert logged["train/ep_cost_source_mean"] == pytest.approx(3.5)
    plain.train()
    assert "train/ep_cost_source_mean" not in plain.logger.name_to_value


def test_one_episode_has_no_spread_and_the_window_source_is_bounded_too():
    from sb3_safe import PPOLag

    model = _collected(PPOLag, ep_cost_confidence=3.0)
    model._rollout_ep_costs = [7.0]
    assert model.episode_cost_estimate() == pytest.approx(7.0)  # no standard error from one episode
    model.ep_cost_source = "window"
    model.ep_cost_buffer.clear()
    model.ep_cost_buffer.extend([0.0, 10.0, 20.0])
    assert model.episode_cost_estimate() == pytest.approx(10.0 + 3.0 * 10.0 / np.sqrt(3))


def test_several_constraints_are_bounded_each():
    from sb3_safe import PPOLag
    from tests.test_several_constraints import two_costs_env

    model = PPOLag("MlpPolicy", two_costs_env(n_envs=1), cost_limit=[25.0, 10.0], ep_cost_confidence=1.0,
                   ep_cost_source="last_rollout")  # fmt: skip
    assert model.n_costs == 2
    model._rollout_ep_costs = [np.array([1.0, 10.0]), np.array([3.0, 10.0])]
    # column 1: mean 2, std sqrt(2), SE 1; column 2: no spread
    assert model.episode_cost_estimate() == pytest.approx([3.0, 10.0])
    model = PPOLag("MlpPolicy", two_costs_env(n_envs=2), cost_limit=[25.0, 10.0], ep_cost_confidence=1.0,
                   ep_cost_source="last_rollout", n_steps=256, batch_size=128, n_epochs=1, seed=0)  # fmt: skip
    model.learn(512)  # 100-step episodes: several finish in each rollout
    costs = np.asarray(model._rollout_ep_costs)
    logged = model.logger.name_to_value
    for index in (0, 1):
        mean = costs[:, index].mean()
        assert logged[f"train/ep_cost_source_mean_{index}"] == pytest.approx(mean)
        bound = mean + costs[:, index].std(ddof=1) / np.sqrt(len(costs))
        assert logged[f"train/ep_cost_estimate_{index}"] == pytest.approx(bound)


@pytest.mark.parametrize("bad", [-1.0, float("nan"), float("inf")])
def test_a_bad_confidence_is_refused_with_its_fix(bad):
    from sb3_safe import PPOLag

    with pytest.raises(ValueError, match="ep_cost_confidence must be a finite number >= 0"):
        PPOLag("MlpPolicy", DummyVecEnv([lambda: ScriptedCostEnv(FIRST)]), ep_cost_confidence=bad)


def test_the_bound_survives_save_and_load(tmp_path):
    from sb3_safe import PPOLag

    model = _collected(PPOLag, ep_cost_confidence=1.5)
    model.save(tmp_path / "m.zip")
    assert PPOLag.load(tmp_path / "m.zip").ep_cost_confidence == 1.5
