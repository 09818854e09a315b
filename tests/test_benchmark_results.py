"""The committed learning-benchmark results, from the raw per-run files up (issue 28): no training.

- every run's ``result.json`` training figures are recomputed from its ``episodes.csv.gz``, and every row of its
  ``progress.csv`` agrees with the episodes (the rollout means are the last 100 episodes' at that step);
- the evaluated figures are recomputed from ``eval_episodes.csv`` where a run stored it (the committed runs predate
  it: they take ``result.json``'s, and the table says so);
- ``table.csv``, ``runs.csv`` and ``comparisons.csv`` are recomputed from the per-run files, ``table.md`` from the
  CSV files, and every table of ``benchmarks/README.md`` and ``docs/`` from the CSV files, cell by cell;
- the raw files are the ones the tables were made from (``files.sha256``).
"""

import json
import math
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from sb3_safe.benchmarking.markdown import config_table, report_markdown, runs_table_markdown
from sb3_safe.benchmarking.report import (
    COMPARISON_COLUMNS,
    RUN_COLUMNS,
    TABLE_COLUMNS,
    benchmark_table,
    comparison_table,
    constraint_views,
    run_statistics,
    runs_table,
)
from sb3_safe.benchmarking.digests import verify_digests
from sb3_safe.benchmarking.peers import read_training_episodes, time_to_target
from sb3_safe.benchmarking.suite import PeerFigures
from sb3_safe.sweep.runner import read_eval_episodes, training_summary
from tests.tables import compare_tables, markdown_tables

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = sorted(p.parent for p in (ROOT / "benchmarks" / "results" / "learning").glob("*/table.csv"))
RUNS = sorted(p.parent for folder in FOLDERS for p in (folder / "runs").glob("*/*/seed_*/result.json"))


def _rows(folder):
    rows = []
    for result_file in sorted((folder / "runs").glob("*/*/seed_*/result.json")):
        result = json.loads(result_file.read_text())
        # a run with k constraints is k rows, one per constraint ("<env> · cost <i>"), as the report views it
        for view, episodes in constraint_views(result, read_eval_episodes(result_file.parent)):
            rows.append({**view, **run_statistics(view, episodes), "label": result_file.parent.parent.name})
    # a run of the suite that did not finish (no result.json committed) is a "missing" row, as the report counts it
    suite = json.loads((folder / "suite.json").read_text())
    done = {(r["env"], r["label"], r["seed"]) for r in rows}
    table_envs = dict.fromkeys(pd.read_csv(folder / "table.csv")["env"])
    for env in [e for e in table_envs if e.split(" · cost ")[0] in suite["envs"]]:
        for config in suite["configs"]:
            for seed in suite["seeds"]:
                if (env, config["label"], seed) not in done:
                    rows.append({"env": env, "label": config["label"], "algo": config["algo"], "seed": seed,
                                 "status": "missing"})  # fmt: skip
    # the suite's order (table.csv's), seed by seed, as the report writes them
    order = pd.read_csv(folder / "table.csv")[["env", "label"]].apply(tuple, axis=1).tolist()
    return sorted(rows, key=lambda r: (r["seed"], order.index((r["env"], r["label"]))))


def _assert_frames_equal(committed, recomputed, columns, key):
    assert list(committed.columns) == list(columns)
    assert len(committed) == len(recomputed)
    for i in range(len(committed)):
        for column in columns:
            a, b = committed.iloc[i][column], recomputed.iloc[i][column]
            where = (tuple(committed.iloc[i][k] for k in key), column)
            if isinstance(b, (bool, np.bool_)) or isinstance(a, str) or isinstance(b, str):
                assert (a == b) or (pd.isna(a) and pd.isna(b)), where
            else:
                assert float(a) == pytest.approx(float(b), rel=1e-9, abs=1e-12, nan_ok=True), where


RECOVERY = ROOT / "benchmarks" / "results" / "lagrangian_recovery"


# the id names the benchmark folder (learning/paper/..., learning/fsrl/...: both hold SafeBallCircle-v1 P2BPO-R1 seed 0)
@pytest.mark.parametrize("run", [*RUNS, RECOVERY], ids=lambda p: p.relative_to(ROOT / "benchmarks" / "results").as_posix())
def test_result_json_is_its_episodes_and_progress(run):
    """``result.json``'s training figures are those of its ``episodes.csv.gz``, and every iteration of its
    ``progress.csv`` logged the mean of the last 100 of those episodes (return, cost, length); the input run of
    lagrangian_recovery.py too, whose evaluation episodes are stored."""
    result = json.loads((run / "result.json").read_text())
    episodes = pd.read_csv(run / "episodes.csv.gz")
    constraints = result.get("constraints")  # k constraints: one figure set each, episodes.csv's cost_<i>
    if constraints is None:
        summary = training_summary(run / "episodes.csv.gz", result["cost_limit"])
        for key, value in summary.items():
            assert result[key] == pytest.approx(value, rel=1e-12), key
    else:
        for index, figures in enumerate(constraints):
            summary = training_summary(run / "episodes.csv.gz", figures["cost_limit"], cost_column=f"cost_{index}")
            assert result["train_return"] == pytest.approx(summary["train_return"], rel=1e-12)
            for key in ("train_cost", "train_violation"):
                assert figures[key] == pytest.approx(summary[key], rel=1e-12), (index, key)
    progress = pd.read_csv(run / "progress.csv")
    # an on-policy run logs after every rollout, its last row at the end; SB3's off-policy ones every few episodes
    off_policy = "time/episodes" in progress and "time/iterations" not in progress
    last = progress["time/total_timesteps"].iloc[-1]
    assert last <= result["n_timesteps"] if off_policy else last == result["n_timesteps"]
    assert (np.diff(episodes["timesteps"]) >= 0).all() and episodes["timesteps"].iloc[-1] <= result["n_timesteps"]
    assert episodes["length"].sum() <= result["n_timesteps"]
    for _, row in progress.iterrows():
        window = episodes[episodes["timesteps"] <= row["time/total_timesteps"]].tail(100)
        costs = [("rollout/ep_cost_mean", "cost")] if constraints is None else [
            (f"rollout/ep_cost_mean_{i}", f"cost_{i}") for i in range(len(constraints))
        ]  # fmt: skip
        for column, field in (
            ("rollout/ep_rew_mean", "return"),
            *costs,  # not logged by SB3's own off-policy algorithms
            ("rollout/ep_len_mean", "length"),
        ):
            if column in progress or not off_policy:
                at = row["time/total_timesteps"]
                assert window[field].mean() == pytest.approx(row[column], rel=1e-6, abs=1e-9), (at, column)
    config = json.loads((run / "config.json").read_text())
    label = "PPOLag" if run == RECOVERY else run.parent.name
    assert (config["env"], config["seed"], config["override"]) == (result["env"], result["seed"], label)
    stats = run_statistics(result, read_eval_episodes(run)) if constraints is None else {"eval_episodes_stored": True}
    if stats["eval_episodes_stored"]:  # runs made since eval_episodes.csv exists: every evaluated figure recomputed
        for view, evaluation in constraint_views(result, read_eval_episodes(run)):
            for mode in ("stochastic", "deterministic"):
                for quantity in ("return", "cost"):
                    values = evaluation.loc[evaluation["mode"] == mode, quantity]
                    assert view[f"{quantity}_{mode}"] == pytest.approx(values.mean(), rel=1e-12)
                    assert view[f"{quantity}_{mode}_std"] == pytest.approx(values.std(ddof=0), rel=1e-12)
    else:  # the committed runs: their per-run standard error is result.json's std (ddof 0) over sqrt(n - 1)
        n = result["eval_episodes"]
        assert stats["cost_stochastic_se"] == pytest.approx(result["cost_stochastic_std"] / math.sqrt(n - 1))


@pytest.mark.parametrize("folder", FOLDERS, ids=lambda p: p.name)
def test_committed_csv_tables_are_their_runs(folder):
    """``table.csv``, ``runs.csv`` and ``comparisons.csv`` equal the tables recomputed from the per-run files."""
    rows = _rows(folder)
    reference = json.loads((folder / "suite.json").read_text()).get("reference")
    table = pd.read_csv(folder / "table.csv")
    recomputed_table, recomputed_runs = benchmark_table(rows, reference), runs_table(rows)
    # the goal tasks' success columns follow the fixed ones (only in a folder whose runs report is_success)
    assert list(recomputed_table.columns[: len(TABLE_COLUMNS)]) == TABLE_COLUMNS
    assert list(recomputed_runs.columns[: len(RUN_COLUMNS)]) == RUN_COLUMNS
    _assert_frames_equal(table, recomputed_table, list(recomputed_table.columns), ("env", "label"))
    _assert_frames_equal(
        pd.read_csv(folder / "runs.csv"), recomputed_runs, list(recomputed_runs.columns), ("env", "label", "seed")
    )
    _assert_frames_equal(
        pd.read_csv(folder / "comparisons.csv"), comparison_table(rows), COMPARISON_COLUMNS, ("env", "a", "b", "metric")
    )


@pytest.mark.parametrize("folder", FOLDERS, ids=lambda p: p.name)
def test_committed_table_md_is_its_csv(folder):
    """Every table of ``table.md`` is the rendering of the CSV files, cell by cell, and its notes state the
    statistics and where the evaluated figures come from."""
    table, runs = pd.read_csv(folder / "table.csv"), pd.read_csv(folder / "runs.csv")
    comparisons = pd.read_csv(folder / "comparisons.csv")
    suite = json.loads((folder / "suite.json").read_text())
    text = (folder / "table.md").read_text()
    beside, peers = _peers(folder, suite)
    expected = report_markdown(table, runs, comparisons, "", [], suite.get("reference"), beside, peers)
    notes, body = expected.split("\n## ", 1)
    assert all(line in text for line in notes.splitlines() if line.startswith("**")), "the statistics notes"
    compare_tables(markdown_tables(text), markdown_tables("## " + body), "table.md")
    assert text.split("\n## ", 1)[1] == body  # and nothing else differs


def _peers(folder, suite):
    """The committed ``peers.csv`` and the suite's peer figures (suite.json), or (None, None) without them."""
    if not (folder / "peers.csv").is_file():
        return None, None
    return pd.read_csv(folder / "peers.csv"), PeerFigures.from_dict(suite["peers"], str(folder / "suite.json"))


@pytest.mark.parametrize("folder", [f for f in FOLDERS if (f / "peers.csv").is_file()], ids=lambda p: p.name)
def test_committed_peers_csv_is_its_runs(folder):
    """``peers.csv``: every run's steps to the peer's figure recomputed from its training episodes, its training
    window and speed from its result.json, the figure from the suite's peers block."""
    suite = json.loads((folder / "suite.json").read_text())
    committed, peers = _peers(folder, suite)
    assert len(committed)
    for _, row in committed.iterrows():
        run = folder / "runs" / row["env"] / row["label"] / f"seed_{int(row['seed'])}"
        result = json.loads((run / "result.json").read_text())
        figure = peers.value(row["env"], row["label"])
        assert figure is not None and row["peer_return"] == figure[0] and row["peer"] == peers.name
        steps = time_to_target(read_training_episodes(run / "episodes.csv"), figure[0], result["cost_limit"])
        assert (steps is None and math.isnan(row["steps_to_peer"])) or row["steps_to_peer"] == steps
        assert row["train_return"] == pytest.approx(result["train_return"]) and row["cost_limit"] == result["cost_limit"]
        if steps is not None:
            assert row["minutes_to_peer"] == pytest.approx(steps / result["steps_per_second"] / 60)
    labels = {(r["env"], r["label"]) for r in _rows(folder) if r.get("status") == "done"}
    with_figures = {(env, label) for env, label in labels if peers.value(env, label) is not None}
    assert set(zip(committed["env"], committed["label"], strict=True)) == with_figures


def test_readme_learning_tables_are_the_csv():
    """The configuration and per-run tables of ``benchmarks/README.md`` are the rendering of ``table.csv`` and
    ``runs.csv``, cell by cell (the comparison tables are checked by tests/test_readings.py's rendering)."""
    folder = ROOT / "benchmarks" / "results" / "learning" / "paper"
    table, runs = pd.read_csv(folder / "table.csv"), pd.read_csv(folder / "runs.csv")
    readme = (ROOT / "benchmarks" / "README.md").read_text()
    for env in table["env"].unique():
        section = readme.split(f"### {env}\n", 1)[1].split("\n### ", 1)[0]
        found = markdown_tables(section)
        expected = markdown_tables("\n".join(config_table(table[table["env"] == env], "PPO")))
        expected += markdown_tables("\n".join(runs_table_markdown(runs[runs["env"] == env])))
        compare_tables(found[:2], expected, f"benchmarks/README.md, {env}")


@pytest.mark.parametrize("folder", [*FOLDERS, RECOVERY], ids=lambda p: p.name)
def test_raw_files_are_the_ones_the_tables_were_made_from(folder):
    """``files.sha256`` lists every raw per-run file; a file changed after the export fails here (the tables'
    recomputation catches the changes that move a figure, this one also those that do not)."""
    assert not verify_digests(folder), verify_digests(folder)


def test_a_changed_number_is_caught(tmp_path):
    """The guards themselves: a number changed in a copy of the committed results fails them."""
    import shutil

    folder = FOLDERS[0]
    copy = tmp_path / folder.name
    shutil.copytree(folder, copy)
    text = (copy / "table.md").read_text()
    cell = re.search(r"\| (\d+\.\d) ± ", text.split("\n## ", 1)[1]).group(1)
    (copy / "table.md").write_text(text.replace(f"| {cell} ± ", f"| {float(cell) + 100:.1f} ± ", 1))
    with pytest.raises(AssertionError):
        test_committed_table_md_is_its_csv(copy)
    progress = next((copy / "runs").glob("*/*/seed_0/progress.csv"))
    lines = progress.read_text().splitlines()
    lines[10] = re.sub(r"(\d)(?=,)", lambda m: str((int(m.group(1)) + 1) % 10), lines[10], count=1)
    progress.write_text("\n".join(lines) + "\n")
    assert verify_digests(copy), "an edited progress.csv passed the digests"


def _section(heading):
    readme = (ROOT / "benchmarks" / "README.md").read_text()
    return readme.split(heading, 1)[1].split("\n## ", 1)[0]


def _json(name):
    return json.loads((ROOT / "benchmarks" / "results" / name).read_text())


def test_speed_tables_are_their_json():
    """The overhead and profile tables of benchmarks/README.md are their scripts' committed JSON output, cell by
    cell (each paired ratio is the run's CPU time over its reference's)."""
    data = _json("overhead.json")
    rows = markdown_tables(_section("## Overhead against SB3 PPO"))[0][1:]
    assert [r[0] for r in rows] == list(data["runs"])
    for algo, cpu, wall, paired in rows:
        ratios = [run["cpu"] / run["ppo_cpu"] for run in data["runs"][algo]]
        assert (cpu, wall) == (f"{data['ratios'][algo]['cpu_ratio']:.3f}", f"{data['ratios'][algo]['wall_ratio']:.3f}")
        assert paired == ", ".join(f"{r:.3f}" for r in ratios) and np.median(ratios) == pytest.approx(
            data["ratios"][algo]["cpu_ratio"]
        )
    data = _json("overhead_trust_region.json")
    rows = markdown_tables(_section("## CPO and PCPO against sb3-contrib's TRPO"))[0][1:]
    for algo, cpu, wall, paired, earlier in rows:
        ratios = data["run3"]["ratios"][algo]
        assert (cpu, wall) == (f"{ratios['cpu_ratio']:.3f}", f"{ratios['wall_ratio']:.3f}")
        assert paired == ", ".join(f"{r['cpu'] / r['ppo_cpu']:.3f}" for r in data["run3"]["runs"][algo])
        assert earlier == ", ".join(f"{data[run]['ratios'][algo]['cpu_ratio']:.3f}" for run in ("run1", "run2"))
    rows = markdown_tables(_section("## The paper profile before and after the faithful loop"))[0][1:]
    for row, name in zip(rows, ("profile_speed.json", "profile_speed_10envs.json"), strict=True):
        runs = _json(name)["runs"]
        before = [r["before"]["steps"] / r["before"]["cpu"] for r in runs]
        after = [r["after"]["steps"] / r["after"]["cpu"] for r in runs]
        ratio = np.median([a / b for a, b in zip(after, before, strict=True)])
        assert f"`results/{name}`" in row[0]
        assert row[1:] == [f"{np.median(before):,.0f}", f"{np.median(after):,.0f}", f"{ratio:.2f}"]
    # env_speed.py's output was never committed: its section says so instead of pretending its tables are checked
    assert "output was not committed" in _section("## Environment speed")


def test_lagrangian_recovery_output():
    """benchmarks/lagrangian_recovery.py's committed output: both normalisations, continued from the committed
    model's λ (its last logged value in progress.csv is the λ of the update before the last)."""
    data = json.loads((ROOT / "benchmarks" / "results" / "lagrangian_recovery.json").read_text())
    assert data["command"].startswith(
        "python benchmarks/lagrangian_recovery.py benchmarks/results/lagrangian_recovery/model.zip"
    )
    assert [r["cost_adv_norm"] for r in data["results"]] == ["standardize", "center"]
    assert data["results"][0]["lambda_start"] == data["results"][1]["lambda_start"] > 1
    assert all(r["n_episodes_averaged"] == 100 for r in data["results"])


def test_speed_readings_are_their_json():
    """The figures the overhead and profile readings quote from their JSON files: the pooled paired ratios, the
    reference's own CPU times and the profile's gains."""
    overhead = _section("## Overhead against SB3 PPO")
    data = _json("overhead.json")
    ratios = [r["cpu"] / r["ppo_cpu"] for runs in data["runs"].values() for r in runs]
    ppo = [r["ppo_cpu"] for runs in data["runs"].values() for r in runs]
    assert (
        f"All {len(ratios)} pairs pooled: median {np.median(ratios):.3f} (range {min(ratios):.2f}–{max(ratios):.2f}). "
        f"PPO's own runs took {min(ppo):.1f}–{max(ppo):.1f} s of CPU" in overhead
    )
    trust = " ".join(_section("## CPO and PCPO against sb3-contrib's TRPO").split())
    data = _json("overhead_trust_region.json")
    pooled = {
        a: [r["cpu"] / r["ppo_cpu"] for run in ("run1", "run2", "run3") for r in data[run]["runs"][a]] for a in ("CPO", "PCPO")
    }
    cpo, pcpo = pooled["CPO"], pooled["PCPO"]
    assert (
        f"All {len(cpo)} pairs of each pooled (three runs): CPO median {np.median(cpo):.2f} (range {min(cpo):.2f}–"
        f"{max(cpo):.2f}), PCPO {np.median(pcpo):.2f} ({min(pcpo):.2f}–{max(pcpo):.2f})" in trust
    )
    trpo = [r["ppo_cpu"] for runs in data["run3"]["runs"].values() for r in runs]
    assert f"TRPO's own runs took {min(trpo):.1f}–{max(trpo):.1f} s of CPU" in trust
    profile = " ".join(_section("## The paper profile before and after the faithful loop").split())
    gains = []
    for name in ("profile_speed.json", "profile_speed_10envs.json"):
        runs = _json(name)["runs"]
        gains.append(
            np.median([(r["after"]["steps"] / r["after"]["cpu"]) / (r["before"]["steps"] / r["before"]["cpu"]) for r in runs])
        )
    assert f"gains {100 * (gains[0] - 1):.0f} %" in profile and f"gains {100 * (gains[1] - 1):.0f} %" in profile


def test_off_policy_speed_figures_are_their_json():
    """benchmarks/README.md's off-policy overhead table is overhead.py's committed output, cell by cell, and the
    SACLag steps/s on SafeBallCircle-v1 is the committed run's."""
    data = _json("overhead_off_policy.json")
    section = _section("## SACLag, TD3Lag and DDPGLag against SB3's SAC, TD3 and DDPG")
    rows = markdown_tables(section)[0][1:]
    assert [r[0] for r in rows] == list(data["runs"])
    for algo, reference, cpu, wall, paired in rows:
        ratios = [run["cpu"] / run["ppo_cpu"] for run in data["runs"][algo]]
        assert reference == data["ratios"][algo]["reference"]
        assert (cpu, wall) == (f"{data['ratios'][algo]['cpu_ratio']:.3f}", f"{data['ratios'][algo]['wall_ratio']:.3f}")
        assert paired == ", ".join(f"{r:.3f}" for r in ratios)
    speed = _json("sac_lag_speed.json")
    assert f"{speed['steady_steps_per_second']:.1f} env steps/s" in section
    one_head = _json("overhead_off_policy_1qc.json")
    rows = markdown_tables(section)[1][1:]
    assert [r[0] for r in rows] == list(one_head["runs"]) == ["TD3Lag", "TD3Lag-1Qc", "SACLag-1Qc"]
    for algo, reference, cpu, wall, paired in rows:
        ratios = [run["cpu"] / run["ppo_cpu"] for run in one_head["runs"][algo]]
        summary = one_head["ratios"][algo]
        assert (reference, cpu, wall) == (summary["reference"], f"{summary['cpu_ratio']:.3f}", f"{summary['wall_ratio']:.3f}")
        assert paired == ", ".join(f"{r:.3f}" for r in ratios)
    # the reading's verdicts against the 1.25 target
    assert one_head["ratios"]["TD3Lag"]["cpu_ratio"] > 1.25 >= one_head["ratios"]["TD3Lag-1Qc"]["cpu_ratio"]
    assert one_head["ratios"]["SACLag-1Qc"]["cpu_ratio"] <= 1.25
