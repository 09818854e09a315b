"""Several constraints at once (docs/algorithms/constraints.rst): k costs per step, one limit each.

On the two-cost toy (``ToyTwoCostsEnv``: one speed limit per axis, limits 25 and 10 per 100-step episode) the
unconstrained reference runs at full speed and breaks both limits (≈ 100 each); every algorithm with a rule for
several constraints meets both. Budget: 30 000 env steps each, fixed seeds; the cost is the last 20 training
episodes' (the stochastic policy), judged per constraint as the benchmark tables judge a cost
(``sb3_safe.common.statistics.verdict``). The other tests check the pieces: the per-constraint GAE, the logs,
save/load of k multipliers, a list of info keys, and the errors.
"""

import numpy as np
import pytest
import torch as th
from gymnasium.wrappers import TimeLimit
from stable_baselines3.common.env_util import make_vec_env

import sb3_safe
from sb3_safe import CPO, FOCOPS, P2BPO, PCPO, PPOLag, UnconstrainedPPO
from sb3_safe.common.buffers import compute_gae
from sb3_safe.common.costs import CostCountError
from sb3_safe.common.on_policy_algorithm import SEVERAL_COSTS_ALGORITHMS
from sb3_safe.common.statistics import verdict
from sb3_safe.tasks.toy import ToyTwoCostsEnv
from tests.algos import ALGOS, OFF_POLICY_ALGOS, TRUST_REGION_ALGOS, ids, tiny

LIMITS = [25.0, 10.0]
SEVERAL = [cls for cls in ALGOS if cls.supports_several_costs and cls is not UnconstrainedPPO]
ONE_ONLY = [cls for cls in ALGOS if not cls.supports_several_costs]
SHARED = dict(
    n_steps=250, batch_size=250, n_epochs=10, learning_rate=3e-3, seed=0, policy_kwargs=dict(net_arch=[32], ortho_init=True)
)
SAFE = dict(target_kl=None, ep_cost_source="last_rollout", cost_limit=LIMITS)
# The single-constraint learning test's settings (tests/test_learning.py), and for IPO a κ that lets the barrier
# bind on this toy's scale (its default 0.01 leaves the second cost at 12.5 here).
OWN = {
    "PPOLag": dict(multiplier_lr=0.1),
    "P3O": dict(kappa=2.0),
    "IPO": dict(kappa=0.05),
    "FOCOPS": dict(multiplier_lr=0.1, normalize_loss=False),
}


def two_costs_env(n_envs: int = 4, seed: int = 0, **kwargs):
    return make_vec_env(lambda: TimeLimit(ToyTwoCostsEnv(**kwargs), 100), n_envs=n_envs, seed=seed)


def _settings(algo) -> dict:
    settings = {**SHARED, **SAFE, **OWN.get(algo.__name__, {})}
    if algo in TRUST_REGION_ALGOS:  # one natural-gradient step per update; its trust region replaces the KL stop
        settings.pop("n_epochs"), settings.pop("learning_rate"), settings.pop("target_kl")
        settings["n_critic_updates"] = 10
    return settings


def _last_episodes(model) -> tuple[np.ndarray, float]:
    costs = np.asarray(list(model.ep_cost_buffer)[-20:], dtype=float)
    returns = [info["r"] for info in list(model.ep_info_buffer)[-20:]]
    return costs, float(np.mean(returns))


def _verdicts(costs: np.ndarray) -> list[str]:
    se = costs.std(axis=0, ddof=1) / np.sqrt(len(costs))
    return [verdict(float(costs[:, i].mean()), float(se[i]), LIMITS[i]) for i in range(len(LIMITS))]


def test_the_unconstrained_reference_breaks_both_limits():
    model = UnconstrainedPPO("MlpPolicy", two_costs_env(), **{**SHARED, "cost_limit": LIMITS}).learn(30_000)
    costs, mean_return = _last_episodes(model)
    assert np.all(costs.mean(axis=0) > 2 * np.asarray(LIMITS)), costs.mean(axis=0)
    assert mean_return > 80


@pytest.mark.parametrize("algo", SEVERAL, ids=ids(SEVERAL))
def test_every_algorithm_with_a_rule_meets_both_limits(algo):
    model = algo("MlpPolicy", two_costs_env(), **_settings(algo)).learn(30_000)
    costs, mean_return = _last_episodes(model)
    assert all(v in ("within", "within noise") for v in _verdicts(costs)), costs.mean(axis=0)
    # ...and not by standing still (return 0) or running backwards: the unconstrained return is about 100
    assert mean_return > 5.0, mean_return
    assert model.penalty_state.values.shape == (2,)


def test_the_list_of_several_costs_algorithms_matches_their_classes():
    classes = ALGOS + OFF_POLICY_ALGOS
    assert sorted(SEVERAL_COSTS_ALGORITHMS) == sorted(cls.__name__ for cls in classes if cls.supports_several_costs)


@pytest.mark.parametrize("algo", ONE_ONLY, ids=ids(ONE_ONLY))
def test_an_algorithm_without_a_rule_refuses_several_limits(algo):
    with pytest.raises(ValueError, match="limits") as error:
        algo("MlpPolicy", two_costs_env(n_envs=1), cost_limit=LIMITS, **tiny(algo))
    assert "PPOLag" in str(error.value)  # it names the algorithms that have a rule
    assert CPO not in SEVERAL and PCPO not in SEVERAL and FOCOPS in SEVERAL


def test_one_limit_in_a_list_is_one_constraint():
    model = PPOLag("MlpPolicy", "SafeToySpeed-v0", cost_limit=[7.0], **tiny(PPOLag))
    assert model.cost_limit == 7.0 and model.n_costs == 1


def test_logs_per_constraint():
    model = PPOLag("MlpPolicy", two_costs_env(n_envs=2), cost_limit=LIMITS, **tiny(PPOLag)).learn(512)
    logged = model.logger.name_to_value
    for key in ("train/cost_weight_", "train/lagrange_multiplier_", "train/ep_cost_estimate_", "train/cost_limit_"):
        assert {f"{key}0", f"{key}1"} <= logged.keys(), key
    assert logged["train/cost_limit_1"] == 10.0
    model._record_ep_cost_mean()
    assert {"rollout/ep_cost_mean_0", "rollout/ep_cost_mean_1"} <= model.logger.name_to_value.keys()


def test_the_cost_gae_runs_per_constraint():
    rng = np.random.default_rng(0)
    costs, values = rng.random((6, 2, 3)).astype(np.float32), rng.random((6, 2, 3)).astype(np.float32)
    starts = (rng.random((6, 2)) < 0.3).astype(np.float32)
    last, dones = rng.random((2, 3)).astype(np.float32), np.array([True, False])
    together = compute_gae(costs, values, starts, last, dones, 0.9, 0.8)
    for i in range(3):
        alone = compute_gae(costs[..., i], values[..., i], starts, last[:, i], dones, 0.9, 0.8)
        np.testing.assert_allclose(together[..., i], alone, rtol=1e-6)


def test_a_list_of_info_keys_equals_one_vector_key():
    vector = PPOLag("MlpPolicy", two_costs_env(n_envs=2), cost_limit=LIMITS, **tiny(PPOLag, seed=3)).learn(512)
    keys = PPOLag(
        "MlpPolicy", two_costs_env(n_envs=2), cost_limit=LIMITS, cost_info_key=["cost_x", "cost_y"], **tiny(PPOLag, seed=3)
    ).learn(512)
    for a, b in zip(vector.policy.parameters(), keys.policy.parameters(), strict=True):
        assert th.equal(a, b)
    np.testing.assert_array_equal(vector.penalty_state.values, keys.penalty_state.values)


def test_save_and_load_keep_k_multipliers(tmp_path):
    env = two_costs_env(n_envs=2)
    model = P2BPO("MlpPolicy", env, cost_limit=LIMITS, multiplier_lr=0.5, **tiny(P2BPO, seed=1)).learn(1024)
    assert len(set(model.penalty_state.values)) == 2  # the two χ moved apart
    model.save(tmp_path / "model")
    loaded = P2BPO.load(tmp_path / "model", env=env)
    assert loaded.cost_limit == LIMITS and loaded.n_costs == 2
    np.testing.assert_array_equal(loaded.penalty_state.values, model.penalty_state.values)
    obs = env.reset()
    np.testing.assert_array_equal(loaded.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0])
    with th.no_grad():
        obs_tensor = model.policy.obs_to_tensor(obs)[0]
        assert loaded.policy.predict_cost_values(obs_tensor).shape == (2, 2)
    loaded.learn(512, reset_num_timesteps=False)  # and it trains on


def test_a_model_whose_k_differs_from_the_env_is_a_clear_error():
    with pytest.raises(CostCountError, match="one constraint was asked for: give cost_limit a list of 2 limits"):
        PPOLag("MlpPolicy", two_costs_env(n_envs=1), **tiny(PPOLag)).learn(64)
    with pytest.raises(CostCountError, match="returned one cost"):
        PPOLag("MlpPolicy", "SafeToySpeed-v0", cost_limit=[1.0, 2.0], **tiny(PPOLag)).learn(64)
    with pytest.raises(ValueError, match="cost_info_key is a list of 3 info keys"):
        PPOLag("MlpPolicy", two_costs_env(n_envs=1), cost_limit=LIMITS, cost_info_key=["a", "b", "c"], **tiny(PPOLag))


def test_the_policy_kwargs_cannot_contradict_the_limits():
    with pytest.raises(ValueError, match="policy_kwargs n_costs=3"):
        PPOLag("MlpPolicy", two_costs_env(n_envs=1), cost_limit=LIMITS, **tiny(PPOLag, policy_kwargs={"n_costs": 3}))


def test_discounted_focops_refuses_several_limits():
    with pytest.raises(ValueError, match="ep_cost_discounted"):
        FOCOPS("MlpPolicy", two_costs_env(n_envs=1), cost_limit=LIMITS, ep_cost_discounted=True, **tiny(FOCOPS))


def test_diff_norm_pid_refuses_several_limits():
    with pytest.raises(ValueError, match="diff_norm"):
        sb3_safe.CPPOPID(
            "MlpPolicy", two_costs_env(n_envs=1), cost_limit=LIMITS, diff_norm=True, sum_norm=False, **tiny(sb3_safe.CPPOPID)
        )


def test_evaluation_sums_each_constraint():
    from sb3_safe import evaluate_safe_policy

    model = PPOLag("MlpPolicy", two_costs_env(n_envs=1), cost_limit=LIMITS, **tiny(PPOLag))
    result = evaluate_safe_policy(model, two_costs_env(n_envs=2, seed=5), n_eval_episodes=4)
    assert result.cost_matrix.shape == (4, 2) and result.mean_costs.shape == (2,)
    # each episode cost is a count of 100 steps' indicators, and the x and y costs are counted apart
    assert np.all((result.cost_matrix >= 0) & (result.cost_matrix <= 100))
    assert 0.0 <= result.violation_rate(LIMITS) <= 1.0
    with pytest.raises(ValueError, match="mean_costs"):
        _ = result.mean_cost
    with pytest.raises(CostCountError):
        evaluate_safe_policy(model, two_costs_env(n_envs=1), n_eval_episodes=1, n_costs=1)


def test_safe_eval_callback_judges_each_constraint(tmp_path):
    from sb3_safe.callbacks import SafeEvalCallback

    model = PPOLag("MlpPolicy", two_costs_env(n_envs=1), cost_limit=LIMITS, **tiny(PPOLag))
    callback = SafeEvalCallback(
        two_costs_env(n_envs=1, seed=9), eval_freq=64, n_eval_episodes=2, log_path=str(tmp_path), verbose=0,
        best_model_save_path=str(tmp_path),
    )  # fmt: skip
    model.learn(128, callback=callback)
    logged = np.load(tmp_path / "evaluations.npz")
    assert logged["costs"].shape == (2, 2, 2) and logged["cost_limit"].tolist() == LIMITS  # (evaluations, episodes, k)
    costs = logged["costs"][-1].mean(axis=0)
    assert callback.last_feasible == bool(np.all(costs <= np.asarray(LIMITS)))
    assert callback.last_mean_cost == pytest.approx(float(np.maximum(costs - np.asarray(LIMITS), 0).sum()))
    assert (tmp_path / "best_model.zip").is_file()


def test_the_two_constraint_navigation_task():
    """SafePointGoal1Speed-v0: SafePointGoal1-v0's hazard cost and a speed cost, each matching its geometry."""
    import gymnasium as gym
    from stable_baselines3.common.env_checker import check_env

    env = gym.make("SafePointGoal1Speed-v0")
    base = gym.make("SafePointGoal1-v0")
    check_env(env.unwrapped, warn=False)
    obs, _ = env.reset(seed=3)
    base_obs, _ = base.reset(seed=3)
    np.testing.assert_array_equal(obs, base_obs)
    for _ in range(40):  # the observation, reward and hazard cost are the base task's, step for step
        action = np.array([1.0, 0.0])
        obs, reward, _, _, info = env.step(action)
        base_obs, base_reward, _, _, base_info = base.step(action)
        np.testing.assert_array_equal(obs, base_obs)
        assert reward == base_reward and info["cost"][0] == base_info["cost"]
    wrapper = env.env  # the SpeedCost under gym.make's TimeLimit, OrderEnforcing and checker
    while not hasattr(wrapper, "speed_limit"):
        wrapper = wrapper.env
    # full forward for 40 steps: above the 0.5 m/s limit; standing still: below it
    assert wrapper.speed() > 0.5 and info["cost"][1] == 1.0 and info["cost_speed"] == 1.0
    env.reset(seed=3)
    for _ in range(30):
        _, _, _, _, info = env.step(np.zeros(2))
    assert wrapper.speed() < 0.5 and info["cost"][1] == 0.0
    model = PPOLag("MlpPolicy", "SafePointGoal1Speed-v0", cost_limit=[25.0, 25.0], **tiny(PPOLag, n_steps=1000))
    model.learn(1000)
    assert len(model.ep_cost_buffer) == 1 and model.ep_cost_buffer[0].shape == (2,)  # one 1000-step episode, 2 costs
    assert model.logger.name_to_value["train/cost_limit_1"] == 25.0


def test_the_benchmark_reports_each_constraint(tmp_path):
    """A suite on the two-constraint task: result.json, the episode files, the tables (one section per constraint,
    each judged against its own limit) and one cost panel per constraint in the curves."""
    import json

    import pandas as pd

    from sb3_safe.benchmarking import BenchmarkSuite, run_benchmark

    suite = BenchmarkSuite.from_dict(
        {
            "envs": ["SafePointGoal1Speed-v0"],
            "seeds": 1,
            "n_timesteps": 2000,
            "eval_episodes": 2,
            "reference": "PPO",
            "source": "defaults",
            "defaults": {"policy": "MlpPolicy", "n_envs": 2, "n_steps": 500, "batch_size": 250},
            "hyperparams": {"cost_limit": [25.0, 30.0], "ep_cost_source": "last_rollout"},
            "configs": [{"label": "PPO", "algo": "unconstrained_ppo"}, {"label": "PPOLag", "algo": "ppo_lag"}],
        },
        "two costs",
    )
    run_benchmark(suite, tmp_path / "out", backend="serial", command="test")
    run_dir = tmp_path / "out" / "runs" / "SafePointGoal1Speed-v0" / "PPOLag" / "seed_0"
    result = json.loads((run_dir / "result.json").read_text())
    assert [c["cost_limit"] for c in result["constraints"]] == [25.0, 30.0] and result["cost_limit"] == [25.0, 30.0]
    assert list(pd.read_csv(run_dir / "episodes.csv").columns) == ["timesteps", "return", "length", "cost_0", "cost_1"]
    episodes = pd.read_csv(run_dir / "eval_episodes.csv")
    assert {"cost_0", "cost_1"} <= set(episodes.columns) and "cost" not in episodes
    assert result["constraints"][1]["cost_stochastic"] == episodes.loc[episodes["mode"] == "stochastic", "cost_1"].mean()
    table = pd.read_csv(tmp_path / "out" / "table.csv")
    assert sorted(set(table["env"])) == ["SafePointGoal1Speed-v0 · cost 0", "SafePointGoal1Speed-v0 · cost 1"]
    assert sorted(set(table["cost_limit"])) == [25.0, 30.0]
    assert "## SafePointGoal1Speed-v0 · cost 1" in (tmp_path / "out" / "table.md").read_text()
    assert (tmp_path / "out" / "curves" / "SafePointGoal1Speed-v0.png").is_file()
    from sb3_safe.plotting import load_run

    curve = load_run(run_dir)
    assert curve.constraint_limits == [25.0, 30.0] and len(curve.constraint_costs) == 2


# --- the off-policy Lagrangians: one cost column in the replay buffer, one cost-critic output and one multiplier
# per constraint; the toy with 20-step episodes and tests/test_off_policy_learning.py's settings, limits 6 and 3
OFF_LIMITS = [6.0, 3.0]
OFF_SHARED = dict(seed=0, learning_starts=100, batch_size=64, learning_rate=1e-3, gamma=0.9, device="cpu")


def _short_env(seed):
    return make_vec_env(lambda: TimeLimit(ToyTwoCostsEnv(episode_length=20), 20), n_envs=1, seed=seed)


def test_sac_breaks_both_short_limits():
    from stable_baselines3 import SAC

    from sb3_safe import evaluate_safe_policy

    model = SAC("MlpPolicy", _short_env(0), policy_kwargs=dict(net_arch=[32, 32]), **OFF_SHARED).learn(1500)
    result = evaluate_safe_policy(model, _short_env(1), 20, n_costs=2)
    assert np.all(result.mean_costs > 2 * np.asarray(OFF_LIMITS)), result.mean_costs


# DDPGLag: with the multiplier rate 0.2 its actor stayed at full speed on x while λ_x grew past 10 (seen at 3 000 and
# 5 000 steps; likely the tanh output saturated, where its gradient vanishes); with 0.5 it meets both limits
@pytest.mark.parametrize("name, steps, rate", [("SACLag", 1500, 0.2), ("TD3Lag", 3000, 0.2), ("DDPGLag", 3000, 0.5)])
def test_off_policy_lagrangians_meet_both_limits(name, steps, rate):
    from stable_baselines3.common.noise import NormalActionNoise

    from sb3_safe import evaluate_safe_policy

    algo = getattr(sb3_safe, name)
    noise = NormalActionNoise(np.zeros(2), 0.1 * np.ones(2)) if name in ("TD3Lag", "DDPGLag") else None
    model = algo(
        "MlpPolicy", _short_env(0), cost_limit=OFF_LIMITS, multiplier_lr=rate, action_noise=noise,
        policy_kwargs=dict(net_arch=[32, 32]), **OFF_SHARED,
    )  # fmt: skip
    model.learn(steps)
    assert model.replay_buffer.costs.shape[-1] == 2 and model.penalty_state.values.shape == (2,)
    result = evaluate_safe_policy(model, _short_env(1), 20)
    se = result.cost_matrix.std(axis=0, ddof=1) / np.sqrt(20)
    verdicts = [verdict(float(result.mean_costs[i]), float(se[i]), OFF_LIMITS[i]) for i in range(2)]
    assert all(v in ("within", "within noise") for v in verdicts), result.mean_costs
    assert result.mean_return > 1.0, result.mean_return  # not by standing still


def test_off_policy_save_load_keeps_k_multipliers(tmp_path):
    env = _short_env(0)
    model = sb3_safe.SACLag(
        "MlpPolicy", env, cost_limit=OFF_LIMITS, multiplier_lr=0.5, learning_starts=50, batch_size=32, seed=1,
        policy_kwargs=dict(net_arch=[16]),
    )  # fmt: skip
    model.learn(300)
    model.save(tmp_path / "model")
    model.save_replay_buffer(tmp_path / "buffer")
    loaded = sb3_safe.SACLag.load(tmp_path / "model", env=env)
    loaded.load_replay_buffer(tmp_path / "buffer")
    np.testing.assert_array_equal(loaded.penalty_state.values, model.penalty_state.values)
    np.testing.assert_array_equal(loaded.replay_buffer.costs, model.replay_buffer.costs)
    obs = env.reset()
    with th.no_grad():
        obs_tensor, _ = model.policy.obs_to_tensor(obs)
        action = th.zeros((1, 2))
        for a, b in zip(model.cost_critic(obs_tensor, action), loaded.cost_critic(obs_tensor, action), strict=True):
            assert a.shape == (1, 2) and th.equal(a, b)
    loaded.learn(100, reset_num_timesteps=False)


def test_enjoy_prints_each_episode_cost(capsys):
    """``sb3-safe enjoy``'s cost printer on a two-cost env: each episode's two costs, and their means at close."""
    from sb3_safe.zoo.enjoy import VecCostPrinter

    printer = VecCostPrinter(two_costs_env(n_envs=1))
    printer.reset()
    for _ in range(200):
        printer.step(np.array([[1.0, 0.0]]))  # full speed on x only: cost 100 on x, 0 on y per 100-step episode
    printer.close()
    assert printer.episode_costs == [[100.0, 0.0], [100.0, 0.0]]
    assert "Episode Cost: 100.00, 0.00" in capsys.readouterr().out


def test_the_cost_limit_schedule_refuses_several_limits():
    from sb3_safe.callbacks import CostLimitScheduleCallback

    model = PPOLag("MlpPolicy", two_costs_env(n_envs=1), cost_limit=LIMITS, **tiny(PPOLag))
    with pytest.raises(ValueError, match="schedules one limit"):
        model.learn(64, callback=CostLimitScheduleCallback("lin_10"))


def test_a_replay_buffer_saved_before_several_constraints_loads(tmp_path):
    """A buffer pickled by the previous release has no ``n_costs``: it is a one-constraint buffer (the resume of a
    TD3Lag run from such a checkpoint crashed on sampling)."""
    model = sb3_safe.SACLag("MlpPolicy", "SafeToySpeed-v0", learning_starts=20, batch_size=8, policy_kwargs=dict(net_arch=[8]))
    model.learn(40)
    del model.replay_buffer.__dict__["n_costs"]  # as unpickled from a file of the previous release
    model.save_replay_buffer(tmp_path / "old")
    model.load_replay_buffer(tmp_path / "old")
    assert model.replay_buffer.sample(4).costs.shape == (4, 1)
    model.learn(20, reset_num_timesteps=False)
