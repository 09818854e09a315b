"""The claims of docs/guide/choosing.rst ("Which algorithm should I use?") hold in the committed benchmark table."""

from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
TABLE = pd.read_csv(ROOT / "benchmarks" / "results" / "learning" / "paper" / "table.csv").set_index(["env", "label"])
PAGE = " ".join((ROOT / "docs" / "guide" / "choosing.rst").read_text().split())
CIRCLE, GOAL = "SafeBallCircle-v1", "SafePointGoal1-v0"


def _row(env, label):
    return TABLE.loc[(env, label)]


def test_the_page_describes_the_committed_run():
    assert "3 seeds, 1.02M env steps per run" in PAGE
    assert set(TABLE["n_seeds"]) == {3} and set(TABLE["n_timesteps"]) == {1_020_000}
    assert len(TABLE.loc[CIRCLE]) == 7 and len(TABLE.loc[GOAL]) == 7  # "seven PPO-loop configurations"


def test_p2bpo_claims():
    for label in ("P2BPO-R1", "P2BPO-R2"):  # "met the limit on all three seeds while keeping a real return"
        assert _row(CIRCLE, label)["feasible_fraction"] == 1.0 and _row(CIRCLE, label)["return_ratio_to_reference"] > 0.5
    for label in ("CPPOPID", "IPO"):  # "met it on two of three"
        assert _row(CIRCLE, label)["feasible_fraction"] == 2 / 3
    goal = TABLE.loc[GOAL].drop(index="PPO")
    # "no configuration met the limit on every seed with a positive return"
    assert not ((goal["feasible_fraction"] == 1.0) & (goal["return_stochastic_mean"] > 0)).any()
    positive = goal[goal["return_stochastic_mean"] > 0]
    assert (positive["cost_stochastic_mean"] - 25.0).abs().idxmin() == "P2BPO-R1"


def test_cppopid_and_collapse_claims():
    circle = TABLE.loc[CIRCLE]
    assert circle["train_violation_mean"].idxmin() == "CPPOPID"
    for label in ("PPOLag", "P3O"):  # "met the limit on every seed by collapsing their return to a few per cent"
        assert _row(CIRCLE, label)["feasible_fraction"] == 1.0 and _row(CIRCLE, label)["return_ratio_to_reference"] < 0.1
