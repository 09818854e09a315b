"""``sb3-safe benchmark``: suites, the runs on the sweep runner, and the table recomputed from the per-run files."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from sb3_safe import PPOLag
from sb3_safe.benchmarking import BenchmarkSuite, benchmark_table, packaged_suites, run_benchmark
from sb3_safe.benchmarking.report import constraint_views
from sb3_safe.config import ConfigError

TOY_SUITE = {
    "description": "toy",
    "envs": ["SafeToySpeed-v0", "SafeToySpeedDiscrete-v0"],
    "seeds": 2,
    "n_timesteps": 2000,
    "eval_episodes": 2,
    "reference": "PPO",
    "configs": [
        {"label": "PPO", "algo": "unconstrained_ppo"},
        {"label": "P2BPO-R2", "algo": "p2bpo", "hyperparams": {"barrier_form": "chi_outside"}},
    ],
}


def test_packaged_suites_validate():
    """Both packaged suites name real envs and algorithms, and every run's config validates."""
    assert {"paper", "omnisafe"} <= set(packaged_suites())
    paper = BenchmarkSuite.load("paper")
    assert [c.label for c in paper.configs] == [
        "PPO", "PPOLag", "CPPOPID", "IPO", "P3O", "P2BPO-R1", "P2BPO-R2", "CPO", "PCPO", "FOCOPS"
    ]  # fmt: skip
    assert {"SafeBallCircle-v1", "SafePointGoal1-v0", "SafeAntRun-v0"} <= set(paper.envs) and len(paper.envs) == 7
    r2 = next(c for c in paper.configs if c.label == "P2BPO-R2")
    assert paper.run_hyperparams(r2, "SafePointGoal1-v0")["barrier_form"] == "chi_outside"
    omnisafe = BenchmarkSuite.load("omnisafe")
    assert omnisafe.envs == [
        "SafePointGoal1-v0", "SafeCarGoal1-v0", "SafePointButton1-v0", "SafeCarButton1-v0", "SafeAntVelocity-v1"
    ]  # fmt: skip
    # OmniSafe's Table 2 beside ours (benchmarks/on-policy/README.md): spot values as the issue quotes them
    assert omnisafe.peers is not None and omnisafe.peers.name == "OmniSafe"
    assert omnisafe.peers.value("SafePointGoal1-v0", "PPO") == (25.44, 55.72)
    assert omnisafe.peers.value("SafePointGoal1-v0", "PCPO") == (18.57, 22.98)
    assert omnisafe.peers.value("SafeAntVelocity-v1", "PPOLag") == (3261.87, 12.05)
    assert omnisafe.peers.value("SafePointGoal1-v0", "IPO") is None  # OmniSafe publishes no IPO
    assert all(len(omnisafe.peers.figures[env]["values"]) == 8 for env in omnisafe.envs)
    entry = omnisafe.run_hyperparams(omnisafe.configs[1], "SafePointGoal1-v0")
    # the suite's zoo keys, then PPOLag.omnisafe_profile (tests/test_defaults.py compares it key for key)
    assert set(entry) == {"policy", "n_envs", "normalize", "n_timesteps", *PPOLag.omnisafe_profile}


def test_suite_errors_name_the_problem(tmp_path):
    with pytest.raises(ConfigError, match=r"unknown benchmark suite 'papr'.*Did you mean 'paper'"):
        BenchmarkSuite.load("papr")
    with pytest.raises(ConfigError, match="unknown key 'config'"):
        BenchmarkSuite.from_dict({**TOY_SUITE, "config": []}, "x")
    with pytest.raises(ConfigError, match="reference 'PPO2'"):
        BenchmarkSuite.from_dict({**TOY_SUITE, "reference": "PPO2"}, "x")
    bad = {**TOY_SUITE, "configs": [{"label": "A", "algo": "ppo_lag", "hyperparams": {"multiplier_lrr": 0.1}}]}
    with pytest.raises(ConfigError, match="multiplier_lrr"):
        BenchmarkSuite.from_dict({**bad, "reference": None}, "x")
    with pytest.raises(ConfigError, match="has no env"):
        BenchmarkSuite.from_dict(TOY_SUITE, "x").select(envs=["SafePointGoal1-v0"])


def test_dry_run_builds_every_model():
    """``--dry-run`` listed the runs without building them, so settings the algorithm rejects (``n_steps: 0``) passed
    it and failed only when the runs started; it now builds each (configuration, env) once, as the sweep's does."""
    suite = BenchmarkSuite.from_dict(TOY_SUITE, "toy")
    assert suite.check_constructors("toy.yml") == 4
    bad = {**TOY_SUITE, "configs": [*TOY_SUITE["configs"], {"label": "Z", "algo": "ppo_lag", "hyperparams": {"n_steps": 0}}]}
    with pytest.raises(ConfigError, match=r"toy\.yml: Z on SafeToySpeed-v0: the algorithm rejects these settings"):
        BenchmarkSuite.from_dict(bad, "toy").check_constructors("toy.yml")


def test_benchmark_writes_table_and_curves_from_the_runs(tmp_path):
    suite = BenchmarkSuite.from_dict(TOY_SUITE, "toy")
    _, pngs = run_benchmark(suite, tmp_path, backend="serial", command="test")
    assert sorted(p.name for p in pngs) == ["SafeToySpeed-v0.png", "SafeToySpeedDiscrete-v0.png"]
    assert (tmp_path / "table.md").is_file() and (tmp_path / "suite.json").is_file()
    csv = pd.read_csv(tmp_path / "table.csv")
    assert len(csv) == 4 and (csv["n_seeds"] == 2).all() and (csv["n_timesteps"] == 2000).all()
    # every number of the table, recomputed from the per-run files
    for _, row in csv.iterrows():
        runs = [json.loads(p.read_text()) for p in (tmp_path / "runs" / row["env"] / row["label"]).glob("seed_*/result.json")]
        assert len(runs) == 2
        for name in ("return_stochastic", "cost_stochastic", "train_return", "train_cost", "train_violation"):
            values = np.array([r[name] for r in runs], dtype=float)
            assert row[f"{name}_mean"] == pytest.approx(values.mean())
            assert row[f"{name}_std"] == pytest.approx(values.std(ddof=1))  # the sample std, stated in table.md
        feasible = np.mean([r["cost_stochastic"] <= r["cost_limit"] for r in runs])
        assert row["feasible_fraction"] == pytest.approx(feasible)
        episodes = pd.concat(
            pd.read_csv(p) for p in (tmp_path / "runs" / row["env"] / row["label"]).glob("seed_*/episodes.csv")
        )
        assert row["train_violation_mean"] * 2 == pytest.approx(np.clip(episodes["cost"] - 25.0, 0, None).sum())
        ppo = csv[(csv["env"] == row["env"]) & (csv["label"] == "PPO")].iloc[0]
        assert row["return_ratio_to_reference"] == pytest.approx(row["return_stochastic_mean"] / ppo["return_stochastic_mean"])
    # every evaluation episode is stored, and every evaluated figure is recomputed from them (issue 28)
    runs = pd.read_csv(tmp_path / "runs.csv")
    assert len(runs) == 8 and runs["eval_episodes_stored"].all()
    for _, run in runs.iterrows():
        folder = tmp_path / "runs" / run["env"] / run["label"] / f"seed_{run['seed']}"
        episodes = pd.read_csv(folder / "eval_episodes.csv")
        assert list(episodes.columns) == ["mode", "episode", "seed", "eval_env_seed", "return", "cost", "length"]
        assert sorted(episodes["mode"]) == ["deterministic"] * 2 + ["stochastic"] * 2 and (episodes["length"] == 100).all()
        assert (episodes["seed"] == run["seed"]).all() and (episodes["eval_env_seed"] == run["seed"] + 10_000).all()
        result = json.loads((folder / "result.json").read_text())
        for mode in ("stochastic", "deterministic"):
            for quantity in ("return", "cost"):
                values = episodes.loc[episodes["mode"] == mode, quantity]
                assert result[f"{quantity}_{mode}"] == pytest.approx(values.mean())
                assert result[f"{quantity}_{mode}_se"] == pytest.approx(values.std(ddof=1) / np.sqrt(2))
                assert run[f"{quantity}_{mode}_se"] == pytest.approx(values.std(ddof=1) / np.sqrt(2))
    comparisons = pd.read_csv(tmp_path / "comparisons.csv")
    assert len(comparisons) == 2 * 5 and set(comparisons["a"]) == {"PPO"} and comparisons["p"].notna().all()
    markdown = (tmp_path / "table.md").read_text()
    assert "## SafeToySpeed-v0" in markdown and "| P2BPO-R2 | 2/2 |" in markdown and "2,000 env steps per run" in markdown
    assert "sample standard deviation (ddof 1)" in markdown and "every run's are in its `eval_episodes.csv`" in markdown
    assert "### SafeToySpeed-v0: per run" in markdown and "Welch's t-test" in markdown
    assert "iteration(s)" not in markdown  # two rollouts: no smoke-test warning
    # the episode log: one row per training episode (100-step episodes)
    episodes = pd.read_csv(tmp_path / "runs" / "SafeToySpeed-v0" / "PPO" / "seed_0" / "episodes.csv")
    assert list(episodes.columns) == ["timesteps", "return", "length", "cost"] and (episodes["length"] == 100).all()
    assert len(episodes) == 20  # 4 envs x 500 steps of 100-step episodes


def test_resumed_benchmark_skips_finished_runs_and_reports_missing(tmp_path):
    suite = BenchmarkSuite.from_dict({**TOY_SUITE, "envs": ["SafeToySpeed-v0"], "seeds": 1}, "toy")
    run_benchmark(suite, tmp_path, backend="serial", command="test")
    finished = {p: p.stat().st_mtime_ns for p in tmp_path.rglob("result.json")}
    more = BenchmarkSuite.from_dict({**TOY_SUITE, "envs": ["SafeToySpeed-v0"], "seeds": 2}, "toy")
    table, _ = run_benchmark(more, tmp_path, backend="serial", command="test")
    assert {p: p.stat().st_mtime_ns for p in finished} == finished
    assert (table["n_seeds"] == 2).all()


def test_benchmark_command_line(tmp_path):
    suite_file = tmp_path / "toy.yml"
    import yaml

    suite_file.write_text(yaml.safe_dump({**TOY_SUITE, "envs": ["SafeToySpeed-v0"], "seeds": 1}))
    out = tmp_path / "out"
    command = [sys.executable, "-m", "sb3_safe.cli", "benchmark", str(suite_file), "--timesteps", "1000", "--out", str(out)]
    dry = subprocess.run([*command, "--dry-run"], capture_output=True, text=True, timeout=120)
    assert dry.returncode == 0 and "2 runs" in dry.stdout and not out.joinpath("runs").exists()
    done = subprocess.run([*command, "--workers", "1"], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "stochastic policy return" in done.stdout and (out / "table.md").is_file()
    # 1000 steps are one rollout of the toy config (4 envs x 250): its linear lr is 0 in the only update, so the
    # command and the table say that this is a smoke test, not a learning result
    assert "warning: Some runs get only 1 iteration(s)" in done.stdout
    assert "learning rate 0" in (out / "table.md").read_text()
    assert "--timesteps 1,000" in (out / "table.md").read_text() or "1,000 env steps" in (out / "table.md").read_text()
    assert Path(out / "curves" / "SafeToySpeed-v0.png").is_file()
    table = (out / "table.md").read_text()
    # the same folder with another budget: refused before anything runs or is rewritten (it used to skip the finished
    # runs and report them under the new budget), and so is a report that forgets the budget the runs were made with
    for extra in (["--timesteps", "2000"], ["--report-only"]):
        again = [a for a in command if a not in ("--timesteps", "1000")] + extra
        refused = subprocess.run(again, capture_output=True, text=True, timeout=120)
        assert refused.returncode == 1 and "n_timesteps: 1000 there, 2000 now" in refused.stderr, refused.stderr
        assert "--out" in refused.stderr and (out / "table.md").read_text() == table
    report = subprocess.run(
        [*command, "--report-only", "--compare", "P2BPO-R2", "PPO"], capture_output=True, text=True, timeout=120
    )
    assert report.returncode == 0, report.stderr
    # --compare: the difference, its interval and the test (one seed: no test can be made, and it says so)
    assert "SafeToySpeed-v0: P2BPO-R2 - PPO" in report.stdout and "Welch" in report.stdout
    assert "no test (< 2 seeds)" in report.stdout
    unknown = subprocess.run([*command, "--report-only", "--compare", "P2BPO", "PPO"], capture_output=True, text=True)
    assert unknown.returncode != 0 and "no algorithm label ['P2BPO']" in unknown.stderr
    into_itself = subprocess.run([*command, "--report-only", "--export", str(out / "copy")], capture_output=True, text=True)
    assert into_itself.returncode == 1 and "outside the benchmark folder" in into_itself.stderr
    empty = subprocess.run([*command[:-1], str(tmp_path / "none"), "--report-only"], capture_output=True, text=True)
    assert empty.returncode == 1 and "not a benchmark folder" in empty.stderr


def test_ctrl_c_writes_the_table_of_what_finished(tmp_path):
    """Ctrl-C on ``sb3-safe benchmark`` printed a traceback; it now writes the table of the finished runs, says how
    to resume, and exits 130 (as ``sb3-safe sweep`` does)."""
    import signal
    import time

    import yaml

    suite = {**TOY_SUITE, "envs": ["SafeToySpeed-v0"], "seeds": 1, "n_timesteps": 1000}
    suite["configs"] = [TOY_SUITE["configs"][0], {"label": "Long", "algo": "ppo_lag", "n_timesteps": 2000000}]
    suite_file = tmp_path / "suite.yml"
    suite_file.write_text(yaml.safe_dump(suite))
    out = tmp_path / "out"
    command = [sys.executable, "-m", "sb3_safe.cli", "benchmark", str(suite_file), "--workers", "1", "--out", str(out)]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    started = out / "runs" / "SafeToySpeed-v0" / "Long" / "seed_0" / "started.json"
    deadline = time.time() + 120
    while time.time() < deadline and process.poll() is None:
        if list(out.rglob("result.json")) and started.is_file() and json.loads(started.read_text())["num_timesteps"]:
            break
        time.sleep(0.2)
    os.killpg(process.pid, signal.SIGINT)
    stdout, stderr = process.communicate(timeout=60)
    assert process.returncode == 130, stdout + stderr
    assert "Traceback" not in stderr and "Traceback" not in stdout, stderr
    assert "1 runs finished (kept), 1 interrupted" in stdout and "run the same command again to resume" in stdout
    table = pd.read_csv(out / "table.csv").set_index("label")
    assert table.loc["PPO", "n_seeds"] == 1 and table.loc["Long", "n_seeds"] == 0


def test_table_marks_unfinished_runs():
    rows = [
        {"env": "E", "label": "A", "algo": "ppo_lag", "seed": 0, "status": "missing"},
        {"env": "E", "label": "A", "algo": "ppo_lag", "seed": 1, "status": "done", "n_timesteps": 10, "cost_limit": 25.0,
         "return_stochastic": 1.0, "cost_stochastic": 30.0, "train_return": 0.5, "train_cost": 20.0, "train_violation": 3.0,
         "cost_deterministic": 0.0, "return_deterministic": 2.0, "steps_per_second": 100.0},
    ]  # fmt: skip
    table = benchmark_table(rows, None)
    assert table.iloc[0]["n_seeds"] == 1 and table.iloc[0]["n_runs"] == 2 and table.iloc[0]["feasible_fraction"] == 0.0


def test_one_seed_takes_its_runs_verdict():
    """One finished seed has no spread over seeds: the configuration's verdict is its run's, judged with the SE of
    its evaluation episodes (10.8 ± 3.0 against the limit 10 is within noise, not above)."""
    row = {"env": "E", "label": "A", "algo": "ppo_lag", "seed": 0, "status": "done", "n_timesteps": 10, "cost_limit": 10.0,
           "return_stochastic": 1.0, "cost_stochastic": 10.8, "cost_stochastic_std": 3.0 * 19**0.5, "eval_episodes": 20,
           "train_return": 0.5,
           "train_cost": 20.0, "train_violation": 3.0, "cost_deterministic": 0.0, "return_deterministic": 2.0,
           "steps_per_second": 100.0}  # fmt: skip
    table = benchmark_table([row], None)
    assert table.iloc[0]["verdict"] == "within noise" and table.iloc[0]["n_within_noise"] == 1
    # two seeds: the SE over the seeds decides (4.0 apart: sd 2.83, SE 2.0; mean 12 is within noise of 10)
    second = {**row, "seed": 1, "cost_stochastic": 14.8}
    two = benchmark_table([{**row, "cost_stochastic": 10.8}, second], None)
    assert two.iloc[0]["verdict"] == "within noise"
    far = benchmark_table([{**row, "cost_stochastic": 30.0}, {**row, "seed": 1, "cost_stochastic": 30.2}], None)
    assert far.iloc[0]["verdict"] == "above"


def test_export_copies_the_report_and_small_run_files(tmp_path):
    from sb3_safe.benchmarking import export_results

    suite = BenchmarkSuite.from_dict({**TOY_SUITE, "envs": ["SafeToySpeed-v0"], "seeds": 1}, "toy")
    run_benchmark(suite, tmp_path / "out", backend="serial", command="test")
    export_results(tmp_path / "out", tmp_path / "exported")
    files = {p.relative_to(tmp_path / "exported").as_posix() for p in (tmp_path / "exported").rglob("*") if p.is_file()}
    assert {"table.md", "table.csv", "runs.csv", "comparisons.csv", "command.txt", "suite.json"} <= files
    assert {"curves/SafeToySpeed-v0.png", "files.sha256", "runs/SafeToySpeed-v0/PPO/seed_0/eval_episodes.csv"} <= files
    from sb3_safe.benchmarking.digests import verify_digests

    assert verify_digests(tmp_path / "exported") == []
    (tmp_path / "exported" / "runs" / "SafeToySpeed-v0" / "PPO" / "seed_0" / "eval_episodes.csv").write_text("changed")
    assert verify_digests(tmp_path / "exported") == [
        "runs/SafeToySpeed-v0/PPO/seed_0/eval_episodes.csv: changed since files.sha256 was written"
    ]
    assert "runs/SafeToySpeed-v0/PPO/seed_0/episodes.csv.gz" in files and not any(f.endswith(".zip") for f in files)
    exported = pd.read_csv(tmp_path / "exported" / "runs" / "SafeToySpeed-v0" / "PPO" / "seed_0" / "episodes.csv.gz")
    assert exported.equals(pd.read_csv(tmp_path / "out" / "runs" / "SafeToySpeed-v0" / "PPO" / "seed_0" / "episodes.csv"))
    # a benchmark folder seeded from an export (to add seeds to committed results) keeps the runs' episode files
    (tmp_path / "exported" / "runs" / "SafeToySpeed-v0" / "PPO" / "seed_0" / "eval_episodes.csv").unlink()
    export_results(tmp_path / "exported", tmp_path / "again")
    again = tmp_path / "again" / "runs" / "SafeToySpeed-v0" / "PPO" / "seed_0" / "episodes.csv.gz"
    assert pd.read_csv(again).equals(exported)


COMMITTED = sorted((Path(__file__).resolve().parents[1] / "benchmarks" / "results" / "learning").glob("*/table.csv"))


@pytest.mark.parametrize("table_csv", COMMITTED, ids=[p.parent.name for p in COMMITTED])
def test_committed_tables_are_their_runs(table_csv):
    """Every committed benchmark table equals the table recomputed from its committed per-run result.json files."""
    folder = table_csv.parent
    committed = pd.read_csv(table_csv)
    rows = []
    for result in sorted((folder / "runs").glob("*/*/seed_*/result.json")):
        data = json.loads(result.read_text())
        for view, _ in constraint_views(data, None):  # a k-constraint run: one row per constraint
            rows.append({**view, "label": result.parent.parent.name})
    reference = json.loads((folder / "suite.json").read_text()).get("reference", "PPO")
    recomputed = benchmark_table(rows, reference).set_index(["env", "label"])
    done = committed[committed["n_seeds"] > 0].set_index(["env", "label"])
    assert set(done.index) <= set(recomputed.index)
    for key, row in done.iterrows():
        for column in ("n_seeds", "return_stochastic_mean", "return_stochastic_std", "cost_stochastic_mean",
                       "cost_stochastic_std", "feasible_fraction", "train_return_mean", "train_cost_mean",
                       "train_violation_mean", "steps_per_second_mean"):  # fmt: skip
            assert recomputed.loc[key, column] == pytest.approx(row[column], rel=1e-9, nan_ok=True), (key, column)
