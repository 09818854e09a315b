"""`sb3-safe train` / `enjoy` through rl-zoo3 for every algorithm, YAML keys, malformed YAML and `-optimize`.

All zoo commands of this module run in **one** subprocess (rl-zoo3 patches gymnasium on import and is slow to
import); the tests then check each command's exit code, output and files.
"""

import importlib.util
import fcntl
import json
import os

import numpy as np
import pandas as pd
import pytest

# find_spec, not importorskip: importing rl_zoo3 here would patch gymnasium's TimeLimit for every other test
if importlib.util.find_spec("rl_zoo3") is None:
    pytest.skip("rl-zoo3 is not installed (pip install -e '.[zoo]')", allow_module_level=True)

from sb3_safe.marathon.step_limit import MARATHON_ENTRY_POINT
from sb3_safe.config.algos import ALGOS, OFF_POLICY_ALGO_CLASS_NAMES, safe_algos
from tests.zoo.helpers import cli

ENV = "SafeToySpeed-v0"
MARATHON_ENV = "MarathonToy-v0"
TRAIN = ["-n", "2000", "-f", "logs", "--eval-freq", "1000", "--eval-episodes", "2", "--seed", "0"]

YAML_KEYS_CONF = f"""
{MARATHON_ENV}:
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


@pytest.fixture(scope="module")
def zoo(tmp_path_factory):
    """Run every zoo command of the module once; return ``(folder, {name: (exit code, output)})``.

    Under pytest-xdist each worker would build this fixture; the first one runs the commands while holding a
    file lock in the run's shared temporary root, the others wait and read its results.
    """
    base = tmp_path_factory.getbasetemp()
    # under xdist the parent is this pytest run's folder shared by the workers (without xdist it would be shared by
    # all runs, so stay inside the run's own base folder)
    root = (base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base) / "zoo_commands"
    root.mkdir(exist_ok=True)
    with open(root / "lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if (root / "results.json").is_file():
            return root, {name: tuple(value) for name, value in json.loads((root / "results.json").read_text()).items()}
        folder, results = _run_zoo_commands(root)
        (root / "results.json").write_text(json.dumps(results))
        return folder, results


def _run_zoo_commands(folder):
    # a marathon-style id (MutableStepLimit inside Monitor, initial limit 50) for the episode-limit curriculum,
    # registered by a module given to the zoo's --gym-packages
    (folder / "toy_marathon.py").write_text(
        "import gymnasium as gym\n"
        f"gym.register('{MARATHON_ENV}', entry_point='{MARATHON_ENTRY_POINT}',\n"
        f"             kwargs={{'base_env_id': '{ENV}', 'limit': 50}})\n"
    )
    (folder / "keys.yml").write_text(YAML_KEYS_CONF)
    (folder / "bad.yml").write_text(f"{ENV}:\n  n_timesteps: 1000\n  policy: MlpPolicy\n  cost_limt: 10.0\n")
    commands = {}
    for algo in ALGOS:
        # the off-policy algorithms: one gradient step per 8 env steps (the test checks the commands, not learning)
        small = ["-params", "train_freq:8", "gradient_steps:1"] if algo in OFF_POLICY_ALGO_CLASS_NAMES else []
        commands[f"train {algo}"] = ["train", "--algo", algo, "--env", ENV, *TRAIN, *small]
        commands[f"enjoy {algo}"] = ["enjoy", "--algo", algo, "--env", ENV, "--no-render", "-n", "250", "--seed", "1"]
    commands["keys"] = [
        "train",
        "--algo",
        "ppo_lag",
        "--env",
        MARATHON_ENV,
        *TRAIN,
        "-conf",
        "keys.yml",
        "--gym-packages",
        "toy_marathon",
        "-f",
        "keys_logs",
    ]
    commands["bad key"] = ["train", "--algo", "ppo_lag", "--env", ENV, "-conf", "bad.yml", "-f", "bad_logs"]
    commands["bad type"] = ["train", "--algo", "ppo_lag", "--env", ENV, "-f", "bad_logs", "-params", "n_steps:'many'"]
    commands["bad env"] = ["train", "--algo", "ppo_lag", "--env", "CartPole-v1", "-f", "bad_logs"]
    commands["bad algo"] = ["train", "--algo", "ppo_lagg", "--env", ENV]
    bad_params = ["train", "--algo", "ppo_lag", "--env", ENV, "-f", "bad_logs", "-params"]
    commands["params without colon"] = [*bad_params, "cost_limit"]
    commands["params not python"] = [*bad_params, "learning_rate:lin_3e-4"]
    # the README's marathon example: the packaged config (curriculum + EvenCheckpointCallback), shrunk, then `select`
    # exactly as the README writes it
    small = ["-n", "1024", "-params", "n_envs:2", "n_steps:256", "batch_size:64", "n_epochs:1"]
    commands["marathon train"] = ["train", "--algo", "ppo", "--env", "MarathonHopper-v5", "-f", "logs", *small]
    commands["marathon select"] = ["select", "logs/ppo/MarathonHopper-v5_1", "--env", "Hopper-v5"]
    commands["optimize"] = [
        "train",
        "--algo",
        "ppo_lag",
        "--env",
        ENV,
        "-n",
        "1000",
        "-f",
        "opt_logs",
        "-optimize",
        "--n-trials",
        "2",
        "--n-evaluations",
        "1",
        "--sampler",
        "random",
        "--pruner",
        "none",
        "--no-optim-plots",
        "--eval-episodes",
        "2",
        "--seed",
        "0",
        "-params",
        "n_envs:2",
    ]
    results = cli(*commands.values(), cwd=folder, timeout=600)
    return folder, dict(zip(commands, results, strict=True))


@pytest.mark.parametrize("algo", list(ALGOS))
def test_train_load_enjoy(zoo, algo):
    folder, results = zoo
    code, output = results[f"train {algo}"]
    assert code == 0, output[-4000:]
    run = folder / "logs" / algo / f"{ENV}_1"
    for name in (f"{ENV}.zip", "best_model.zip", "evaluations.npz", "progress.csv", f"{ENV}/config.yml", f"{ENV}/args.yml"):
        assert (run / name).is_file(), name
    assert f"zoo_configs/{algo}.yml" in output  # the packaged config, without -conf
    model = ALGOS[algo].load(run / f"{ENV}.zip", device="cpu")
    assert model.num_timesteps == 2000
    assert model.predict(np.zeros((1, 2), dtype=np.float32), deterministic=True)[0].shape == (1, 1)
    # SafeEvalCallback replaced the stock EvalCallback: costs next to the rewards
    evaluations = np.load(run / "evaluations.npz")
    assert evaluations["costs"].shape == evaluations["results"].shape == (2, 2)
    if algo in safe_algos():
        assert model.cost_limit == 25.0
    code, output = results[f"enjoy {algo}"]
    assert code == 0, output[-4000:]
    assert "Mean reward" in output and "Episode Cost" in output
    assert "(stochastic policy, " in output  # the policy the constraint is on, named (the zoo's default is deterministic)


def test_yaml_keys_work(zoo):
    """cost_limit, env_wrapper, callback (a cost-limit schedule and an episode-limit curriculum), normalize, policy_kwargs."""
    folder, results = zoo
    code, output = results["keys"]
    assert code == 0, output[-4000:]
    run = folder / "keys_logs" / "ppo_lag" / f"{MARATHON_ENV}_1"
    from sb3_safe import PPOLag

    model = PPOLag.load(run / f"{MARATHON_ENV}.zip", device="cpu")
    assert model.cost_limit == pytest.approx(10.0)  # the end of the lin_40_10 schedule
    assert model.policy.net_arch == {"pi": [16], "vf": [16], "vc": [8]}
    assert model.policy.cost_mlp[0].out_features == 8
    assert (run / MARATHON_ENV / "vecnormalize.pkl").is_file()
    assert "EpisodeCostWrapper" in (run / MARATHON_ENV / "config.yml").read_text()
    progress = pd.read_csv(run / "progress.csv")
    # the curriculum kept the episodes at 50 steps first, then raised the limit to 100
    assert progress["rollout/ep_len_mean"].dropna().iloc[0] == pytest.approx(50.0)
    assert progress["curriculum/step_limit"].dropna().iloc[-1] == 100
    assert progress["train/cost_limit"].dropna().iloc[-1] < 40.0


def test_bad_inputs_fail_with_a_clear_message(zoo):
    _, results = zoo
    code, output = results["bad key"]
    assert code == 1 and "unknown key 'cost_limt'" in output and "Did you mean 'cost_limit'" in output
    assert "Traceback" not in output
    code, output = results["bad type"]
    assert code == 1 and "'n_steps' must be int, got 'many'" in output and "Traceback" not in output
    code, output = results["bad env"]
    assert code == 1 and "has no entry for env 'CartPole-v1'" in output and "SafeToySpeed-v0" in output
    code, output = results["bad algo"]
    assert code == 2 and "invalid choice: 'ppo_lagg'" in output
    # issue 12.6: rl-zoo3 evaluates each -params value; without a colon it raised a bare SyntaxError traceback
    code, output = results["params without colon"]
    assert code == 1 and "-params 'cost_limit': expected KEY:VALUE items" in output and "Traceback" not in output
    code, output = results["params not python"]
    assert code == 1 and "the value 'lin_3e-4' is not a Python expression" in output and "Traceback" not in output


def test_readme_marathon_example_selects_from_the_run_folder(zoo):
    """Issue 12.3: the checkpoints land in the run folder logs/ppo/MarathonHopper-v5_1 (not ./checkpoints, where the
    next run overwrote them), so the README's `sb3-safe select logs/ppo/MarathonHopper-v5_1 --env Hopper-v5` works."""
    folder, results = zoo
    code, output = results["marathon train"]
    assert code == 0, output[-4000:]
    run = folder / "logs" / "ppo" / "MarathonHopper-v5_1"
    assert (run / "model_20.json").is_file() and (run / "model_20_1024_steps.zip").is_file()
    assert not (folder / "checkpoints").exists()
    code, output = results["marathon select"]
    assert code == 0, output[-4000:]
    assert "MarathonHopper-v5_1 [dynamic]: Last=k20" in output
    assert (run / "selection" / "selection.json").is_file()


def test_optimize_scores_with_cost(zoo):
    folder, results = zoo
    code, output = results["optimize"]
    assert code == 0, output[-4000:]
    (report,) = (folder / "opt_logs" / "ppo_lag").glob("report_*.csv")
    trials = pd.read_csv(report)
    assert len(trials) == 2 and {"user_attrs_mean_reward", "user_attrs_mean_cost", "params_multiplier_lr"} <= set(trials)
    expected = trials["user_attrs_mean_reward"] - np.maximum(0.0, trials["user_attrs_mean_cost"] - 25.0)
    assert trials["value"].to_numpy() == pytest.approx(expected.to_numpy())
