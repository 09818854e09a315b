"""The committed record of the tuned-configs issue's acceptance command (benchmarks/results/acceptance/): its figures
are what the committed ``sb3-safe enjoy`` output says."""

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
FOLDER = ROOT / "benchmarks" / "results" / "acceptance"
NAME = "ppo_lag_SafeBallCircle-v1_seed3"


def _record_module():
    spec = importlib.util.spec_from_file_location("acceptance_record", FOLDER / "record.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_record_is_the_committed_evaluation():
    recorded = json.loads((FOLDER / f"{NAME}.json").read_text())
    parsed = _record_module().evaluation((FOLDER / f"{NAME}.enjoy.log").read_text())
    assert {key: recorded[key] for key in parsed} == parsed
    assert recorded["policy"] == "stochastic" and recorded["episodes"] == len(recorded["episode_costs"]) == 20
    assert recorded["cost_mean"] == pytest.approx(np.mean(recorded["episode_costs"]), abs=0.01)
    assert recorded["env_steps"] == 800_000 and "--algo ppo_lag --env SafeBallCircle-v1 -n 800000" in recorded["train_command"]


def test_a_log_without_its_summary_is_refused():
    with pytest.raises(ValueError, match="did the evaluation finish"):
        _record_module().evaluation("Episode Reward: 1.0\nEpisode Cost: 2.0\n")
