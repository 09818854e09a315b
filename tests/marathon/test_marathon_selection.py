"""Metrics, selection rules, capped evaluation, seeding, and a fake-env smoke run."""

import json
import os
import time
from pathlib import Path

from tests.marathon import marathon_helpers as helpers
import numpy as np
import pandas as pd
import pytest
from stable_baselines3 import A2C, PPO
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecNormalize

from sb3_safe.callbacks import DynamicLimitCurriculum, EvenCheckpointCallback
from sb3_safe.cli import main
from sb3_safe.selection import (
    CheckpointSelection,
    aggregate_checkpoints,
    evaluate_model,
    make_eval_env,
    select_run,
    summarize,
)
from sb3_safe.marathon.step_limit import make_marathon_env


def untrained_model():
    env = make_vec_env(lambda: make_marathon_env(helpers.FAKE_ID, 10), n_envs=1)
    return A2C("MlpPolicy", env, device="cpu")


def test_episode_metrics_constant_velocity():
    rows = evaluate_model(untrained_model(), helpers.FAKE_ID, seeds=[0], env_kwargs={"v": 1.5, "fall_at": 40, "dt": 0.01})
    row = rows[0]
    assert row["steps"] == 40 and row["terminated"] is True and row["capped"] is False
    assert row["speed"] == pytest.approx(1.5)
    assert row["distance"] == pytest.approx(60.0)
    assert row["displacement_m"] == pytest.approx(60 * 0.01)
    assert row["return"] == pytest.approx(40.0) and row["cost"] == 0.0
    assert row["ctrl_energy"] >= 0.0


def test_negative_speed_is_kept():
    rows = evaluate_model(untrained_model(), helpers.FAKE_ID, seeds=[0], env_kwargs={"v": -2.0, "fall_at": 5})
    assert rows[0]["speed"] == pytest.approx(-2.0) and rows[0]["distance"] == pytest.approx(-10.0)


def test_unlimited_evaluation_stops_at_the_safety_cap():
    rows = evaluate_model(untrained_model(), helpers.FAKE_ID, seeds=[0, 1], eval_limit=None, safety_cap=25)
    assert [(r["steps"], r["capped"], r["terminated"]) for r in rows] == [(25, True, False)] * 2
    # an explicit eval limit is used instead of the cap
    rows = evaluate_model(untrained_model(), helpers.FAKE_ID, seeds=[0], eval_limit=7, safety_cap=25)
    assert rows[0]["steps"] == 7 and rows[0]["capped"]


def synthetic_episodes(table):
    """episodes.csv rows from {k: [(steps, speed), ...]} of one run."""
    rows = []
    for k, episodes in table.items():
        for seed, (steps, speed) in enumerate(episodes):
            rows.append(
                {
                    "run": "r",
                    "method": "m",
                    "checkpoint": k,
                    "alias_of": None,
                    "num_timesteps": 100 * k,
                    "seed": seed,
                    "steps": steps,
                    "speed": speed,
                    "distance": steps * speed,
                    "displacement_m": 0.0,
                    "return": float(steps),
                    "cost": 0.0,
                    "ctrl_energy": 0.0,
                    "terminated": True,
                    "capped": False,
                }
            )
    return pd.DataFrame(rows)


def test_selection_rules_and_ties_go_to_the_earliest():
    episodes = synthetic_episodes(
        {
            1: [(100, 1.0), (100, 1.0)],  # Steps 100, Speed 1, Distance 100
            2: [(400, 0.5), (400, 0.5)],  # Steps 400 (max)       Distance 200
            3: [(100, 3.0), (100, 3.0)],  # Speed 3 (max)         Distance 300
            4: [(300, 2.0), (300, 2.0)],  # Distance 600 (max)
            5: [(200, 3.0), (200, 3.0)],  # ties: Speed 3 with k=3, Distance 600 with k=4
            6: [(400, 0.1), (400, 0.1)],  # ties: Steps 400 with k=2; the last checkpoint
        }
    )
    selection = select_run(aggregate_checkpoints(episodes), n_expected=6)
    picks = {rule: p["checkpoint"] for rule, p in selection["rules"].items()}
    assert picks == {"Last": 6, "BestSteps": 2, "BestSpeed": 3, "BestDistance": 4}
    assert selection["complete"] and selection["missing"] == []
    best_distance = selection["rules"]["BestDistance"]
    assert (best_distance["Speed"], best_distance["Distance"], best_distance["Steps"]) == (2.0, 600.0, 300.0)
    assert best_distance["num_timesteps"] == 400


def test_product_of_means_differs_from_mean_of_products():
    episodes = synthetic_episodes(
        {
            1: [(100, 1.0), (300, 3.0)],  # product of means 200 * 2 = 400, mean of products (100 + 900) / 2 = 500
            2: [(200, 2.2), (200, 2.2)],  # 440 either way
        }
    )
    product = aggregate_checkpoints(episodes, "product_of_means")
    mean = aggregate_checkpoints(episodes, "mean_of_products")
    assert product.loc[0, "Distance"] == pytest.approx(400.0) and mean.loc[0, "Distance"] == pytest.approx(500.0)
    assert product.loc[0, "DistanceMean"] == pytest.approx(500.0)  # both are always reported
    assert select_run(product)["rules"]["BestDistance"]["checkpoint"] == 2
    assert select_run(mean)["rules"]["BestDistance"]["checkpoint"] == 1
    with pytest.raises(ValueError, match="distance_rule"):
        aggregate_checkpoints(episodes, "median")


def test_missing_checkpoints_select_among_present_and_flag_the_run():
    episodes = synthetic_episodes({1: [(10, 1.0)], 2: [(30, 1.0)], 3: [(20, 1.0)]})
    selection = select_run(aggregate_checkpoints(episodes), n_expected=5)
    assert selection["rules"]["Last"]["checkpoint"] == 3  # highest present index
    assert selection["missing"] == [4, 5] and selection["complete"] is False
    assert selection["rules"]["BestSteps"]["checkpoint"] == 2


def test_summary_over_runs():
    selection = {
        f"run{i}": {
            "method": "dyn",
            "rules": {
                r: {
                    "checkpoint": i + 1,
                    "Speed": float(i),
                    "Distance": 10.0 * i,
                    "Steps": 100.0,
                    "DistanceMean": 0.0,
                    "Return": 0.0,
                    "Cost": 0.0,
                }
                for r in ("Last", "BestSteps", "BestSpeed", "BestDistance")
            },
        }
        for i in range(4)
    }
    summary = summarize(selection, n_bootstrap=200)
    speed = summary[(summary["rule"] == "Last") & (summary["metric"] == "Speed")].iloc[0]
    assert speed["n_runs"] == 4 and speed["median"] == 1.5 and speed["mean"] == 1.5
    assert speed["std"] == pytest.approx(np.std([0, 1, 2, 3], ddof=1))
    assert 0.0 <= speed["ci_low"] <= 1.5 <= speed["ci_high"] <= 3.0


def train_fake_run(run_dir, total=200, n_checkpoints=4, seed=0):
    env = VecNormalize(make_vec_env(lambda: make_marathon_env(helpers.FAKE_ID, 5), n_envs=1, seed=seed))
    curriculum = DynamicLimitCurriculum([(2, 5), (1, 10)])
    checkpoints = EvenCheckpointCallback(total, n_checkpoints=n_checkpoints, save_path=str(run_dir))
    PPO("MlpPolicy", env, n_steps=10, batch_size=10, n_epochs=1, seed=seed, device="cpu").learn(
        total, callback=[curriculum, checkpoints]
    )
    return run_dir


def test_same_seed_same_start_observation_for_every_checkpoint(tmp_path):
    train_fake_run(tmp_path / "run")
    sidecars = sorted((tmp_path / "run").glob("*_vecnormalize.pkl"))
    assert len(sidecars) == 4

    def start_obs(vecnormalize_path, seed):
        env = make_eval_env(helpers.FAKE_ID, 10, str(vecnormalize_path))
        env.seed(seed)
        env.reset()
        return env.get_original_obs().copy(), env.normalize_obs(env.get_original_obs())

    raw_a, norm_a = start_obs(sidecars[0], 3)
    raw_b, norm_b = start_obs(sidecars[-1], 3)
    np.testing.assert_array_equal(raw_a, raw_b)  # the same start state for both checkpoints
    assert not np.allclose(norm_a, norm_b)  # ... seen through each checkpoint's own normaliser
    raw_c, _ = start_obs(sidecars[0], 4)
    assert not np.array_equal(raw_a, raw_c)


def test_smoke_curriculum_checkpoints_selection_under_60s(tmp_path):
    start = time.time()
    runs = [train_fake_run(tmp_path / f"run{i}", seed=i) for i in range(2)]
    selection = CheckpointSelection(
        [str(r) for r in runs],
        env_id=helpers.FAKE_ID_FOR_WORKERS,
        seeds=range(3),
        safety_cap=50,
        env_kwargs={"fall_at": 30},
        progress_bar=False,
    )
    result = selection.run(str(tmp_path / "out"))
    assert time.time() - start < 60
    for name in ("episodes.csv", "checkpoints.csv", "selection.json", "summary.csv", "plots/run0.png", "plots/run1.png"):
        assert os.path.getsize(tmp_path / "out" / name) > 0
    episodes = pd.read_csv(tmp_path / "out" / "episodes.csv")
    assert len(episodes) == 2 * 4 * 3 and set(episodes["steps"]) == {30} and set(episodes["method"]) == {"dynamic"}
    with open(tmp_path / "out" / "selection.json") as fh:
        saved = json.load(fh)
    assert saved["runs"] == json.loads(json.dumps(result.selection))
    assert saved["runs"]["run0"]["rules"]["Last"]["checkpoint"] == 4
    last = saved["runs"]["run0"]["rules"]["Last"]  # issue 22.9: the path of the chosen zip
    assert os.path.isfile(last["model_path"]) and os.path.dirname(last["model_path"]) == os.path.abspath(runs[0])
    # evaluating the same checkpoints again gives an identical table
    again = CheckpointSelection(
        [str(r) for r in runs],
        env_id=helpers.FAKE_ID_FOR_WORKERS,
        seeds=range(3),
        safety_cap=50,
        env_kwargs={"fall_at": 30},
        progress_bar=False,
    ).run(str(tmp_path / "out2"))
    pd.testing.assert_frame_equal(again.episodes, result.episodes)
    with open(tmp_path / "out" / "episodes.csv") as a, open(tmp_path / "out2" / "episodes.csv") as b:
        assert a.read() == b.read()


def test_aliases_are_expanded_in_the_tables(tmp_path):
    env = make_vec_env(lambda: make_marathon_env(helpers.FAKE_ID, 5), n_envs=1)
    with pytest.warns(UserWarning, match="aliases"):
        A2C("MlpPolicy", env, n_steps=10, device="cpu").learn(
            20, callback=EvenCheckpointCallback(20, n_checkpoints=4, save_path=str(tmp_path / "run"))
        )
    selection = CheckpointSelection(
        [str(tmp_path / "run")], env_id=helpers.FAKE_ID, seeds=[0], safety_cap=20, progress_bar=False
    )
    result = selection.select(selection.evaluate())
    assert list(result.checkpoints["checkpoint"]) == [1, 2, 3, 4]
    assert list(result.checkpoints["alias_of"].astype("Int64").fillna(0)) == [2, 0, 4, 0]
    # issue 22.9: every pick names a checkpoint that exists as a file, with its path (ties would pick the alias k1)
    for pick in result.selection["run"]["rules"].values():
        assert pick["checkpoint"] in (2, 4) and pick["aliases"] == [pick["checkpoint"] - 1]
        assert pick["model_path"].endswith(".zip") and Path(pick["model_path"]).is_file()
        assert f"model_{pick['checkpoint']:02d}_" in Path(pick["model_path"]).name


def test_parent_folder_expands_to_its_runs(tmp_path):
    train_fake_run(tmp_path / "logs" / "b", total=20, n_checkpoints=2)
    train_fake_run(tmp_path / "logs" / "a", total=20, n_checkpoints=2)
    (tmp_path / "logs" / "notes").mkdir()
    selection = CheckpointSelection([str(tmp_path / "logs")], env_id=helpers.FAKE_ID, seeds=[0], progress_bar=False)
    assert selection.run_names == ["a", "b"]
    assert sorted({t.run for t in selection.tasks()}) == ["a", "b"]


def test_bad_input_gives_clear_errors(tmp_path, capsys):
    with pytest.raises(FileNotFoundError, match="run directory not found"):
        CheckpointSelection([str(tmp_path / "missing")], env_id=helpers.FAKE_ID).tasks()
    (tmp_path / "empty").mkdir()
    with pytest.raises(FileNotFoundError, match="no checkpoints"):
        CheckpointSelection([str(tmp_path / "empty")], env_id=helpers.FAKE_ID).tasks()
    with pytest.raises(ValueError, match="seed"):
        CheckpointSelection([str(tmp_path)], seeds=[])
    with pytest.raises(ValueError, match="n_workers"):
        CheckpointSelection([str(tmp_path)], n_workers=0)
    run = train_fake_run(tmp_path / "run", total=20, n_checkpoints=2)
    with pytest.raises(ValueError, match="cannot evaluate on 'NoSuchEnv-v0'"):
        CheckpointSelection([str(run)], env_id="NoSuchEnv-v0").tasks()
    assert main(["select", str(run), "--env", "NoSuchEnv-v0"]) == 1
    assert "cannot evaluate" in capsys.readouterr().err
    assert main(["select", str(tmp_path / "missing"), "--env", "Hopper-v5"]) == 1
    assert "run directory not found" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["select", str(tmp_path), "--workers", "0"])
    assert main([]) == 2


def test_seeds_evaluated_side_by_side_equal_one_seed_at_a_time():
    # episodes of different lengths per seed (the fake env draws its start from the seed; fall_at cycles per env)
    model = untrained_model()
    kwargs = {"env_kwargs": {"fall_at": 12, "v": 0.5}, "safety_cap": 50}
    together = evaluate_model(model, helpers.FAKE_ID, seeds=[3, 1, 2], **kwargs)
    alone = [evaluate_model(model, helpers.FAKE_ID, seeds=[seed], **kwargs)[0] for seed in (3, 1, 2)]
    # equal up to float rounding of the batched forward pass (here: the actions' energy in the last bits)
    for row_together, row_alone in zip(together, alone, strict=True):
        assert row_together.keys() == row_alone.keys()
        assert all(row_together[k] == pytest.approx(row_alone[k], rel=1e-5, abs=1e-12) for k in row_alone)
    capped = evaluate_model(model, helpers.FAKE_ID, seeds=[0, 1], env_kwargs={"fall_at": [5]}, eval_limit=3)
    assert [(r["steps"], r["capped"]) for r in capped] == [(3, True), (3, True)]
