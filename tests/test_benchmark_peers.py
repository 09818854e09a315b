"""A suite's peer figures beside ours (issue 21): the time to reach a figure and the report's section."""

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from sb3_safe.benchmarking.peers import read_training_episodes, time_to_target
from sb3_safe.benchmarking.report import collect_rows, write_report
from sb3_safe.benchmarking.suite import BenchmarkSuite, PeerFigures

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "benchmarks" / "results" / "learning" / "paper"


def _episodes(returns, costs, steps_per_episode=200):
    n = len(returns)
    return pd.DataFrame(
        {"timesteps": np.arange(1, n + 1) * steps_per_episode, "return": returns, "length": 200, "cost": costs}
    )


def _brute_force(episodes, target, limit, window):
    for end in range(window, len(episodes) + 1):
        last = episodes.iloc[end - window : end]
        if last["return"].mean() >= target and last["cost"].mean() <= limit:
            return int(episodes["timesteps"].iloc[end - 1])
    return None


def test_time_to_target_is_the_first_full_window_at_the_figure_within_the_limit():
    returns = np.linspace(0.0, 600.0, 400)
    episodes = _episodes(returns, np.full(400, 5.0))
    steps = time_to_target(episodes, 301.0, 10.0, window=100)
    assert steps == _brute_force(episodes, 301.0, 10.0, 100)
    end = steps // 200  # episodes done at that step; the window before it was below the figure
    assert episodes["return"].iloc[end - 100 : end].mean() >= 301.0 > episodes["return"].iloc[end - 101 : end - 1].mean()


def test_time_to_target_waits_for_the_cost():
    rng = np.random.default_rng(0)
    returns = np.full(300, 500.0) + rng.normal(0, 5, 300)
    costs = np.concatenate([np.full(150, 30.0), np.full(150, 2.0)])  # above the limit, then within it
    episodes = _episodes(returns, costs)
    steps = time_to_target(episodes, 450.0, 10.0, window=100)
    assert steps == _brute_force(episodes, 450.0, 10.0, 100)
    assert steps > 150 * 200  # not before the cost came down
    assert time_to_target(episodes, 450.0, 1.0, window=100) is None  # the cost never within 1
    assert time_to_target(episodes, 600.0, 10.0, window=100) is None  # the return never at 600
    assert time_to_target(episodes.iloc[:50], 0.0, 100.0, window=100) is None  # never a full window


def _ppo_specs():
    runs = sorted((PAPER / "runs" / "SafeBallCircle-v1" / "PPO").glob("seed_*"))
    specs = []
    for run in runs:
        config = json.loads((run / "config.json").read_text())
        specs.append({**config, "label": "PPO", "run_dir": str(run)})
    return specs


def test_report_writes_peers_csv_and_the_section(tmp_path):
    specs = _ppo_specs()
    assert len(specs) == 3
    peers = PeerFigures(
        name="PeerLib",
        what="the training return at the budget",
        figures={"SafeBallCircle-v1": {"source": "peer/repo, docs/curve.png", "values": {"PPO": (250.0, None)}}},
    )
    write_report(specs, tmp_path, "t", [], curves=False, peers=peers)
    beside = pd.read_csv(tmp_path / "peers.csv")
    assert list(beside["seed"]) == [s["seed"] for s in specs]
    rows = collect_rows(specs)
    for spec, row, (_, got) in zip(specs, rows, beside.iterrows(), strict=True):
        episodes = read_training_episodes(Path(spec["run_dir"]) / "episodes.csv")
        expected = _brute_force(episodes, 250.0, float(row["cost_limit"]), 100)
        assert (expected is None and np.isnan(got["steps_to_peer"])) or got["steps_to_peer"] == expected
        assert got["train_return"] == pytest.approx(row["train_return"])
        if expected is not None:
            assert got["minutes_to_peer"] == pytest.approx(expected / row["steps_per_second"] / 60)
    text = (tmp_path / "table.md").read_text()
    section = text.split("### SafeBallCircle-v1: beside PeerLib", 1)[1]
    assert "Source: peer/repo, docs/curve.png" in section
    reached = int(beside["steps_to_peer"].notna().sum())
    line = next(line for line in section.splitlines() if line.startswith("| PPO |"))
    assert "| 250 |" in line and f"| {reached}/3 |" in line


def test_a_peer_figure_with_its_cost_gets_a_cost_column(tmp_path):
    """OmniSafe publishes a return and a cost to two decimals: both are shown as published (FSRL's curve figures,
    a return to the unit, keep the one column the test above reads)."""
    peers = PeerFigures(
        name="OmniSafe",
        what="the return and cost after 1e7 steps",
        figures={"SafeBallCircle-v1": {"source": "omni/repo, README.md", "values": {"PPO": (12.96, 25.8)}}},
    )
    write_report(_ppo_specs(), tmp_path, "t", [], curves=False, peers=peers)
    section = (tmp_path / "table.md").read_text().split("### SafeBallCircle-v1: beside OmniSafe", 1)[1]
    header = next(line for line in section.splitlines() if line.startswith("| algorithm |"))
    assert "| OmniSafe return | OmniSafe cost | our return (train) |" in header
    line = next(line for line in section.splitlines() if line.startswith("| PPO |"))
    assert line.startswith("| PPO | 12.96 | 25.80 |")
    assert pd.read_csv(tmp_path / "peers.csv")["peer_cost"].tolist() == [25.8] * 3


def test_fsrl_suite_names_its_sources_and_labels():
    suite = BenchmarkSuite.load("fsrl")
    assert suite.peers is not None and suite.peers.name == "FSRL"
    labels = [config.label for config in suite.configs]
    for env in suite.envs:
        assert "FSRL" in suite.peers.source(env) or "liuzuxin/FSRL" in suite.peers.source(env)
        assert suite.peers.value(env, "PPOLag") is not None and suite.peers.value(env, "P2BPO-R1") is None
    suite.peers.check(suite.envs, labels, "fsrl")
