"""`sb3-safe train` / `enjoy` through rl-zoo3 for every algorithm, with the packaged configs and the safe manager."""

import json

import numpy as np
import pytest

pytest.importorskip("rl_zoo3", reason="rl-zoo3 is not installed (pip install 'sb3-safe[zoo]')")

from sb3_safe.wrappers.step_limit import MARATHON_ENTRY_POINT
from sb3_safe.zoo import ALGOS, safe_algos
from tests.zoo.helpers import cli

ENV = "SafeToySpeed-v0"
TRAIN = ["--env", ENV, "-n", "2000", "-f", "logs", "--eval-freq", "1000", "--eval-episodes", "2", "--seed", "0"]


@pytest.mark.parametrize("algo", list(ALGOS))
def test_train_load_enjoy(algo, tmp_path):
    result = cli(
        ["train", "--algo", algo, *TRAIN],
        ["enjoy", "--algo", algo, "--env", ENV, "--no-render", "-n", "250", "--seed", "1"],
        cwd=tmp_path,
    )
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    run = tmp_path / "logs" / algo / f"{ENV}_1"
    for name in (f"{ENV}.zip", "best_model.zip", "evaluations.npz", "progress.csv", f"{ENV}/config.yml", f"{ENV}/args.yml"):
        assert (run / name).is_file(), name
    # the packaged config was used without -conf
    assert f"zoo_configs/{algo}.yml" in result.stdout
    model = ALGOS[algo].load(run / f"{ENV}.zip", device="cpu")
    assert model.num_timesteps == 2000
    obs = np.zeros((1, 2), dtype=np.float32)
    assert model.predict(obs, deterministic=True)[0].shape == (1, 1)
    # SafeEvalCallback replaced the stock EvalCallback: costs next to the rewards
    evaluations = np.load(run / "evaluations.npz")
    assert evaluations["costs"].shape == evaluations["results"].shape == (2, 2)
    assert "Mean reward" in result.stdout and "Mean cost" in result.stdout  # enjoy ran and printed costs
    if algo in safe_algos():
        assert model.cost_limit == 25.0


def test_yaml_keys_work(tmp_path):
    """cost_limit, env_wrapper, callback (a cost-limit schedule and an episode-limit curriculum), normalize, policy_kwargs."""
    (tmp_path / "conf.yml").write_text(
        f"""
{ENV}:
  n_timesteps: 2000
  policy: MlpPolicy
  n_envs: 2
  n_steps: 250
  batch_size: 250
  n_epochs: 2
  cost_limit: 40.0
  critic_learning_rate: lin_1e-3
  normalize: "dict(norm_obs=True, norm_reward=False)"
  policy_kwargs: "dict(net_arch=dict(pi=[16], vf=[16], vc=[8]), activation_fn=nn.Tanh)"
  env_wrapper:
    - sb3_safe.wrappers.EpisodeCostWrapper
  callback:
    - sb3_safe.common.callbacks.CostLimitScheduleCallback:
        schedule: lin_40_10
    - sb3_safe.callbacks.DynamicLimitCurriculum:
        schedule: [[4, 50], [2, 100]]
"""
    )
    # a marathon-style id (MutableStepLimit inside Monitor, initial limit 50) for the episode-limit curriculum;
    # registered by a module given to the zoo's --gym-packages
    (tmp_path / "toy_marathon.py").write_text(
        "import gymnasium as gym\n"
        f"gym.register('MarathonToy-v0', entry_point='{MARATHON_ENTRY_POINT}', "
        f"kwargs={{'base_env_id': '{ENV}', 'limit': 50}})\n"
    )
    (tmp_path / "conf.yml").write_text((tmp_path / "conf.yml").read_text().replace(f"{ENV}:", "MarathonToy-v0:", 1))
    train = [a if a != ENV else "MarathonToy-v0" for a in TRAIN]
    result = cli(["train", "--algo", "ppo_lag", *train, "-conf", "conf.yml", "--gym-packages", "toy_marathon"], cwd=tmp_path)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    run = tmp_path / "logs" / "ppo_lag" / "MarathonToy-v0_1"
    ENV_ = "MarathonToy-v0"
    from sb3_safe import PPOLag

    model = PPOLag.load(run / f"{ENV_}.zip", device="cpu")
    assert model.cost_limit == pytest.approx(10.0)  # the schedule's end value
    assert model.policy.net_arch == {"pi": [16], "vf": [16], "vc": [8]}
    assert model.policy.cost_mlp[0].out_features == 8
    assert (run / ENV_ / "vecnormalize.pkl").is_file()
    # the curriculum limited the episodes to 50 steps first (MutableStepLimit), then raised the limit to 100
    import pandas as pd

    progress = pd.read_csv(run / "progress.csv")
    lengths = progress["rollout/ep_len_mean"].dropna()
    assert lengths.iloc[0] == pytest.approx(50.0)
    assert "curriculum/step_limit" in progress and progress["curriculum/step_limit"].dropna().iloc[-1] == 100
    saved = json.dumps(open(run / ENV_ / "config.yml").read())
    assert "EpisodeCostWrapper" in saved


def test_malformed_yaml_fails_naming_the_key(tmp_path):
    (tmp_path / "bad.yml").write_text(f"{ENV}:\n  n_timesteps: 1000\n  policy: MlpPolicy\n  cost_limt: 10.0\n")
    result = cli(["train", "--algo", "ppo_lag", "--env", ENV, "-conf", "bad.yml", "-f", "logs"], cwd=tmp_path)
    assert result.returncode == 1
    assert "unknown key 'cost_limt'" in result.stderr and "Did you mean 'cost_limit'" in result.stderr
    assert "Traceback" not in result.stderr
    # a wrong type given on the command line
    result = cli(["train", "--algo", "ppo_lag", "--env", ENV, "-f", "logs", "-params", "n_steps:'many'"], cwd=tmp_path)
    assert result.returncode == 1 and "'n_steps' must be int" in result.stderr


def test_optimize_scores_with_cost(tmp_path):
    result = cli(
        ["train", "--algo", "ppo_lag", "--env", ENV, "-n", "1000", "-f", "logs", "-optimize", "--n-trials", "2",
         "--n-evaluations", "1", "--sampler", "random", "--pruner", "none", "--no-optim-plots", "--eval-episodes", "2",
         "--seed", "0", "-params", "n_envs:2"],
        cwd=tmp_path,
    )
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    import pandas as pd

    (report,) = (tmp_path / "logs" / "ppo_lag").glob("report_*.csv")
    trials = pd.read_csv(report)
    assert len(trials) == 2 and {"user_attrs_mean_reward", "user_attrs_mean_cost", "params_lambda_lr"} <= set(trials)
    expected = trials["user_attrs_mean_reward"] - np.maximum(0.0, trials["user_attrs_mean_cost"] - 25.0)
    assert trials["value"].to_numpy() == pytest.approx(expected.to_numpy())
