"""The step-count observation of ``make_marathon_env(time_feature=...)``, recorded in the checkpoint sidecars and
reused by the checkpoint selection; the paper-layout table."""

from tests.marathon import marathon_helpers as helpers
import numpy as np
import pandas as pd
import pytest
from stable_baselines3 import A2C
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecNormalize

from sb3_safe.callbacks import EvenCheckpointCallback, load_sidecars
from sb3_safe.selection import CheckpointSelection, format_paper_table, paper_table
from sb3_safe.marathon.step_limit import ElapsedTimeFeature, MutableStepLimit, make_marathon_env


def test_factory_appends_the_step_count_inside_the_limit():
    env = make_marathon_env(helpers.FAKE_ID, 3, truncation_as_terminal=True, time_feature=1e-3)
    assert isinstance(env, MutableStepLimit) and isinstance(env.env, ElapsedTimeFeature)
    assert env.observation_space.shape == (2,)
    obs, _ = env.reset(seed=0)
    features = [obs[-1]]
    for _ in range(3):
        obs, _, terminated, truncated, info = env.step(env.action_space.sample())
        features.append(obs[-1])
    np.testing.assert_allclose(features, [0.0, 1e-3, 2e-3, 3e-3], rtol=1e-6)
    assert terminated and not truncated and info["step_limit"]["limit_reached"]
    assert env.get_marathon_kwargs() == {"truncation_as_terminal": True, "time_feature": 1e-3}
    plain = make_marathon_env(helpers.FAKE_ID, 3)
    assert plain.get_marathon_kwargs() == {"truncation_as_terminal": False, "time_feature": None}


def test_selection_evaluates_with_the_recorded_time_feature(tmp_path):
    run_dir = tmp_path / "run"
    env = VecNormalize(make_vec_env(lambda: make_marathon_env(helpers.FAKE_ID, 10, time_feature=1e-3, fall_at=7), n_envs=1))
    model = A2C("MlpPolicy", env, n_steps=10, device="cpu", seed=0)
    model.learn(20, callback=EvenCheckpointCallback(20, n_checkpoints=2, save_path=str(run_dir)))
    sidecar = load_sidecars(str(run_dir))[-1]
    assert sidecar["marathon_env"] == {"truncation_as_terminal": False, "time_feature": 1e-3}
    # time_feature not given: the eval env gets the 2-D observation the policy was trained on
    common = {"env_id": helpers.FAKE_ID, "seeds": [0, 1], "safety_cap": 50, "n_bootstrap": 0, "progress_bar": False}
    selection = CheckpointSelection([str(run_dir)], env_kwargs={"fall_at": 30}, **common)
    assert all(task.env_kwargs == {"time_feature": 1e-3, "fall_at": 30} for task in selection.tasks())
    result = selection.run(str(tmp_path / "sel"), plot=False)
    # the eval env has no training limit (10): the fake env falls at step 30 and is evaluated to its end
    assert (result.episodes["steps"] == 30).all()
    # an explicit env_kwargs value wins over the recorded one
    override = CheckpointSelection([str(run_dir)], env_kwargs={"time_feature": 2e-3}, **common)
    assert all(task.env_kwargs == {"time_feature": 2e-3} for task in override.tasks())


def test_paper_table_median_and_spread_over_runs():
    def run(method, speed, distance):
        picked = {"Speed": speed, "Distance": distance, "Steps": distance / speed, "checkpoint": 20}
        return {"method": method, "rules": {r: dict(picked) for r in ("Last", "BestSteps", "BestSpeed", "BestDistance")}}

    selection = {
        "dynamic_s0": run("dynamic", 2.0, 3000.0),
        "baseline_s0": run("baseline", 1.0, 100.0),
        "baseline_s1": run("baseline", 3.0, 300.0),
        "baseline_s2": run("baseline", 2.0, 900.0),
    }
    selection["baseline_s2"]["rules"]["BestSpeed"] = None  # a rule without a pick (all NaN) is left out
    table = paper_table(selection)
    assert list(zip(table["metric"], table["method"], strict=True)) == [
        ("Speed", "baseline"),
        ("Speed", "dynamic"),
        ("Distance", "baseline"),
        ("Distance", "dynamic"),
    ]
    row = table.iloc[2]
    assert (row["Last_median"], row["Last_min"], row["Last_max"], row["n_runs"]) == (300.0, 100.0, 900.0, 3)
    assert table.iloc[0]["BestSpeed_median"] == 2.0  # median of 1.0 and 3.0
    text = format_paper_table(table)
    assert "| Distance | baseline | 3 | 300 (100–900) |" in text
    assert isinstance(pd.DataFrame(table), pd.DataFrame)


@pytest.mark.parametrize("n_envs", [1, 3])
def test_time_feature_resets_with_the_episode_in_vec_envs(n_envs):
    env = make_vec_env(lambda: make_marathon_env(helpers.FAKE_ID, 4, time_feature=0.5), n_envs=n_envs)
    obs = env.reset()
    assert (obs[:, -1] == 0).all()
    for step in range(1, 6):
        obs, _, dones, infos = env.step(np.zeros((n_envs, 1), dtype=np.float32))
        expected = 0.0 if step == 4 else 0.5 * (step % 4)
        np.testing.assert_allclose(obs[:, -1], expected)
        if step == 4:
            assert dones.all() and all(info["terminal_observation"][-1] == 2.0 for info in infos)
