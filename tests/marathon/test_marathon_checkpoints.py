"""Evenly spaced checkpoints, sidecars, VecNormalize stats, aliases and atomic writes."""

import json
import os
import pickle

from tests.marathon import marathon_helpers as helpers
import numpy as np
import pytest
from stable_baselines3 import A2C, PPO
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecNormalize

from sb3_safe.callbacks import DynamicLimitCurriculum, EvenCheckpointCallback, load_sidecars
from sb3_safe.callbacks.even_checkpoints import even_boundaries
from sb3_safe.marathon.step_limit import make_marathon_env


def fake_env(n_envs=1, limit=5, normalize=False):
    env = make_vec_env(lambda: make_marathon_env(helpers.FAKE_ID, limit), n_envs=n_envs)
    return VecNormalize(env) if normalize else env


def test_boundaries():
    assert even_boundaries(200, 20) == list(range(10, 201, 10))
    assert even_boundaries(333, 20)[:3] == [17, 34, 50] and even_boundaries(333, 20)[-1] == 333
    with pytest.raises(ValueError):
        even_boundaries(0, 20)


def test_t_equal_20_rollouts_gives_20_checkpoints_at_k_rollouts(tmp_path):
    rollout = 10
    env = fake_env(normalize=True)
    curriculum = DynamicLimitCurriculum([(2, 5), (1, 10)])
    callback = EvenCheckpointCallback(20 * rollout, save_path=str(tmp_path), name_prefix="run")
    model = A2C("MlpPolicy", env, n_steps=rollout, device="cpu")
    model.learn(20 * rollout, callback=[curriculum, callback])
    sidecars = load_sidecars(str(tmp_path))
    assert [s["k"] for s in sidecars] == list(range(1, 21))
    assert [s["num_timesteps"] for s in sidecars] == [k * rollout for k in range(1, 21)]
    names = sorted(os.listdir(tmp_path))
    assert len([n for n in names if n.endswith(".zip")]) == 20
    assert len([n for n in names if n.endswith("_vecnormalize.pkl")]) == 20
    assert "run_07_70_steps.zip" in names and "run_07_vecnormalize.pkl" in names and "run_07.json" in names
    assert not [n for n in names if n.endswith(".tmp")]
    first, last = sidecars[0], sidecars[-1]
    assert first["algo"] == "stable_baselines3.a2c.a2c:A2C" and first["method"] == "dynamic"
    assert first["curriculum"]["type"] == "DynamicLimitCurriculum"
    assert first["curriculum"]["schedule"]["index"] == 1  # the first rollout's 2 episodes advanced it
    assert last["num_timesteps"] == model.num_timesteps  # the 20th checkpoint is the final model
    assert last["episodes"] == 2 + 19  # 2 episodes of 5 steps in rollout 1, then one 10-step episode per rollout
    # per-checkpoint VecNormalize statistics, not the final ones for all
    with open(tmp_path / first["vecnormalize"], "rb") as fh:
        stats_first = pickle.load(fh).obs_rms.count
    with open(tmp_path / last["vecnormalize"], "rb") as fh:
        stats_last = pickle.load(fh).obs_rms.count
    assert stats_first < stats_last
    # the checkpoint is the policy after the update that crossed the boundary
    loaded = A2C.load(str(tmp_path / last["model"]), device="cpu")
    obs = np.array([[0.3]], dtype=np.float32)
    np.testing.assert_allclose(loaded.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0])


def test_t_not_a_multiple_of_the_rollout(tmp_path):
    rollout, total = 10, 333
    callback = EvenCheckpointCallback(total, save_path=str(tmp_path), save_vecnormalize=True)
    model = PPO("MlpPolicy", fake_env(), n_steps=rollout, batch_size=rollout, n_epochs=1, device="cpu")
    model.learn(total, callback=callback)
    sidecars = load_sidecars(str(tmp_path))
    assert [s["k"] for s in sidecars] == list(range(1, 21))
    for sidecar, boundary in zip(sidecars, even_boundaries(total, 20), strict=True):
        assert boundary <= sidecar["num_timesteps"] < boundary + rollout
        assert sidecar["boundary"] == boundary
    assert sidecars[-1]["num_timesteps"] == 340 == model.num_timesteps  # written at training end
    assert sidecars[-1]["vecnormalize"] is None  # no VecNormalize in this run
    assert sidecars[0]["curriculum"] is None and sidecars[0]["method"] == "baseline"


def test_rollout_larger_than_t_over_20_saves_once_with_aliases(tmp_path):
    callback = EvenCheckpointCallback(100, n_checkpoints=20, save_path=str(tmp_path))
    with pytest.warns(UserWarning, match="aliases") as record:
        A2C("MlpPolicy", fake_env(), n_steps=25, device="cpu").learn(100, callback=callback)
    # issue 22.9: said once for the run, not once per checkpoint
    assert sum("checkpoint boundaries" in str(w.message) for w in record) == 1
    sidecars = load_sidecars(str(tmp_path))
    assert [(s["k"], s["aliases"], s["num_timesteps"]) for s in sidecars] == [
        (5, [1, 2, 3, 4], 25),
        (10, [6, 7, 8, 9], 50),
        (15, [11, 12, 13, 14], 75),
        (20, [16, 17, 18, 19], 100),
    ]
    assert sorted(callback.saved) == list(range(1, 21))


def test_episode_unit(tmp_path):
    # 5-step episodes, 10-step rollouts: 2 episodes per rollout, boundaries every 2 episodes
    callback = EvenCheckpointCallback(unit="episodes", total_episodes=8, n_checkpoints=4, save_path=str(tmp_path))
    A2C("MlpPolicy", fake_env(), n_steps=10, device="cpu").learn(40, callback=callback)
    sidecars = load_sidecars(str(tmp_path))
    assert [(s["k"], s["episodes"], s["num_timesteps"]) for s in sidecars] == [(1, 2, 10), (2, 4, 20), (3, 6, 30), (4, 8, 40)]
    with pytest.raises(ValueError, match="total_episodes"):
        EvenCheckpointCallback(unit="episodes")


def test_default_total_timesteps_comes_from_learn(tmp_path):
    callback = EvenCheckpointCallback(n_checkpoints=4, save_path=str(tmp_path))
    A2C("MlpPolicy", fake_env(), n_steps=10, device="cpu").learn(40, callback=callback)
    assert [s["num_timesteps"] for s in load_sidecars(str(tmp_path))] == [10, 20, 30, 40]


def test_writes_are_atomic(tmp_path, monkeypatch):
    model = A2C("MlpPolicy", fake_env(), n_steps=10, device="cpu")
    callback = EvenCheckpointCallback(20, n_checkpoints=2, save_path=str(tmp_path))

    def crashing_save(path_or_file, *args, **kwargs):
        path_or_file.write(b"PK\x03\x04 half a zip")
        raise OSError("disk full")

    monkeypatch.setattr(model, "save", crashing_save)
    with pytest.raises(OSError, match="disk full"):
        model.learn(20, callback=callback)
    assert os.listdir(tmp_path) == []  # neither a partial zip nor a temp file nor a sidecar


def test_sidecar_is_valid_json_with_versions(tmp_path):
    A2C("MlpPolicy", fake_env(), n_steps=10, device="cpu").learn(
        10, callback=EvenCheckpointCallback(10, n_checkpoints=1, save_path=str(tmp_path))
    )
    with open(tmp_path / "model_01.json") as fh:
        sidecar = json.load(fh)
    for key in ("k", "num_timesteps", "episodes", "curriculum", "wall_time", "sb3_version", "env_id"):
        assert key in sidecar
    assert sidecar["env_id"] == helpers.FAKE_ID
