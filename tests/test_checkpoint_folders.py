"""Issue 12.3: checkpoints land in the run's folder, and a new run never overwrites another run's checkpoints.

(The ``sb3-safe train`` + ``sb3-safe select`` example of the README is tested in tests/zoo/test_zoo_train.py.)
"""

import json
import os

import pytest
from stable_baselines3 import PPO

from sb3_safe.callbacks import EvenCheckpointCallback, load_sidecars
from sb3_safe.sweep import SweepSpec, run_sweep

TINY = dict(n_steps=64, batch_size=64, n_epochs=1, policy_kwargs=dict(net_arch=[8]))


def test_a_new_run_refuses_another_runs_checkpoints(tmp_path, monkeypatch):
    """The reproduction: two runs with the default folder; before, the second overwrote the first's checkpoints."""
    monkeypatch.chdir(tmp_path)
    first = PPO("MlpPolicy", "SafeToySpeed-v0", seed=0, **TINY)
    first.learn(128, callback=EvenCheckpointCallback(n_checkpoints=2))
    sidecars = load_sidecars(str(tmp_path / "checkpoints"))  # no save_path and no runner: ./checkpoints
    assert [s["k"] for s in sidecars] == [1, 2]
    before = {s["model_path"]: os.stat(s["model_path"]).st_mtime_ns for s in sidecars}
    second = PPO("MlpPolicy", "SafeToySpeed-v0", seed=1, **TINY)
    with pytest.raises(FileExistsError, match=r"already holds checkpoints of another run \(model_01\.json"):
        second.learn(128, callback=EvenCheckpointCallback(n_checkpoints=2))
    assert {p: os.stat(p).st_mtime_ns for p in before} == before  # the first run's checkpoints are untouched
    # a resumed run (reset_num_timesteps=False) keeps adding to its own folder, as before
    first.learn(128, callback=EvenCheckpointCallback(256, n_checkpoints=4), reset_num_timesteps=False)
    assert [s["k"] for s in load_sidecars(str(tmp_path / "checkpoints"))] == [1, 2, 3, 4]


def test_sweep_checkpoints_go_into_the_run_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    spec = SweepSpec.from_dict(
        {
            "algos": ["ppo"],
            "envs": ["SafeToySpeed-v0"],
            "seeds": [0, 1],
            "n_timesteps": 2000,
            "eval_episodes": 1,
            "hyperparams": {"callback": [{"sb3_safe.callbacks.EvenCheckpointCallback": {"n_checkpoints": 2}}]},
        }
    )
    per_run, _ = run_sweep(spec, tmp_path / "sweep", backend="serial")
    assert (per_run["status"] == "done").all()
    assert not (tmp_path / "checkpoints").exists()
    for run_dir in per_run["run_dir"]:
        sidecars = load_sidecars(run_dir)
        assert [s["k"] for s in sidecars] == [1, 2] and sidecars[-1]["num_timesteps"] == 2000
        assert json.loads((tmp_path / run_dir / "config.json").read_text())["seed"] in (0, 1)
