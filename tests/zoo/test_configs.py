"""The packaged zoo configs cover every task id, validate, ship the sources; bad entries fail naming the key."""

import numpy as np
import pytest

from sb3_safe.tasks.registration import MARATHON_TASKS, ROBOTICS_TASKS, SEVERAL_COSTS_TASKS, all_tasks
from sb3_safe.config.algos import (
    ALGOS,
    BASELINE_ALGOS,
    OFF_POLICY_ALGO_CLASS_NAMES,
    SAFE_ALGO_CLASS_NAMES,
    get_algo,
    safe_algos,
)
from sb3_safe.config.files import config_dir, config_path
from sb3_safe.config import ConfigError, load_config_file, load_hyperparams, process_hyperparams, validate_hyperparams

#: ids that give a cost (the Marathon ids are MuJoCo locomotion without cost: baselines only). The gymnasium-robotics
#: ids have no packaged entries yet: their hyperparameters come with their benchmark (HER and the off-policy
#: algorithms); `sb3-safe train` on one says so and asks for `-conf FILE.yml`.
COST_TASK_IDS = [t.id for t in all_tasks() if t not in MARATHON_TASKS + ROBOTICS_TASKS + SEVERAL_COSTS_TASKS]
MARATHON_IDS = [t.id for t in MARATHON_TASKS]


def test_algos_follow_the_package_exports():
    import sb3_safe

    names = {**SAFE_ALGO_CLASS_NAMES, **OFF_POLICY_ALGO_CLASS_NAMES}
    assert set(safe_algos()) == {name for name, cls in names.items() if hasattr(sb3_safe, cls)}
    assert {"sac_lag", "td3_lag", "ddpg_lag"} <= set(ALGOS)
    assert "ppo_lag" in ALGOS and set(BASELINE_ALGOS) <= set(ALGOS)
    with pytest.raises(ValueError, match=r"unknown algorithm 'ppolag'.*ppo_lag"):
        get_algo("ppolag")


@pytest.mark.parametrize("algo", list(OFF_POLICY_ALGO_CLASS_NAMES))
def test_every_box_action_cost_task_has_an_off_policy_entry(algo):
    """SACLag, TD3Lag and DDPGLag train on every cost id with Box actions from the packaged config (no -conf), and
    each entry builds: ``sb3-safe train --algo sac_lag --env SafePointGoal1-v0`` works as a new user tries it."""
    data = load_config_file(config_path(algo))
    box_ids = [env_id for env_id in COST_TASK_IDS if env_id != "SafeToySpeedDiscrete-v0"]
    missing = [env_id for env_id in box_ids if env_id not in data]
    assert not missing, f"zoo_configs/{algo}.yml lacks entries for registered ids {missing}"
    for env_id in box_ids:
        config = process_hyperparams(algo, env_id, dict(data[env_id]), f"{algo}.yml[{env_id}]")
        assert config.algo_kwargs["cost_limit"] > 0 and config.n_timesteps > 0


@pytest.mark.parametrize("algo", list(SAFE_ALGO_CLASS_NAMES) + list(BASELINE_ALGOS))
def test_every_registered_task_has_an_entry(algo):
    data = load_config_file(config_path(algo))
    missing = [env_id for env_id in COST_TASK_IDS if env_id not in data]
    assert not missing, f"zoo_configs/{algo}.yml lacks entries for registered ids {missing}"
    if algo in BASELINE_ALGOS:
        assert not [env_id for env_id in MARATHON_IDS if env_id not in data]
    assert "default" not in data  # a missing env must be reported, not silently trained with a default
    text = config_path(algo).read_text()
    assert "# Sources:" in text or "# Sources" in text


def test_the_several_costs_tasks_have_entries_for_the_algorithms_that_take_them():
    """``sb3-safe train --algo ppo_lag --env SafePointGoal1Speed-v0`` works from the packaged config (one limit per
    cost); the algorithms without a rule for several constraints have no entry (they refuse the task)."""
    import sb3_safe
    from sb3_safe.common.on_policy_algorithm import SEVERAL_COSTS_ALGORITHMS

    names = {**SAFE_ALGO_CLASS_NAMES, **OFF_POLICY_ALGO_CLASS_NAMES}
    for algo, class_name in names.items():
        data = load_config_file(config_path(algo))
        for task in SEVERAL_COSTS_TASKS:
            if class_name not in SEVERAL_COSTS_ALGORITHMS or not hasattr(sb3_safe, class_name):
                assert task.id not in data, (algo, task.id)
                continue
            config = process_hyperparams(algo, task.id, dict(data[task.id]), f"{algo}.yml[{task.id}]")
            assert config.algo_kwargs["cost_limit"] == [25.0, 25.0], algo


@pytest.mark.parametrize("algo", list(ALGOS))
def test_every_entry_validates(algo):
    for env_id, entry in load_config_file(config_path(algo)).items():
        config = process_hyperparams(algo, env_id, dict(entry), f"{algo}.yml[{env_id}]")
        assert config.n_timesteps > 0


@pytest.mark.parametrize("algo", list(SAFE_ALGO_CLASS_NAMES))
def test_the_paper_config_set_covers_the_paper_tasks(algo):
    """``--config-set paper``: every safe algorithm has the appendix entry of every paper task, and it validates."""
    data = load_config_file(config_path(algo, config_set="paper"))
    assert sorted(data) == sorted(APPENDIX_IDS)
    for env_id, entry in data.items():
        process_hyperparams(algo, env_id, dict(entry), f"paper/{algo}.yml[{env_id}]")


def test_config_sets_are_checked():
    with pytest.raises(
        ValueError, match=r"unknown config set 'papr'\. Did you mean 'paper'\? The packaged sets are: default, paper"
    ):
        config_dir("papr")
    with pytest.raises(FileNotFoundError, match=r"no packaged config for algorithm 'ppo' in the 'paper' config set"):
        config_path("ppo", config_set="paper")
    assert config_dir("paper") == config_dir() / "paper"


def test_toplevel_zoo_configs_is_the_packaged_folder():
    from pathlib import Path

    repo_link = Path(__file__).resolve().parents[2] / "zoo_configs"
    assert repo_link.resolve() == config_dir().resolve()


def test_p2bpo_appendix_values():
    entry, _ = load_hyperparams("p2bpo", "SafePointGoal1-v0", config_set="paper")
    assert entry["n_envs"] * entry["n_steps"] == 30_000 and entry["n_timesteps"] == 1.5e7
    chi = (entry["multiplier_init"], entry["multiplier_lr"], entry["beta"], entry["critic_learning_rate"])
    assert chi == (0.001, 0.2, 10.0, 1e-4)
    assert load_hyperparams("p2bpo", "SafeAntRun-v0", config_set="paper")[0]["gae_lambda"] == 0.97


BASE = {"n_timesteps": 1000, "policy": "MlpPolicy"}


@pytest.mark.parametrize(
    "extra, match",
    [
        ({"cost_limt": 3.0}, r"unknown key 'cost_limt'\. Did you mean 'cost_limit'"),
        ({"n_steps": "250x"}, r"key 'n_steps' must be int, got '250x'"),
        ({"n_steps": 250.0}, r"key 'n_steps' must be int"),
        ({"cost_limit": "25"}, r"key 'cost_limit' must be float"),
        ({"loss_form": "mixd"}, r"key 'loss_form' must be Literal\['mixed', 'separate'\]"),
        ({"learning_rate": "linear_3e-4"}, r"learning_rate 'linear_3e-4' is not understood.*lin_3e-4"),
        ({"seed": 3}, r"key 'seed' is set from the command line"),
        ({"n_envs": 0}, r"n_envs must be a positive integer"),
        ({"normalize": "dict(norm_ob=True)"}, r"normalize: unknown key 'norm_ob'\. Did you mean 'norm_obs'"),
        ({"policy_kwargs": "dict(net_arc=[8])"}, r"policy_kwargs: unknown key 'net_arc'\. Did you mean 'net_arch'"),
        ({"policy_kwargs": "dict(net_arch=[8]"}, r"policy_kwargs .* is not a valid Python dict expression"),
        ({"policy": "MlpPolicyy"}, r"policy 'MlpPolicyy' is not one of MlpPolicy, CnnPolicy, MultiInputPolicy"),
        ({"env_wrapper": "sb3_safe.wrappers.NoSuchWrapper"}, r"module 'sb3_safe.wrappers' has no 'NoSuchWrapper'"),
        ({"env_wrapper": "nosuchpackage.Wrapper"}, r"cannot import module 'nosuchpackage'"),
        (
            {"callback": [{"sb3_safe.callbacks.CostLimitScheduleCallback": {"schedul": "lin_1_2"}}]},
            r"CostLimitScheduleCallback: unknown key 'schedul'\. Did you mean 'schedule'",
        ),
        ({"callback": [{"a.B": 1, "c.D": 2}]}, r"one-key dict"),
    ],
)
def test_bad_entries_name_the_key(extra, match):
    with pytest.raises(ConfigError, match=match):
        validate_hyperparams("ppo_lag", {**BASE, **extra}, "test.yml[SafeToySpeed-v0]")


def test_missing_n_timesteps_and_missing_env(tmp_path):
    with pytest.raises(ConfigError, match="missing key 'n_timesteps'"):
        validate_hyperparams("ppo_lag", {"policy": "MlpPolicy"}, "x")
    with pytest.raises(ConfigError, match="n_timesteps must be a positive number"):
        validate_hyperparams("ppo_lag", {"n_timesteps": "2e6", "policy": "MlpPolicy"}, "x")
    with pytest.raises(ConfigError, match=r"no entry for env 'SafeToySped-v0'.*Did you mean 'SafeToySpeed-v0'"):
        load_hyperparams("ppo_lag", "SafeToySped-v0")
    (tmp_path / "list.yml").write_text("- 1\n- 2\n")
    with pytest.raises(ConfigError, match="must map env ids"):
        load_hyperparams("ppo_lag", "SafeToySpeed-v0", tmp_path / "list.yml")
    with pytest.raises(FileNotFoundError, match="does not exist"):
        load_hyperparams("ppo_lag", "SafeToySpeed-v0", tmp_path / "nope.yml")


def test_algorithm_specific_keys_are_checked_per_algorithm():
    validate_hyperparams("p2bpo", {**BASE, "beta": 5.0}, "x")
    with pytest.raises(ConfigError, match="unknown key 'beta'"):
        validate_hyperparams("ppo_lag", {**BASE, "beta": 5.0}, "x")
    # SB3's PPO has its own constructor: no cost_limit there
    with pytest.raises(ConfigError, match="unknown key 'cost_limit'"):
        validate_hyperparams("ppo", {**BASE, "cost_limit": 5.0}, "x")


def test_importing_sb3_safe_imports_no_zoo_ray_optuna():
    import subprocess
    import sys

    code = (
        "import sys, sb3_safe, sb3_safe.zoo, sb3_safe.config, sb3_safe.sweep, sb3_safe.plotting, sb3_safe.cli\n"
        "bad = [m for m in ('rl_zoo3', 'ray', 'optuna') if m in sys.modules]\n"
        "assert not bad, bad"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr


def test_missing_optional_extras_say_how_to_install(monkeypatch):
    import sys

    from sb3_safe.sweep.ray_backend import import_ray
    from sb3_safe.zoo import register_zoo_algos

    monkeypatch.setitem(sys.modules, "ray", None)  # makes `import ray` fail as if it were not installed
    with pytest.raises(ImportError, match=r"pip install -e '\.\[ray\]' in the sb3-safe clone"):
        import_ray()
    monkeypatch.setitem(sys.modules, "rl_zoo3", None)
    monkeypatch.setitem(sys.modules, "rl_zoo3.hyperparams_opt", None)
    with pytest.raises(ImportError, match=r"pip install -e '\.\[zoo\]' in the sb3-safe clone"):
        register_zoo_algos()


class _FirstChoiceTrial:
    """Stands in for an optuna trial: the first category, the lower bound of floats."""

    def suggest_categorical(self, name, choices):
        return choices[-1]

    def suggest_float(self, name, low, high, log=False):
        return low


@pytest.mark.parametrize("algo", list(SAFE_ALGO_CLASS_NAMES))
def test_optuna_samplers_give_valid_hyperparameters(algo):
    from sb3_safe.zoo.hyperparams_opt import SAFE_SAMPLERS, convert_safe_params

    sampled = SAFE_SAMPLERS[algo](_FirstChoiceTrial(), 1, 1, {})
    assert sampled["batch_size"] <= sampled["n_steps"]  # clipped to the rollout size with one env
    validate_hyperparams(algo, {**BASE, **convert_safe_params(sampled)}, f"sampler of {algo}")


#: the ids whose packaged entry is the P2BPO paper's setting (the appendix blocks)
APPENDIX_IDS = [
    "SafePointGoal1-v0", "SafeCarGoal1-v0", "SafePointButton1-v0", "SafeCarButton1-v0", "SafeBallCircle-v0",
    "SafeCarCircle-v0", "SafeBallCircle-v1", "SafeCarCircle-v1", "SafeAntRun-v0", "SafeHumanoidRun-v0",
]  # fmt: skip


def _comparable(value):
    """Schedules compare by their repr (SB3's schedule classes have no ``__eq__``)."""
    return repr(value) if callable(value) and not isinstance(value, type) else value


@pytest.mark.parametrize("algo", list(SAFE_ALGO_CLASS_NAMES))
@pytest.mark.parametrize("env_id", APPENDIX_IDS)
def test_appendix_blocks_are_the_paper_profile(algo, env_id):
    """One source of truth: a zoo run on an appendix task is exactly ``X("MlpPolicy", env, **X.paper_profile)``
    (the rollout split over ``n_envs`` envs; Ant Run's GAE λ 0.97 is the appendix's only per-task value)."""
    profile = dict(get_algo(algo).paper_profile)
    entry, _ = load_hyperparams(algo, env_id, config_set="paper")
    config = process_hyperparams(algo, env_id, entry, f"{algo}.yml[{env_id}]")
    zoo = dict(config.algo_kwargs)
    assert zoo.pop("policy") == "MlpPolicy"
    assert zoo.pop("n_steps") * config.n_envs == profile.pop("n_steps")
    expected = {**profile, "gae_lambda": 0.97} if env_id == "SafeAntRun-v0" else profile
    assert set(zoo) == set(expected), (sorted(set(zoo) - set(expected)), sorted(set(expected) - set(zoo)))
    for key, value in expected.items():
        assert _comparable(zoo[key]) == _comparable(value), key
    if algo == "focops":  # SafePO-legacy's focops.py normalises observations (the others do not)
        assert {k: config.normalize_kwargs[k] for k in ("norm_obs", "norm_reward")} == {"norm_obs": True, "norm_reward": False}
    else:
        assert config.normalize_kwargs is None


def test_gae_lambda_097_is_for_ant_run_only():
    """Appendix Table 1 gives λ = 0.97 (reward and cost) for Ant Run; Humanoid Run keeps the default 0.95."""
    for algo in SAFE_ALGO_CLASS_NAMES:
        assert load_hyperparams(algo, "SafeAntRun-v0", config_set="paper")[0]["gae_lambda"] == 0.97
        assert load_hyperparams(algo, "SafeHumanoidRun-v0", config_set="paper")[0]["gae_lambda"] == 0.95


def test_train_config_set_flag_picks_the_packaged_file():
    from sb3_safe.zoo.train import with_packaged_config

    argv = ["--algo", "p2bpo", "--env", "SafeBallCircle-v1"]
    assert with_packaged_config(argv)[-1] == str(config_dir() / "p2bpo.yml")
    assert with_packaged_config(argv, "paper")[-1] == str(config_dir("paper") / "p2bpo.yml")
    with pytest.raises(ValueError, match="pass only one of them"):
        with_packaged_config([*argv, "-conf", "x.yml"], "paper")
    with pytest.raises(ValueError, match=r"the 'paper' config set has no file for --algo ppo"):
        with_packaged_config(["--algo", "ppo", "--env", "SafeBallCircle-v1"], "paper")


def test_sweep_grid_config_set():
    from sb3_safe.sweep.spec import SweepSpec

    grid = {"algos": ["p2bpo"], "envs": ["SafeToySpeed-v0"], "seeds": 1}
    with pytest.raises(ConfigError, match=r"config_set must be one of default, paper, got 'papr'"):
        SweepSpec.from_dict({**grid, "config_set": "papr"})
    with pytest.raises(ConfigError, match="give conf_file or config_set, not both"):
        SweepSpec.from_dict({**grid, "config_set": "paper", "conf_file": "x/{algo}.yml"})
    # the paper set has no toy entry: the grid names the missing entry before anything runs
    with pytest.raises(ConfigError, match=r"paper/p2bpo\.yml has no entry for env 'SafeToySpeed-v0'"):
        SweepSpec.from_dict({**grid, "config_set": "paper"})
    spec = SweepSpec.from_dict({**grid, "envs": ["SafeBallCircle-v1"], "config_set": "paper"})
    assert spec.runs()[0]["hyperparams"]["actor_epochs"] == 80


def test_replay_buffer_keys_are_resolved_and_checked():
    """``replay_buffer_class`` (a name of SB3's buffers or a dotted path) and ``replay_buffer_kwargs`` as in rl-zoo3's
    HER configs; an on-policy algorithm, an unknown buffer or a wrong buffer argument is a clear error."""
    from stable_baselines3 import HerReplayBuffer
    from stable_baselines3.common.buffers import DictReplayBuffer

    entry = {**BASE, "policy": "MultiInputPolicy", "replay_buffer_class": "HerReplayBuffer"}
    entry["replay_buffer_kwargs"] = "dict(n_sampled_goal=2)"
    config = process_hyperparams("sac", "SafePointMaze_UMaze-v0", entry, "sac.yml")
    assert config.algo_kwargs["replay_buffer_class"] is HerReplayBuffer
    assert config.algo_kwargs["replay_buffer_kwargs"] == {"n_sampled_goal": 2}
    dotted = {**BASE, "replay_buffer_class": "stable_baselines3.common.buffers.DictReplayBuffer"}
    assert process_hyperparams("sac", "X", dotted, "sac.yml").algo_kwargs["replay_buffer_class"] is DictReplayBuffer
    with pytest.raises(ConfigError, match=r"replay_buffer_class is for off-policy algorithms.*PPOLag"):
        process_hyperparams("ppo_lag", "X", {**BASE, "replay_buffer_class": "HerReplayBuffer"}, "ppo_lag.yml")
    with pytest.raises(ConfigError, match=r"'HerBuffer' is not one of ReplayBuffer, DictReplayBuffer, HerReplayBuffer"):
        process_hyperparams("sac", "X", {**BASE, "replay_buffer_class": "HerBuffer"}, "sac.yml")
    with pytest.raises(ConfigError, match=r"is not a subclass of SB3's ReplayBuffer"):
        process_hyperparams("sac", "X", {**BASE, "replay_buffer_class": "collections.OrderedDict"}, "sac.yml")
    bad_kwargs = {**entry, "replay_buffer_kwargs": "dict(n_sampled_goals=4)"}
    with pytest.raises(ConfigError, match=r"unknown key 'n_sampled_goals'.*Did you mean 'n_sampled_goal'"):
        process_hyperparams("sac", "X", bad_kwargs, "sac.yml")


def test_noise_type_and_std_become_the_action_noise_rl_zoo3_builds():
    """``noise_type``/``noise_std`` (the TD3Lag and DDPGLag entries) are rl-zoo3 keys, not constructor arguments:
    the config layer turns them into the action noise, one sigma for every action dimension (the benchmark once
    passed them to TD3Lag, which refused them)."""
    from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise

    from sb3_safe.config import build_model

    entry, _ = load_hyperparams("td3_lag", "SafeToySpeed-v0")
    config = process_hyperparams("td3_lag", "SafeToySpeed-v0", dict(entry), "td3_lag.yml")
    assert config.action_noise == ("normal", 0.1) and "noise_type" not in config.algo_kwargs
    env = config.make_env(seed=0)
    try:
        model = build_model(config, env, seed=0)
        noise = model.action_noise
        assert isinstance(noise, NormalActionNoise)
        assert np.allclose(noise._sigma, 0.1 * np.ones(env.action_space.shape[0]))
        ou = process_hyperparams("td3_lag", "SafeToySpeed-v0", {**entry, "noise_type": "ornstein-uhlenbeck"}, "x")
        assert isinstance(build_model(ou, env, seed=0).action_noise, OrnsteinUhlenbeckActionNoise)
    finally:
        env.close()
    without_std = {key: value for key, value in entry.items() if key != "noise_std"}
    with pytest.raises(ConfigError, match=r"noise_type 'normal' needs noise_std"):
        process_hyperparams("td3_lag", "SafeToySpeed-v0", without_std, "td3_lag.yml")
