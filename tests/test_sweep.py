"""Sweeps: grid validation, a 2x2x2 grid on the local backend with a run killed mid-way and resumed, and on Ray."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from sb3_safe.sweep import SweepSpec
from sb3_safe.sweep.runner import read_result

GRID = {
    "algos": ["ppo_lag", "p3o"],
    "envs": ["SafeToySpeed-v0", "SafeToySpeedDiscrete-v0"],
    "seeds": 2,
    "n_timesteps": 2000,
    "eval_episodes": 2,
}


def _write_grid(path: Path, **extra) -> Path:
    import yaml

    path.write_text(yaml.safe_dump({**GRID, **extra}))
    return path


def _sweep(args, cwd, **kwargs):
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONWARNINGS": "ignore"}
    return subprocess.Popen(
        [sys.executable, "-m", "sb3_safe.cli", "sweep", *args],
        cwd=cwd,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        **kwargs,
    )


def test_grid_expansion_and_layout(tmp_path):
    spec = SweepSpec.from_dict({**GRID, "overrides": [{"name": "base"}, {"name": "fast", "learning_rate": 0.01}]})
    runs = spec.runs(tmp_path)
    assert len(runs) == 2 * 2 * 2 * 2
    assert runs[0]["run_dir"] == str(tmp_path / "ppo_lag" / "SafeToySpeed-v0" / "base" / "seed_0")
    fast = [r for r in runs if r["override"] == "fast"]
    assert all(r["hyperparams"]["learning_rate"] == 0.01 and r["hyperparams"]["n_timesteps"] == 2000 for r in fast)
    json.dumps(runs)  # serialisable for any backend
    plain = SweepSpec.from_dict(GRID).runs(tmp_path)
    assert plain[-1]["run_dir"] == str(tmp_path / "p3o" / "SafeToySpeedDiscrete-v0" / "seed_1")


@pytest.mark.parametrize(
    "change, match",
    [
        ({"algo": ["ppo_lag"]}, r"unknown key 'algo'\. Did you mean 'algos'"),
        ({"algos": ["ppo_lagg"]}, r"unknown algorithm 'ppo_lagg'"),
        ({"envs": ["SafeToySped-v0"]}, r"'SafeToySped-v0' is not a registered gymnasium id\. Did you mean 'SafeToySpeed-v0'"),
        ({"seeds": [0, 0]}, r"duplicates"),
        ({"seeds": "two"}, r"seeds must be a list of integers"),
        ({"overrides": [{"name": "x", "cost_limt": 3}]}, r"ppo_lag on SafeToySpeed-v0.*unknown key 'cost_limt'"),
        ({"overrides": [{"name": "a/b"}]}, r"override name 'a/b'"),
        ({"hyperparams": {"n_steps": "many"}}, r"'n_steps' must be int"),
        ({"eval_episodes": 0}, r"eval_episodes must be a positive integer"),
    ],
)
def test_bad_grids_fail_before_running(change, match):
    with pytest.raises(ValueError, match=match):  # ConfigError is a ValueError
        SweepSpec.from_dict({**GRID, **change})


def test_local_sweep_kill_one_run_and_resume(tmp_path):
    grid = _write_grid(tmp_path / "grid.yml")
    out = tmp_path / "out"
    process = _sweep([str(grid), "--workers", "2", "--out", str(out)], cwd=tmp_path)
    # wait until a run is in flight while at least one has finished, then kill that run's worker
    victim = None
    deadline = time.time() + 150
    while victim is None and time.time() < deadline and process.poll() is None:
        finished = list(out.rglob("result.json"))
        started = [p for p in out.rglob("started.json") if not (p.parent / "result.json").exists()]
        if finished and started:
            pid = json.loads(started[0].read_text())["pid"]
            os.kill(pid, signal.SIGKILL)
            victim = started[0].parent
        time.sleep(0.1)
    stdout, stderr = process.communicate(timeout=150)
    assert victim is not None, "no run was caught in flight: " + stdout + stderr
    assert process.returncode == 1, stdout + stderr
    assert "CRASHED" in stdout and "killed by signal 9" in stdout
    summary = pd.read_csv(out / "summary.csv")
    assert len(summary) == 8
    assert (summary["status"] == "crashed").sum() == 1 and (summary["status"] == "done").sum() == 7
    assert read_result(victim) is None and "signal 9" in (victim / "error.txt").read_text()
    finished = {p: p.stat().st_mtime_ns for p in out.rglob("result.json")}
    assert len(finished) == 7

    process = _sweep([str(grid), "--workers", "2", "--out", str(out), "--plot"], cwd=tmp_path)
    stdout, stderr = process.communicate(timeout=150)
    assert process.returncode == 0, stdout + stderr
    assert stdout.count("skipped") == 7
    assert {p: p.stat().st_mtime_ns for p in finished} == finished  # the others were not redone
    assert read_result(victim)["status"] == "done" and not (victim / "error.txt").exists()
    summary = pd.read_csv(out / "summary.csv")
    assert (summary["status"] == "done").all()
    assert set(summary.columns) >= {"return_stochastic", "cost_stochastic", "cost_deterministic", "cost_limit", "satisfied"}
    assert (summary["satisfied"] == (summary["cost_stochastic"] <= summary["cost_limit"])).all()  # the stochastic verdict
    aggregated = pd.read_csv(out / "summary_aggregated.csv")
    assert len(aggregated) == 4 and (aggregated["n_seeds"] == 2).all()
    row = aggregated.iloc[0]
    runs = summary[(summary["algo"] == row["algo"]) & (summary["env"] == row["env"])]
    assert row["cost_stochastic_mean"] == pytest.approx(runs["cost_stochastic"].mean())
    assert row["return_stochastic_std"] == pytest.approx(runs["return_stochastic"].std(ddof=0))
    assert (out / "plots" / "SafeToySpeed-v0.png").is_file()
    for run in summary["run_dir"]:
        assert (Path(run) / "model.zip").is_file() and (Path(run) / "progress.csv").is_file()


def test_failed_run_is_reported_and_others_go_on(tmp_path):
    # the cost is read from a key the env does not have: that run raises at its first step, the other finishes
    spec = SweepSpec.from_dict(
        {
            "algos": ["ppo_lag"],
            "envs": ["SafeToySpeed-v0"],
            "seeds": [0],
            "n_timesteps": 1000,
            "eval_episodes": 1,
            "overrides": [{"name": "broken", "cost_info_key": "no_such_key"}, {"name": "ok"}],
        }
    )
    from sb3_safe.sweep import run_sweep

    per_run, aggregated = run_sweep(spec, tmp_path, backend="serial")
    assert list(per_run["status"]) == ["failed", "done"]
    assert "no_such_key" in per_run["error"].iloc[0]
    assert "MissingCostError" in (Path(per_run["run_dir"].iloc[0]) / "error.txt").read_text()
    assert list(aggregated["override"]) == ["ok"]
    # the same grid on the local worker pool: the finished run is skipped, the failed one fails again
    per_run, _ = run_sweep(spec, tmp_path, workers=1)
    assert list(per_run["status"]) == ["failed", "done"]


def test_ray_backend(tmp_path):
    pytest.importorskip("ray", reason="Ray is not installed (pip install 'sb3-safe[ray]'); CI installs only the test extra")
    grid = _write_grid(tmp_path / "grid.yml", n_timesteps=1000)
    out = tmp_path / "out"
    process = _sweep([str(grid), "--backend", "ray", "--num-cpus", "2", "--out", str(out)], cwd=tmp_path)
    stdout, stderr = process.communicate(timeout=240)
    assert process.returncode == 0, stdout[-3000:] + stderr[-3000:]
    summary = pd.read_csv(out / "summary.csv")
    assert len(summary) == 8 and (summary["status"] == "done").all()
    assert len(pd.read_csv(out / "summary_aggregated.csv")) == 4


def test_main_job_run_command(tmp_path, capsys):
    """`sb3-safe run` (make run): P2BPO when exported, progress bar, return and cost vs the limit, the curve PNG."""
    from sb3_safe.cli import main
    from sb3_safe.zoo import ALGOS

    algo = "p2bpo" if "p2bpo" in ALGOS else "ppo_lag"
    assert main(["run", "-n", "2000", "--out", str(tmp_path), "--eval-episodes", "2"]) == 0
    output = capsys.readouterr()
    assert "on SafeToySpeed-v0 after 2000 steps" in output.out
    assert "vs limit 25:" in output.out and ("satisfied" in output.out or "VIOLATED" in output.out)
    run = tmp_path / algo / "SafeToySpeed-v0" / "seed_0"
    assert (run / "SafeToySpeed-v0.png").stat().st_size > 10_000 and (run / "model.zip").is_file()
    assert read_result(run)["n_timesteps"] == 2000


def test_sweep_dry_run_lists_runs(tmp_path, capsys):
    from sb3_safe.cli import main

    grid = _write_grid(tmp_path / "grid.yml")
    assert main(["sweep", str(grid), "--dry-run", "--out", str(tmp_path / "out")]) == 0
    listed = [line for line in capsys.readouterr().out.splitlines() if "seed_" in line]
    assert len(listed) == 8 and not (tmp_path / "out").exists()
    (tmp_path / "typo.yml").write_text("algos: [ppo_lag]\nenvs: [SafeToySpeed-v0]\nseed: [0]\n")
    assert main(["sweep", str(tmp_path / "typo.yml")]) == 1
    assert "unknown key 'seed'. Did you mean 'seeds'" in capsys.readouterr().err
