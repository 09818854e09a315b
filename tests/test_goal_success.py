"""The success rate of goal tasks: ``info["is_success"]`` at an episode's end (SB3's key) in the evaluation, the
per-run files, the benchmark tables (columns only where a run has it) and the Safe Maze envs."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pandas as pd
from gymnasium import spaces

from sb3_safe.benchmarking.markdown import config_table, runs_table_markdown
from sb3_safe.benchmarking.report import TABLE_COLUMNS, benchmark_table, run_statistics, runs_table
from sb3_safe.common.evaluation import evaluate_safe_policy


class _GoalEveryOther(gym.Env):
    """Episodes of 3 steps; every other episode ends in success; cost 1 per step."""

    observation_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
    action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)

    def __init__(self):
        self.episode, self.t = -1, 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.episode, self.t = self.episode + 1, 0
        return np.zeros(1, np.float32), {}

    def step(self, action):
        self.t += 1
        done = self.t == 3
        return np.zeros(1, np.float32), 1.0, done, False, {"cost": 1.0, "is_success": done and self.episode % 2 == 0}


class _Zero:
    def predict(self, obs, state=None, episode_start=None, deterministic=False):
        return np.zeros((len(obs), 1), np.float32), None


def test_evaluation_counts_successes_at_the_episode_end():
    result = evaluate_safe_policy(_Zero(), _GoalEveryOther(), n_eval_episodes=4)
    assert result.successes == [1.0, 0.0, 1.0, 0.0] and result.success_rate == 0.5
    assert result.costs == [3.0] * 4
    no_goal = evaluate_safe_policy(_Zero(), gym.make("SafeToySpeed-v0"), n_eval_episodes=2)
    assert no_goal.successes == [] and np.isnan(no_goal.success_rate)


def _run(label, seed, success):
    result = {"env": "E", "label": label, "algo": "ppo_lag", "seed": seed, "status": "done", "cost_limit": 10.0,
              "n_timesteps": 100, "eval_episodes": 2}  # fmt: skip
    modes = [(mode, i) for mode in ("stochastic", "deterministic") for i in (0, 1)]
    rows = [{"mode": mode, "episode": i, "return": 1.0 + seed, "cost": 2.0, "length": 3} for mode, i in modes]
    if success is not None:
        for row, value in zip(rows, success * 2, strict=True):
            row["success"] = value
    return {**result, **run_statistics(result, pd.DataFrame(rows))}


def test_tables_have_success_columns_only_for_goal_runs():
    goal = [_run("A", 0, [1.0, 0.0]), _run("A", 1, [1.0, 1.0])]
    assert goal[0]["success_stochastic"] == 0.5 and goal[1]["success_deterministic"] == 1.0
    table = benchmark_table(goal)
    assert table.loc[0, "success_stochastic_mean"] == 0.75 and table.loc[0, "success_stochastic_std"] > 0
    header = config_table(table, None)[0]
    assert "| cost (stochastic eval) | success (stochastic eval) | verdict |" in header
    assert "| 0.50 |" in "\n".join(runs_table_markdown(runs_table(goal)))
    plain = [_run("A", 0, None), _run("A", 1, None)]
    assert list(benchmark_table(plain).columns) == TABLE_COLUMNS
    assert "success" not in config_table(benchmark_table(plain), None)[0]
    assert "success_stochastic" not in runs_table(plain).columns


def test_safe_maze_reports_success_under_sb3s_key():
    env = gym.make("SafePointMaze_UMaze-v0")
    env.reset(seed=0)
    for _ in range(3):
        *_, info = env.step(env.action_space.sample())
        assert info["is_success"] == info["success"]
