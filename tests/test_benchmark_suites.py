"""Suite files: budgets per env, suite-wide hyperparameters, peers' figures, and the packaged suites' sources."""

from __future__ import annotations

import pytest

from sb3_safe.benchmarking.suite import BenchmarkSuite
from sb3_safe.config import ConfigError

BASE = {
    "envs": ["SafeToySpeed-v0", "SafeToySpeedDiscrete-v0"],
    "seeds": 1,
    "n_timesteps": 1000,
    "configs": [{"label": "PPOLag", "algo": "ppo_lag"}, {"label": "P2BPO", "algo": "p2bpo"}],
}


def test_budget_per_env_and_suite_hyperparams():
    suite = BenchmarkSuite.from_dict(
        {
            **BASE,
            "n_timesteps": {"SafeToySpeed-v0": 1000, "SafeToySpeedDiscrete-v0": 2000},
            "hyperparams": {"cost_limit": 10.0, "n_epochs": 3},
            "configs": [{"label": "PPOLag", "algo": "ppo_lag", "hyperparams": {"n_epochs": 2}}],
        },
        name="t",
    )
    budgets = {run["env"]: run["hyperparams"]["n_timesteps"] for run in suite.runs("out")}
    assert budgets == {"SafeToySpeed-v0": 1000, "SafeToySpeedDiscrete-v0": 2000}
    hyperparams = suite.runs("out")[0]["hyperparams"]
    assert hyperparams["cost_limit"] == 10.0 and hyperparams["n_epochs"] == 2  # the config's own wins
    assert suite.budget_text() == "1,000 on SafeToySpeed-v0, 2,000 on SafeToySpeedDiscrete-v0"
    assert {run["hyperparams"]["n_timesteps"] for run in suite.runs("out", n_timesteps=500)} == {500}
    assert suite.select(envs=["SafeToySpeed-v0"]).budget("SafeToySpeed-v0") == 1000
    with pytest.raises(ConfigError, match=r"no budget for \['SafeToySpeedDiscrete-v0'\]"):
        BenchmarkSuite.from_dict({**BASE, "n_timesteps": {"SafeToySpeed-v0": 1000}}, name="t")


def test_peers_figures_are_read_and_checked():
    peers = {
        "name": "FSRL",
        "what": "training return",
        "figures": {"SafeToySpeed-v0": {"source": "repo, file, 1k steps", "values": {"PPOLag": 50, "P2BPO": [60, 9.5]}}},
    }
    suite = BenchmarkSuite.from_dict({**BASE, "peers": peers}, name="t")
    assert suite.peers.value("SafeToySpeed-v0", "PPOLag") == (50.0, None)
    assert suite.peers.value("SafeToySpeed-v0", "P2BPO") == (60.0, 9.5)
    assert suite.peers.value("SafeToySpeedDiscrete-v0", "P2BPO") is None
    assert suite.peers.source("SafeToySpeed-v0") == "repo, file, 1k steps"
    bad_label = {**peers, "figures": {"SafeToySpeed-v0": {"source": "s", "values": {"CPO": 1}}}}
    with pytest.raises(ConfigError, match=r"peers.figures names \['CPO'\], which the suite does not run"):
        BenchmarkSuite.from_dict({**BASE, "peers": bad_label}, name="t")
    no_source = {**peers, "figures": {"SafeToySpeed-v0": {"values": {"PPOLag": 1}}}}
    with pytest.raises(ConfigError, match="must have a source"):
        BenchmarkSuite.from_dict({**BASE, "peers": no_source}, name="t")
    bad_value = {**peers, "figures": {"SafeToySpeed-v0": {"source": "s", "values": {"PPOLag": "high"}}}}
    with pytest.raises(ConfigError, match=r"values.PPOLag must be a return or \[return, cost\]"):
        BenchmarkSuite.from_dict({**BASE, "peers": bad_value}, name="t")


def test_packaged_suites_read_their_config_sets():
    """Suite ``paper`` runs the paper config set (the appendix profile); suite ``fsrl`` the tuned default set at
    FSRL's limit 10 and budgets, with FSRL's figures beside."""
    paper = BenchmarkSuite.load("paper")
    run = next(r for r in paper.runs("out") if r["env"] == "SafeBallCircle-v1" and r["label"] == "PPOLag")
    assert run["hyperparams"]["actor_epochs"] == 80 and run["hyperparams"]["cost_limit"] == 25.0
    fsrl = BenchmarkSuite.load("fsrl")
    assert fsrl.budget("SafeBallCircle-v1") == 800_000 and fsrl.budget("SafeCarCircle-v1") == 1_500_000
    assert {r["hyperparams"]["cost_limit"] for r in fsrl.runs("out")} == {10.0}
    assert fsrl.peers.value("SafeBallCircle-v1", "TRPOLag") == (620.0, None)
    assert "FSRL" in fsrl.peers.source("SafeCarCircle-v1") and "1.5M" in fsrl.peers.source("SafeCarCircle-v1")


def test_suite_cost_limit_reaches_safe_algorithms_and_judges_the_others():
    """``cost_limit``: the cost_limit of every algorithm that has one, and the limit an unconstrained baseline
    (SB3's PPO, which takes no cost_limit) is judged against; a config's own ``n_timesteps`` is its budget."""
    data = {
        **BASE,
        "cost_limit": 7.0,
        "configs": [
            {"label": "PPOLag", "algo": "ppo_lag"},
            {"label": "PPO", "algo": "ppo", "n_timesteps": {"SafeToySpeed-v0": 300, "SafeToySpeedDiscrete-v0": 400}},
        ],
    }
    suite = BenchmarkSuite.from_dict(data, name="t")
    runs = {(r["label"], r["env"]): r for r in suite.runs("out")}
    lag, ppo = runs["PPOLag", "SafeToySpeed-v0"], runs["PPO", "SafeToySpeedDiscrete-v0"]
    assert lag["hyperparams"]["cost_limit"] == 7.0 and "baseline_cost_limit" not in lag
    assert "cost_limit" not in ppo["hyperparams"] and ppo["baseline_cost_limit"] == 7.0
    assert (lag["hyperparams"]["n_timesteps"], ppo["hyperparams"]["n_timesteps"]) == (1000, 400)
    assert suite.budget_text() == "1,000 (PPO 300, 400)"
    assert suite.select(labels=["PPO"]).cost_limit == 7.0
    with pytest.raises(ConfigError, match=r"cost_limit must be a number >= 0"):
        BenchmarkSuite.from_dict({**data, "cost_limit": "ten"}, name="t")
    with pytest.raises(ConfigError, match=r"PPO's n_timesteps must be a positive number or map every env to one"):
        BenchmarkSuite.from_dict({**data, "configs": [{"label": "PPO", "algo": "ppo", "n_timesteps": 0}]}, name="t")
    # a budget under hyperparams used to be replaced by the suite's without a word (test_benchmark's Ctrl-C test ran
    # its 2M-step config for the suite's 1 000 steps)
    long = {"label": "Long", "algo": "ppo_lag", "hyperparams": {"n_timesteps": 2000000}}
    with pytest.raises(ConfigError, match=r"configs\[0\] \(Long\) hyperparams set n_timesteps=2000000, which the suite"):
        BenchmarkSuite.from_dict({**data, "configs": [long]}, name="t")
    with pytest.raises(ConfigError, match=r"the suite's hyperparams set n_timesteps=5, .*the config key n_timesteps"):
        BenchmarkSuite.from_dict({**data, "hyperparams": {"n_timesteps": 5}}, name="t")


def test_robotics_suite_runs_sac_her_beside_the_ppo_loop():
    """Suite ``robotics``: SB3's SAC with a HerReplayBuffer on its own budget, judged at the suite's limit, beside
    the PPO loop's safe algorithms (MultiInputPolicy, cost limit 10)."""
    from stable_baselines3 import HerReplayBuffer

    from sb3_safe.config.build import process_hyperparams

    suite = BenchmarkSuite.load("robotics")
    runs = {r["label"]: r for r in suite.runs("out") if r["seed"] == 0}
    assert set(runs) == {"PPO", "SAC-HER", "PPOLag", "P2BPO", "SACLag-HER"}
    sac = runs["SAC-HER"]
    assert sac["hyperparams"]["n_timesteps"] == 100_000 and sac["baseline_cost_limit"] == 10.0
    assert {runs[label]["hyperparams"]["cost_limit"] for label in ("PPO", "PPOLag", "P2BPO", "SACLag-HER")} == {10.0}
    sac_lag = process_hyperparams("sac_lag", sac["env"], dict(runs["SACLag-HER"]["hyperparams"]), "robotics SACLag-HER")
    assert sac_lag.algo_kwargs["replay_buffer_class"] is HerReplayBuffer and sac_lag.n_timesteps == 100_000
    config = process_hyperparams("sac", sac["env"], dict(sac["hyperparams"]), "robotics SAC-HER")
    assert config.algo_kwargs["replay_buffer_class"] is HerReplayBuffer
    assert config.algo_kwargs["replay_buffer_kwargs"] == {"n_sampled_goal": 4, "goal_selection_strategy": "future"}
