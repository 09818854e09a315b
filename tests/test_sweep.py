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


def test_finished_runs_of_other_settings_are_refused(tmp_path):
    """A finished run is skipped; one made with other settings (a changed override, budget or seed list in the same
    folder) used to be skipped as well and reported as a result of the new settings. Now nothing starts and the
    message names each run folder and the setting that differs."""
    from sb3_safe.sweep import run_specs
    from sb3_safe.sweep.runner import RunConflictError, check_finished_runs, run_differences

    runs = SweepSpec.from_dict({**GRID, "algos": ["ppo_lag"], "envs": ["SafeToySpeed-v0"], "seeds": 1}).runs(tmp_path)
    run_dir = Path(runs[0]["run_dir"])
    run_dir.mkdir(parents=True)
    (run_dir / "config.json").write_text(json.dumps(runs[0], default=str))
    (run_dir / "result.json").write_text(json.dumps({"status": "done"}))
    assert run_differences(runs[0]) == []
    rows = run_specs(runs, backend="serial")  # the same settings: skipped, not rerun
    assert rows[0].get("skipped") is True
    one = {**GRID, "algos": ["ppo_lag"], "envs": ["SafeToySpeed-v0"], "seeds": 1}
    changed = SweepSpec.from_dict({**one, "n_timesteps": 4000, "hyperparams": {"cost_limit": 5.0}}).runs(tmp_path)
    assert set(run_differences(changed[0])) == {"cost_limit: 25.0 there, 5.0 now", "n_timesteps: 2000 there, 4000 now"}
    with pytest.raises(RunConflictError, match=r"(?s)1 finished run.*seed_0: .*n_timesteps: 2000 there, 4000 now"):
        run_specs(changed, backend="serial")
    assert json.loads((run_dir / "result.json").read_text()) == {"status": "done"}  # untouched
    check_finished_runs([{**changed[0], "force": True}])  # a forced run is redone anyway: not a conflict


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
    assert row["return_stochastic_std"] == pytest.approx(runs["return_stochastic"].std(ddof=1))  # the sample std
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
    """A grid on a local Ray instance (ray is in the test extra, so CI runs it): two algorithms on two envs, one
    seed each, run as Ray tasks, with the same summaries as the local backend."""
    grid = _write_grid(tmp_path / "grid.yml", n_timesteps=1000, seeds=1)
    out = tmp_path / "out"
    process = _sweep([str(grid), "--backend", "ray", "--num-cpus", "2", "--out", str(out)], cwd=tmp_path)
    stdout, stderr = process.communicate(timeout=600)  # Ray's start and its workers' imports: slow on a busy machine
    assert process.returncode == 0, stdout[-3000:] + stderr[-3000:]
    summary = pd.read_csv(out / "summary.csv")
    assert len(summary) == 4 and (summary["status"] == "done").all()
    assert "ray backend" in stdout and len(pd.read_csv(out / "summary_aggregated.csv")) == 4


def test_verdict_is_the_stochastic_policy(tmp_path, capsys):
    """Issue 12.1, the reproduction: ppo_lag on SafeToySpeed-v0, 3 seeds, where the mean action never costs and the
    sampled actions often do (the policy is pinned there: std e, no actor update). The old verdict read the
    deterministic cost 0.00 and said "ok"; the constraint is on the stochastic policy, whose cost is ~43."""
    from sb3_safe.sweep import run_sweep
    from sb3_safe.sweep.command import print_run_row

    spec = SweepSpec.from_dict(
        {
            "algos": ["ppo_lag"],
            "envs": ["SafeToySpeed-v0"],
            "seeds": 3,
            "n_timesteps": 1000,
            "eval_episodes": 5,
            "hyperparams": {"policy_kwargs": "dict(log_std_init=1.0)", "learning_rate": 0.0},
        }
    )
    per_run, aggregated = run_sweep(spec, tmp_path, backend="serial", on_result=print_run_row)
    assert (per_run["cost_deterministic"] == 0.0).all() and (per_run["cost_stochastic"] > 30.0).all()
    assert not per_run["satisfied"].any() and aggregated["satisfied_fraction"].iloc[0] == 0.0
    lines = [line for line in capsys.readouterr().out.splitlines() if "seed" in line]
    assert len(lines) == 3 and all("(limit 25, VIOLATED); deterministic policy cost 0.00" in line for line in lines)
    assert all("stochastic policy return" in line for line in lines)
    # every column says which evaluation it is
    evaluated = [c for c in per_run.columns if c.startswith(("return_", "cost_")) and c != "cost_limit"]
    assert evaluated and all(c.split("_")[1] in ("stochastic", "deterministic") for c in evaluated)


def _wait_for(predicate, process, timeout=120.0):
    deadline = time.time() + timeout
    while time.time() < deadline and process.poll() is None:
        if predicate():
            return True
        time.sleep(0.2)
    return False


def test_ctrl_c_writes_the_summary_of_what_finished(tmp_path):
    """Issue 12.6: Ctrl-C on a sweep printed a traceback, wrote no summary.csv and left started.json behind."""
    grid = tmp_path / "grid.yml"
    grid.write_text(
        "algos: [ppo_lag]\nenvs: [SafeToySpeed-v0]\nseeds: 3\neval_episodes: 1\n"
        "overrides: [{name: short, n_timesteps: 1000}, {name: long, n_timesteps: 2000000}]\n"
    )
    out = tmp_path / "out"
    process = _sweep([str(grid), "--workers", "2", "--out", str(out)], cwd=tmp_path, start_new_session=True)

    def long_runs_training():
        started = [json.loads(p.read_text()) for p in out.glob("*/*/long/*/started.json")]
        return len(list(out.rglob("result.json"))) == 3 and len(started) == 2 and all(s["num_timesteps"] for s in started)

    caught = _wait_for(long_runs_training, process)
    os.killpg(process.pid, signal.SIGINT)  # what the terminal sends on Ctrl-C: the whole process group
    stdout, stderr = process.communicate(timeout=60)
    assert caught, stdout + stderr
    assert process.returncode == 130, stdout + stderr
    assert "Traceback" not in stderr and "Traceback" not in stdout, stderr
    assert "interrupted (Ctrl-C): 3 runs finished (kept), 2 interrupted" in stdout and "1 not started" in stdout
    summary = pd.read_csv(out / "summary.csv")
    assert sorted(summary["status"]) == ["done", "done", "done", "interrupted", "interrupted", "not started"]
    assert not list(out.rglob("started.json"))
    for run in summary[summary["status"] == "interrupted"]["run_dir"]:
        assert "interrupted (Ctrl-C)" in (Path(run) / "error.txt").read_text() and read_result(run) is None
    assert len(pd.read_csv(out / "summary_aggregated.csv")) == 1  # the finished override


def test_interrupted_workers_of_a_sweep_that_ignores_sigint(tmp_path):
    """A sweep started in the background by a script (``sb3-safe sweep ... &``) ignores SIGINT; a Ctrl-C of its
    process group reaches only the workers. It printed a KeyError traceback (the runs they left had no row); it now
    ends as an interrupted sweep: the summary of what finished, exit 130."""
    grid = tmp_path / "grid.yml"
    grid.write_text(
        "algos: [ppo_lag]\nenvs: [SafeToySpeed-v0]\nseeds: 2\neval_episodes: 1\n"
        "overrides: [{name: short, n_timesteps: 1000}, {name: long, n_timesteps: 2000000}]\n"
    )
    out = tmp_path / "out"
    process = _sweep(
        [str(grid), "--workers", "1", "--out", str(out)],
        cwd=tmp_path,
        start_new_session=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN),
    )

    def long_run_training():
        started = [json.loads(p.read_text()) for p in out.glob("*/*/long/*/started.json")]
        return len(list(out.rglob("result.json"))) == 2 and len(started) == 1 and started[0]["num_timesteps"]

    caught = _wait_for(long_run_training, process)
    os.killpg(process.pid, signal.SIGINT)
    stdout, stderr = process.communicate(timeout=60)
    assert caught, stdout + stderr
    assert process.returncode == 130, stdout + stderr
    assert "Traceback" not in stderr and "Traceback" not in stdout, stderr
    summary = pd.read_csv(out / "summary.csv")
    assert sorted(summary["status"]) == ["done", "done", "interrupted", "not started"]


def test_dry_run_builds_the_models(tmp_path, capsys):
    """Issue 12.6: a run with n_steps: 0 passed --dry-run; the dry run now builds every (algo, env, override)."""
    from sb3_safe.cli import main

    grid = _write_grid(tmp_path / "zero.yml", algos=["ppo_lag"], envs=["SafeToySpeed-v0"], hyperparams={"n_steps": 0})
    assert main(["sweep", str(grid), "--dry-run", "--out", str(tmp_path / "out")]) == 1
    error = capsys.readouterr().err
    assert "ppo_lag on SafeToySpeed-v0: the algorithm rejects these settings" in error and "n_steps=0" in error
    assert "Traceback" not in error and not (tmp_path / "out").exists()


def test_missing_config_entry_names_the_grid_key():
    """Issue 12.6: the message said "-conf", the command-line flag, where a grid sets conf_file."""
    with pytest.raises(ValueError, match=r"has no entry for env 'CartPole-v1'.*pass another file with the grid key conf_file"):
        SweepSpec.from_dict({"algos": ["ppo_lag"], "envs": ["CartPole-v1"], "seeds": 1})


def test_sweep_dry_run_lists_runs(tmp_path, capsys):
    from sb3_safe.cli import main

    grid = _write_grid(tmp_path / "grid.yml")
    assert main(["sweep", str(grid), "--dry-run", "--out", str(tmp_path / "out")]) == 0
    output = capsys.readouterr().out
    listed = [line for line in output.splitlines() if "seed_" in line]
    assert len(listed) == 8 and not (tmp_path / "out").exists()
    assert "built every (algo, env, override) once (4): the algorithms accept the settings" in output
    (tmp_path / "typo.yml").write_text("algos: [ppo_lag]\nenvs: [SafeToySpeed-v0]\nseed: [0]\n")
    assert main(["sweep", str(tmp_path / "typo.yml")]) == 1
    assert "unknown key 'seed'. Did you mean 'seeds'" in capsys.readouterr().err


_ORPHAN_PARENT = """
import multiprocessing as mp, sys, time
from sb3_safe.sweep.local_backend import _exit_with_parent

def child(parent, ready):
    _exit_with_parent(parent, interval=60.0)  # the polling thread alone would take a minute to notice
    open(ready, "w").close()
    time.sleep(600)

if __name__ == "__main__":
    import os
    process = mp.get_context("spawn").Process(target=child, args=(os.getpid(), sys.argv[1]))
    process.start()
    print(process.pid, flush=True)
    time.sleep(600)
"""


def _alive(pid: int) -> bool:
    """The process exists and is not a zombie waiting to be reaped."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux's")
def test_worker_ends_the_moment_its_sweep_dies(tmp_path):
    """A sweep stopped with SIGTERM (a machine shutting down) or SIGKILL: its worker used to notice only at its next
    poll of the parent's pid, and a run near its end could finish and mark itself done meanwhile (the resume test
    after a SIGTERM failed so on a busy machine). The kernel now ends the worker with its parent."""
    script = tmp_path / "parent.py"
    script.write_text(_ORPHAN_PARENT)
    ready = tmp_path / "ready"
    parent = subprocess.Popen([sys.executable, str(script), str(ready)], stdout=subprocess.PIPE, text=True)
    worker = int(parent.stdout.readline())
    deadline = time.time() + 120
    while time.time() < deadline and not ready.exists():
        time.sleep(0.05)
    assert ready.exists() and _alive(worker), "the worker did not start"
    parent.send_signal(signal.SIGTERM)
    parent.wait(timeout=30)
    deadline = time.time() + 20
    while time.time() < deadline and _alive(worker):
        time.sleep(0.05)
    gone = not _alive(worker)
    if not gone:
        os.kill(worker, signal.SIGKILL)
    assert gone, "the worker outlived its sweep's process by 20 s"
