"""The callbacks with real on-policy algorithms on Hopper-v5, and ``sb3-safe select`` on a real tiny run."""

import json
import os

import pandas as pd
import pytest
from sb3_contrib import TRPO
from stable_baselines3 import A2C, PPO
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecNormalize

from sb3_safe import PPOLag
from sb3_safe.callbacks import DynamicLimitCurriculum, EvenCheckpointCallback, StaticLimitCurriculum, load_sidecars
from sb3_safe.cli import main
from sb3_safe.marathon.step_limit import make_marathon_env
from sb3_safe.wrappers.cost import CostWrapper

ALGORITHMS = {
    "PPO": (PPO, {"batch_size": 50, "n_epochs": 1}),
    "A2C": (A2C, {}),
    "TRPO": (TRPO, {"batch_size": 50}),
    "PPOLag": (PPOLag, {"batch_size": 50, "n_epochs": 1}),
}


def hopper_env(limit, with_cost=False):
    def make():
        env = make_marathon_env("Hopper-v5", limit)
        if with_cost:
            # a cost env for the safe algorithm: 1 per step faster than 1 m/s (outside the limit: env_method reaches it)
            env = CostWrapper(env, lambda obs, action, next_obs, info: float(info["x_velocity"] > 1.0))
        return env

    return VecNormalize(make_vec_env(make, n_envs=2, seed=0))


@pytest.mark.parametrize("algo_name", list(ALGORITHMS))
@pytest.mark.parametrize("curriculum_kind", ["dynamic", "static"])
def test_callbacks_run_unchanged_with_on_policy_algorithms(algo_name, curriculum_kind, tmp_path):
    algo_class, kwargs = ALGORITHMS[algo_name]
    env = hopper_env(1000, with_cost=algo_name == "PPOLag")
    if curriculum_kind == "dynamic":
        curriculum = DynamicLimitCurriculum([(4, 25), (2, 50), (1, 100)])  # N*L = 100 = n_steps * n_envs
    else:
        curriculum = StaticLimitCurriculum(switch_fraction=0.5)
    checkpoints = EvenCheckpointCallback(400, n_checkpoints=4, save_path=str(tmp_path))
    model = algo_class("MlpPolicy", env, n_steps=50, device="cpu", seed=0, **kwargs)
    model.learn(400, callback=[curriculum, checkpoints])
    limits = env.env_method("get_step_limit")
    assert limits == [curriculum.schedule.step_limit] * 2
    if curriculum_kind == "static":
        assert limits == [2000, 2000] and curriculum.history == [(0, 0), (200, 1)]
    else:
        assert curriculum.history[0] == (0, 0)
        assert [s for _, s in curriculum.history] == sorted(s for _, s in curriculum.history)
    sidecars = load_sidecars(str(tmp_path))
    assert [(s["k"], s["num_timesteps"]) for s in sidecars] == [(1, 100), (2, 200), (3, 300), (4, 400)]
    assert all(s["vecnormalize"] for s in sidecars)
    assert sidecars[-1]["curriculum"]["schedule"]["index"] == curriculum.schedule.index
    assert sidecars[-1]["env_id"] == "Hopper-v5"
    loaded = algo_class.load(sidecars[-1]["model_path"], device="cpu")
    assert loaded.num_timesteps == 400


@pytest.fixture(scope="module")
def tiny_hopper_run(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("hopper") / "ppo_dynamic"
    env = hopper_env(1000)
    model = PPO("MlpPolicy", env, n_steps=50, batch_size=50, n_epochs=1, device="cpu", seed=1)
    model.learn(
        200,
        callback=[
            DynamicLimitCurriculum([(4, 25), (2, 50), (1, 100)]),
            EvenCheckpointCallback(200, n_checkpoints=2, save_path=str(run_dir)),
        ],
    )
    return run_dir


def test_cli_select_on_a_real_hopper_run_writes_tables_and_png(tiny_hopper_run, capsys):
    out = tiny_hopper_run.parent / "selection"
    # unlimited evaluation (default safety cap); the sidecars give the algorithm class
    code = main(["select", str(tiny_hopper_run), "--env", "Hopper-v5", "--n-seeds", "2", "--out", str(out), "--no-progress"])
    assert code == 0
    for name in ("episodes.csv", "checkpoints.csv", "selection.json", "summary.csv"):
        assert os.path.getsize(out / name) > 0
    png = out / "plots" / "ppo_dynamic.png"
    with open(png, "rb") as fh:
        assert fh.read(8) == b"\x89PNG\r\n\x1a\n"
    episodes = pd.read_csv(out / "episodes.csv")
    assert list(episodes[["checkpoint", "seed"]].itertuples(index=False, name=None)) == [(1, 0), (1, 1), (2, 0), (2, 1)]
    assert (episodes["steps"] > 0).all() and episodes["terminated"].all() and not episodes["capped"].any()
    # Hopper: displacement = distance * dt (dt = 0.008)
    assert (episodes["displacement_m"] - 0.008 * episodes["distance"]).abs().max() < 1e-6
    with open(out / "selection.json") as fh:
        selection = json.load(fh)
    assert selection["runs"]["ppo_dynamic"]["rules"]["Last"]["checkpoint"] == 2
    assert selection["settings"]["eval_limit"] is None
    assert "BestDistance" in capsys.readouterr().out


def test_cli_select_with_worker_pool_matches_in_process(tiny_hopper_run):
    single, pooled = tiny_hopper_run.parent / "single", tiny_hopper_run.parent / "pooled"
    common = ["select", str(tiny_hopper_run), "--env", "Hopper-v5", "--n-seeds", "3", "--no-plot", "--no-progress"]
    assert main([*common, "--out", str(single)]) == 0
    assert main([*common, "--out", str(pooled), "--workers", "2"]) == 0
    with open(single / "episodes.csv") as a, open(pooled / "episodes.csv") as b:
        assert a.read() == b.read()
    episodes = pd.read_csv(single / "episodes.csv")
    # the seeds matter (different start states), the checkpoints see the same ones
    assert episodes.groupby("checkpoint")["return"].nunique().min() > 1
