"""The committed TRPO marathon results (benchmarks/results/marathon_hopper_trpo), from the raw per-run files up
(issues 15 and 28): every table is recomputed from the committed evaluation episodes (``selection/<run>/
episodes.csv``), ``table.md`` and the README's tables from the CSV files, the raw files are the ones the tables were
made from (``files.sha256``), a committed checkpoint re-evaluated gives its stored episodes, and the runs meet the
budget of the benchmark. No training."""

import functools
import json
import os

import numpy as np
import pandas as pd
import pytest

from sb3_safe.benchmarking.digests import verify_digests
from sb3_safe.selection import (
    aggregate_checkpoints,
    format_comparisons,
    format_paper_table,
    format_statistics_table,
    method_comparisons,
    paper_table,
    select_checkpoints,
    summarize,
)
from tests.tables import compare_tables, markdown_tables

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


def _assert_frames_equal(committed, recomputed, where):
    assert list(committed.columns) == list(recomputed.columns), where
    assert len(committed) == len(recomputed), where
    for column in committed.columns:
        a, b = committed[column], recomputed[column]
        if a.dtype.kind in "fiu" and b.dtype.kind in "fiub":
            np.testing.assert_allclose(a.astype(float), b.astype(float), rtol=1e-9, err_msg=f"{where}: {column}")
        else:
            text = lambda v: ["" if pd.isna(x) else str(x) for x in v]  # noqa: E731
            assert text(a) == text(b), f"{where}: {column}"


def test_table_is_recomputed_from_the_per_run_files():
    """table.csv (medians, min, max, mean, sample std, t-interval) and comparisons.csv (Welch's t-tests) from the
    episodes; table.md from them, cell by cell."""
    _, _, selection = recomputed()
    table = paper_table(selection)
    committed = pd.read_csv(os.path.join(RESULTS, "table.csv"))
    _assert_frames_equal(committed, table, "table.csv")
    comparisons = method_comparisons(selection)
    _assert_frames_equal(pd.read_csv(os.path.join(RESULTS, "comparisons.csv")), comparisons, "comparisons.csv")
    with open(os.path.join(RESULTS, "table.md")) as fh:
        text = fh.read()
    expected = "\n\n".join([format_paper_table(table), format_statistics_table(table), format_comparisons(comparisons)])
    compare_tables(markdown_tables(text), markdown_tables(expected), "table.md")
    assert "sample std (ddof 1)" in text and "Welch's two-sided t-test" in text


def test_per_run_selection_files_are_their_episodes():
    """Each run's checkpoints.csv, selection.json and summary.csv are recomputed from its episodes.csv: every field
    of every evaluation episode enters a checkpoint's mean, so a changed episode number fails here."""
    _, checkpoints, selection = recomputed()
    for name in complete_runs():
        folder = os.path.join(RESULTS, "selection", name)
        mine = checkpoints[checkpoints["run"] == name].reset_index(drop=True)
        committed = pd.read_csv(os.path.join(folder, "checkpoints.csv"))
        _assert_frames_equal(committed, mine.astype({"alias_of": object}).reindex(columns=committed.columns), name)
        with open(os.path.join(folder, "selection.json")) as fh:
            stored = json.load(fh)["runs"][name]
        assert {k: v for k, v in stored.items() if k != "rules"} == {k: v for k, v in selection[name].items() if k != "rules"}
        for rule, picked in selection[name]["rules"].items():
            saved = stored["rules"][rule]
            # the selection files predate `aliases` (which odd checkpoints an even file stands for, 0.2.0)
            assert set(picked) - set(saved) <= {"aliases"} and set(saved) <= set(picked), (name, rule)
            numbers = {k: v for k, v in picked.items() if k in saved and not isinstance(v, (list, dict, str))}
            assert {k: saved[k] for k in numbers} == pytest.approx(numbers, rel=1e-12), (name, rule)
            assert {k: v for k, v in saved.items() if k not in numbers} == {k: picked[k] for k in saved if k not in numbers}
        summary = summarize({name: selection[name]}, n_bootstrap=0)
        _assert_frames_equal(pd.read_csv(os.path.join(folder, "summary.csv")), summary, f"{name} summary.csv")


def test_raw_files_are_the_ones_the_tables_were_made_from():
    assert not verify_digests(RESULTS), verify_digests(RESULTS)


@pytest.mark.slow
def test_a_committed_checkpoint_re_evaluated_gives_its_episodes():
    """baseline_s0's last checkpoint (committed with its VecNormalize statistics) on the 10 evaluation seeds gives
    its stored episodes: the same within float rounding amplified by the contact dynamics (the episodes were
    recorded with MuJoCo 4.0.1; a later MuJoCo moves an episode by a step or two), so within 1 % per episode."""
    import torch

    from sb3_safe.selection import CheckpointSelection

    config = load("config.json")
    torch.set_num_threads(1)
    selection = CheckpointSelection(
        [os.path.join(RESULTS, "runs", "baseline_s0")], env_id=config["env_id"], seeds=config["evaluation"]["seeds"],
        safety_cap=config["evaluation"]["safety_cap"], n_bootstrap=0, progress_bar=False,
    )  # fmt: skip
    with pytest.warns(UserWarning):  # the 18 other checkpoints are not committed
        tasks = [t for t in selection.tasks() if t.checkpoint == 20]
    fresh = selection.evaluate(tasks).sort_values("seed").reset_index(drop=True)
    stored, _, _ = recomputed()
    stored = stored[(stored["run"] == "baseline_s0") & (stored["checkpoint"] == 20)].sort_values("seed").reset_index(drop=True)
    assert list(fresh["seed"]) == list(stored["seed"])
    for column in ("steps", "speed", "distance", "return"):
        np.testing.assert_allclose(fresh[column], stored[column], rtol=0.01, err_msg=column)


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
