"""The committed TRPO marathon results (benchmarks/results/marathon_hopper_trpo): the table is recomputed from the
committed per-run evaluation files, and the runs meet the budget of the benchmark (issue 15). No training."""

import functools
import json
import os

import numpy as np
import pandas as pd
import pytest

from sb3_safe.selection import aggregate_checkpoints, paper_table, select_checkpoints

RESULTS = os.path.join(os.path.dirname(__file__), "..", "..", "benchmarks", "results", "marathon_hopper_trpo")
RULES = ("Last", "BestSteps", "BestSpeed", "BestDistance")

pytestmark = pytest.mark.skipif(not os.path.exists(os.path.join(RESULTS, "config.json")), reason="no committed results")


def load(name):
    with open(os.path.join(RESULTS, name)) as fh:
        return json.load(fh)


def complete_runs():
    """Run names with both per-run files (evaluation episodes and training record)."""
    config = load("config.json")
    names = [f"{m}_s{s}" for s in config["train_seeds"] for m in config["methods"]]
    return [
        n
        for n in names
        if all(os.path.exists(os.path.join(RESULTS, "selection", n, f)) for f in ("episodes.csv", "training.json"))
    ]


@functools.cache
def recomputed():
    episodes = pd.concat(
        [pd.read_csv(os.path.join(RESULTS, "selection", n, "episodes.csv")) for n in complete_runs()], ignore_index=True
    )
    checkpoints = aggregate_checkpoints(episodes, "product_of_means")
    selection = select_checkpoints(checkpoints, 20)
    return episodes, checkpoints, selection


def test_table_is_recomputed_from_the_per_run_files():
    _, _, selection = recomputed()
    table = paper_table(selection)
    committed = pd.read_csv(os.path.join(RESULTS, "table.csv"))
    assert list(committed["metric"]) == list(table["metric"]) and list(committed["method"]) == list(table["method"])
    assert list(committed["n_runs"]) == list(table["n_runs"])
    for rule in RULES:
        for stat in ("median", "min", "max"):
            column = f"{rule}_{stat}"
            np.testing.assert_allclose(committed[column], table[column], rtol=1e-9, err_msg=column)
    # the Markdown table of the README is the same table
    with open(os.path.join(RESULTS, "table.md")) as fh:
        text = fh.read()
    for _, row in table[table["metric"] == "Distance"].iterrows():
        assert f"| Distance | {row['method']} | {row['n_runs']} | {row['Last_median']:,.0f} (" in text


def test_per_run_table_matches_the_per_run_selection():
    _, _, selection = recomputed()
    per_run = pd.read_csv(os.path.join(RESULTS, "per_run.csv")).set_index("run")
    assert sorted(per_run.index) == sorted(selection)
    for name, run in selection.items():
        assert run["complete"], f"{name} misses checkpoints {run['missing']}"
        for rule in RULES:
            assert per_run.loc[name, f"{rule}_checkpoint"] == run["rules"][rule]["checkpoint"]
            assert per_run.loc[name, f"{rule}_Distance"] == pytest.approx(run["rules"][rule]["Distance"], rel=1e-9)
        with open(os.path.join(RESULTS, "selection", name, "training.json")) as fh:
            record = json.load(fh)
        assert per_run.loc[name, "num_timesteps"] == record["num_timesteps"]
        assert per_run.loc[name, "final_limit"] == record["final_limit"]


def test_every_checkpoint_is_evaluated_on_the_configured_seeds():
    config = load("config.json")
    episodes, _, _ = recomputed()
    seeds = config["evaluation"]["seeds"]
    assert len(seeds) >= 10 and config["evaluation"]["eval_limit"] is None
    for name, group in episodes.groupby("run"):
        assert sorted(group["checkpoint"].unique()) == list(range(1, 21)), name
        assert all(sorted(g["seed"]) == seeds for _, g in group.groupby("checkpoint")), name
        assert (group["steps"] <= config["evaluation"]["safety_cap"]).all()
        assert (group["capped"] == (group["steps"] == config["evaluation"]["safety_cap"])).all()


def test_committed_results_meet_the_budget():
    """Issue 15: >= 3M env steps per run, 3 training seeds per method, equal steps for the three methods."""
    config = load("config.json")
    assert config["timesteps_per_run"] >= 3_000_000
    assert sorted(config["methods"]) == ["baseline", "dynamic", "static"]
    runs = complete_runs()
    for method in config["methods"]:
        done = [n for n in runs if n.startswith(f"{method}_s")]
        assert len(done) >= 3, f"{method}: only {done} finished"
    steps = {}
    for name in runs:
        with open(os.path.join(RESULTS, "selection", name, "training.json")) as fh:
            steps[name] = json.load(fh)["num_timesteps"]
    assert min(steps.values()) >= config["timesteps_per_run"]
    # equal budgets: every run stops within one batch (at most capacity x n_envs steps) after the same target
    assert max(steps.values()) - config["timesteps_per_run"] <= config["capacity_steps_per_env"] * config["n_envs"]
