"""SafeEvalCallback (feasible best-model selection, costs in evaluations.npz, eval/* keys) and CostLimitScheduleCallback."""

import numpy as np
import pandas as pd
import pytest
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.logger import configure

from sb3_safe import PPOLag
from sb3_safe.callbacks import CostLimitScheduleCallback, SafeEvalCallback, parse_cost_limit_schedule

TINY = dict(n_steps=64, batch_size=64, n_epochs=1, policy_kwargs=dict(net_arch=[16]))


def _model(**kwargs):
    model = PPOLag("MlpPolicy", make_vec_env("SafeToySpeed-v0", n_envs=2, seed=0), seed=0, **{**TINY, **kwargs})
    model.set_logger(configure(None, []))
    return model


class _Counter(BaseCallback):
    def __init__(self):
        super().__init__()
        self.calls = 0

    def _on_step(self) -> bool:
        self.calls += 1
        return True


class _ScriptedEval(SafeEvalCallback):
    """SafeEvalCallback whose evaluations return a fixed script of (mean reward, mean cost)."""

    def __init__(self, script, **kwargs):
        super().__init__(make_vec_env("SafeToySpeed-v0", n_envs=1), eval_freq=1, verbose=0, **kwargs)
        self.script = list(script)

    def _evaluate(self, deterministic=False):
        reward, cost = self.script.pop(0)
        return [reward, reward], [100, 100], [cost, cost]


def _run_script(script, tmp_path, **kwargs):
    model = _model()
    new_best = _Counter()
    callback = _ScriptedEval(script, callback_on_new_best=new_best, best_model_save_path=str(tmp_path), **kwargs)
    callback.init_callback(model)
    bests = []
    for _ in range(len(callback.script)):
        before = new_best.calls
        callback.on_step()
        bests.append(new_best.calls > before)
    return callback, bests


SCRIPT = [(10.0, 50.0), (5.0, 30.0), (1.0, 10.0), (20.0, 40.0), (3.0, 5.0), (2.0, 1.0)]


def test_feasible_selection_prefers_feasible_then_reward(tmp_path):
    callback, bests = _run_script(SCRIPT, tmp_path, cost_limit=25.0)
    # infeasible: lowest cost wins (50 then 30); the first feasible beats any infeasible; then best feasible reward
    assert bests == [True, True, True, False, True, False]
    assert callback.best_mean_reward == 3.0 and callback.best_mean_cost == 5.0
    assert (tmp_path / "best_model.zip").is_file()
    assert callback.last_mean_cost == 1.0 and callback.last_feasible


def test_new_best_line_says_what_is_kept(tmp_path, capsys):
    """Issue 22.10: while nothing is feasible the line says the lowest-cost model is kept, not "new best"."""
    model = _model()
    callback = _ScriptedEval([(10.0, 50.0), (5.0, 30.0), (1.0, 10.0)], best_model_save_path=str(tmp_path), cost_limit=25.0)
    callback.verbose = 1
    callback.init_callback(model)
    lines = []
    for _ in range(3):
        callback.on_step()
        lines.append([line for line in capsys.readouterr().out.splitlines() if "model" in line][-1])
    assert lines[0].startswith("No feasible evaluation yet: keeping the lowest-cost model so far") and "cost 50.00" in lines[0]
    assert "keeping the lowest-cost model" in lines[1] and "New best" not in " ".join(lines[:2])
    assert lines[2].startswith("New best model (the highest reward within the limit; stochastic policy): reward 1.00")


def test_reward_selection_is_sb3s_rule(tmp_path):
    callback, bests = _run_script(SCRIPT, tmp_path, cost_limit=25.0, selection="reward")
    assert bests == [True, False, False, True, False, False]
    assert callback.best_mean_reward == 20.0


def test_lagrangian_selection(tmp_path):
    callback, bests = _run_script(SCRIPT, tmp_path, cost_limit=25.0, selection="lagrangian", lagrangian_coef=1.0)
    # scores: 10-25=-15, 5-5=0, 1, 20-15=5, 3, 2
    assert bests == [True, True, True, True, False, False]
    assert callback.best_mean_reward == 20.0


def test_cost_limit_read_from_model(tmp_path):
    model = _model(cost_limit=7.0)
    callback = SafeEvalCallback(make_vec_env("SafeToySpeed-v0", n_envs=1), eval_freq=1)
    callback.init_callback(model)
    assert callback.current_cost_limit() == 7.0
    model.cost_limit = 3.0
    assert callback.current_cost_limit() == 3.0


def test_bad_selection_is_rejected():
    with pytest.raises(ValueError, match="selection"):
        SafeEvalCallback(make_vec_env("SafeToySpeed-v0", n_envs=1), selection="best")


def test_real_evaluation_logs_costs_and_npz(tmp_path):
    model = _model()
    model.set_logger(configure(str(tmp_path), ["csv"]))
    eval_env = make_vec_env("SafeToySpeed-v0", n_envs=1, seed=5)
    callback = SafeEvalCallback(
        eval_env, n_eval_episodes=3, eval_freq=64, log_path=str(tmp_path), best_model_save_path=str(tmp_path), verbose=0
    )
    model.learn(256, callback=callback)
    data = np.load(tmp_path / "evaluations.npz")
    assert data["costs"].shape == data["results"].shape == (2, 3)  # 2 evaluations (steps 128 and 256) x 3 episodes
    assert data["cost_limit"] == pytest.approx(25.0)
    # the toy env's cost is an integer count of fast steps within a 100-step episode
    assert np.all((data["costs"] >= 0) & (data["costs"] <= 100)) and np.allclose(data["costs"], np.round(data["costs"]))
    assert callback.last_mean_cost == pytest.approx(float(np.mean(data["costs"][-1])))
    progress = pd.read_csv(tmp_path / "progress.csv")
    eval_rows = progress.dropna(subset=["eval/mean_cost"])
    assert len(eval_rows) == 2
    assert eval_rows["eval/mean_cost"].to_numpy() == pytest.approx(data["costs"].mean(axis=1))
    assert set(eval_rows["eval/feasible"]) <= {0.0, 1.0}
    assert eval_rows["eval/cost_violation_rate"].to_numpy() == pytest.approx((data["costs"] > 25).mean(axis=1))
    assert (tmp_path / "best_model.zip").is_file()


def _safe_mean_unsafe_samples(model):
    """The toy policy of issue 12.1: its mean action (speed ~0) never costs, its samples (std e) often do."""
    model.policy.log_std.data.fill_(1.0)
    model.policy.action_net.weight.data.zero_()
    model.policy.action_net.bias.data.zero_()
    return model


def test_feasibility_is_judged_on_the_stochastic_policy(tmp_path, capsys):
    """Issue 12.1: the deterministic policy has cost 0, the stochastic one ~43 > 25; the verdict is the latter's."""
    model = _safe_mean_unsafe_samples(_model())
    model.set_logger(configure(str(tmp_path), ["csv"]))
    callback = SafeEvalCallback(
        make_vec_env("SafeToySpeed-v0", n_envs=1, seed=5),
        n_eval_episodes=5,
        eval_freq=1,
        deterministic=True,  # SB3's EvalCallback default: here it only adds the deterministic figures beside
        log_path=str(tmp_path),
        cost_limit=25.0,
    )
    callback.init_callback(model)
    callback.on_step()
    assert callback.last_mean_cost_deterministic == 0.0
    assert callback.last_mean_cost > 30.0 and not callback.last_feasible
    output = capsys.readouterr().out
    assert "stochastic policy: " in output and "(limit 25: INFEASIBLE); deterministic policy: " in output
    progress = pd.read_csv(tmp_path / "progress.csv")
    assert progress["eval/feasible"].iloc[-1] == 0.0 and progress["eval/mean_cost_deterministic"].iloc[-1] == 0.0
    assert progress["eval/mean_cost"].iloc[-1] == pytest.approx(callback.last_mean_cost)
    data = np.load(tmp_path / "evaluations.npz")
    assert data["costs"].mean() > 30.0 and data["costs_deterministic"].max() == 0.0
    # by default only the stochastic policy is evaluated
    default = SafeEvalCallback(make_vec_env("SafeToySpeed-v0", n_envs=1, seed=5), n_eval_episodes=2, eval_freq=1, verbose=0)
    default.init_callback(model)
    default.on_step()
    assert default.last_mean_cost > 0.0 and np.isnan(default.last_mean_cost_deterministic)


def test_cost_limit_schedule_linear():
    model = _model(cost_limit=99.0)
    seen = []

    class _Record(BaseCallback):
        def _on_rollout_end(self) -> None:
            seen.append(self.model.cost_limit)

        def _on_step(self) -> bool:
            return True

    model.learn(512, callback=[CostLimitScheduleCallback("lin_50_10"), _Record()])
    # rollouts of 128 steps: after each, progress_remaining = 1 - t/512 -> limit = 10 + 40 * (1 - t/512)
    expected = [10 + 40 * (1 - t / 512) for t in (128, 256, 384, 512)]
    assert seen == pytest.approx(expected)
    assert model.cost_limit == pytest.approx(10.0)


def test_cost_limit_schedule_parsing():
    assert parse_cost_limit_schedule("lin_1e1_5")(0.5) == pytest.approx(7.5)
    assert parse_cost_limit_schedule(12)(0.3) == 12.0
    with pytest.raises(ValueError, match="lin_<start>_<end>"):
        parse_cost_limit_schedule("linear_50_25")
    with pytest.raises(ValueError, match="lin_<start>_<end>"):
        parse_cost_limit_schedule(True)


def test_cost_limit_schedule_needs_a_safe_algorithm():
    from stable_baselines3 import PPO

    model = PPO("MlpPolicy", make_vec_env("SafeToySpeed-v0", n_envs=1), n_steps=64, batch_size=64, n_epochs=1)
    with pytest.raises(TypeError, match="cost_limit"):
        model.learn(64, callback=CostLimitScheduleCallback("lin_50_25"))
