"""The speed figures of the robotics tasks in benchmarks/README.md are the committed measurement
(benchmarks/results/robotics_speed.json, written by benchmarks/robotics_speed.py), and meet the issue's target."""

import importlib.util
import sys
import json
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
RECORD = json.loads((ROOT / "benchmarks" / "results" / "robotics_speed.json").read_text())


def _script():
    spec = importlib.util.spec_from_file_location("robotics_speed", ROOT / "benchmarks" / "robotics_speed.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up while being defined
    spec.loader.exec_module(module)
    return module


def test_readme_table_is_the_committed_measurement():
    script = _script()
    readme = (ROOT / "benchmarks" / "README.md").read_text()
    section = readme.split("## gymnasium-robotics tasks against their base envs (robotics_speed.py)")[1].split("\n## ")[0]
    assert "\n".join(script.table(RECORD["results"])) in section
    assert script.setting_line(RECORD["setting"]) in section
    assert [r["label"] for r in RECORD["results"]] == [c.label for c in script.CASES]


def test_default_observation_meets_the_target():
    """At most 1.3x the base env's time per step with the default hazard observation (the lidar option is slower
    and reported as such)."""
    for r in RECORD["results"]:
        if "lidar" not in r["label"]:
            assert r["ratio"] <= 1.3, r
