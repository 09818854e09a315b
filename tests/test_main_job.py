"""`sb3-safe run` (the main job of `make run`): the real task on a tiny budget, the verdict, the folder it leaves."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest
from matplotlib import image

from sb3_safe.cli import main
from sb3_safe.sweep.runner import read_result


def _wait_until_training(run_dir, process, timeout=120):
    """Until the run in ``run_dir`` has trained a step (its ``started.json`` counts them) or ``process`` ended."""
    deadline = time.time() + timeout
    while time.time() < deadline and process.poll() is None:
        try:
            if json.loads((run_dir / "started.json").read_text())["num_timesteps"] > 0:
                return
        except (OSError, ValueError, KeyError):
            pass
        time.sleep(0.2)


def test_main_job_on_the_real_task(tmp_path, capsys):
    """Issue 16: the code path of `make run` (P2BPO and the unconstrained reference on SafeBallCircle-v1, side by
    side), on a tiny budget: the stochastic verdict of both against the limit, the curves and the picture."""
    pytest.importorskip("pybullet")
    out = tmp_path / "job"
    assert main(["run", "-n", "800", "-params", "n_envs:2", "--eval-episodes", "2", "--out", str(out)]) == 0
    output = capsys.readouterr().out
    assert "P2BPO and UnconstrainedPPO (reference) on SafeBallCircle-v1" in output
    assert "n_timesteps 800,000 -> 800" in output and "n_envs 20 -> 2" in output  # says what it changed
    assert "p2bpo.yml[SafeBallCircle-v1]" in output  # the packaged (tuned) entry
    assert "stochastic policy, 2 episodes, mean +- std (the constraint is on this one):" in output
    assert "deterministic policy (mean action; not the verdict):" in output
    verdicts = [line for line in output.splitlines() if " cost " in line and "limit 10" in line]
    assert len(verdicts) == 2 and verdicts[0].lstrip().startswith("P2BPO")
    summary = json.loads((out / "result.json").read_text())
    assert set(summary["runs"]) == {"p2bpo", "unconstrained_ppo"} and summary["picture_error"] is None
    for algo in ("p2bpo", "unconstrained_ppo"):
        result = read_result(out / algo)
        assert result["n_timesteps"] == 800 and result["eval_episodes"] == 2
        assert result["satisfied"] == (result["cost_stochastic"] <= 10.0)  # the stochastic policy is the verdict
        assert (out / algo / "model.zip").is_file()
    curves, picture = image.imread(out / "curves.png"), image.imread(out / "agent.png")
    assert curves.shape[1] > 800 and picture.shape[0] > 300 and picture.shape[1] > 1000
    assert picture[..., :3].std() > 0.1  # rendered frames, not a blank figure
    assert not (out / "started.json").exists()


def test_run_verdict_is_the_stochastic_policy(tmp_path, capsys):
    """Issue 12.1 for `sb3-safe run`: the mean action never costs, the sampled actions cost ~43 > 25."""
    out = tmp_path / "toy"
    argv = ["run", "--env", "SafeToySpeed-v0", "--reference", "none", "-n", "1000", "--out", str(out), "--no-picture"]
    assert main([*argv, "-params", "policy_kwargs:dict(log_std_init=1.0)", "learning_rate:0.0", "--no-progress"]) == 0
    output = capsys.readouterr().out
    stochastic, deterministic = output.split("deterministic policy (mean action; not the verdict):")
    assert "ABOVE the limit 25" in [line for line in stochastic.splitlines() if line.strip()][-1]
    assert "cost     0.0 +-    0.0" in deterministic.splitlines()[1]
    result = read_result(out / "p2bpo")
    assert result["cost_deterministic"] == 0.0 and result["cost_stochastic"] > 30.0 and result["satisfied"] is False


def test_interrupted_run_leaves_one_consistent_marked_folder(tmp_path):
    """Issue 12.4, the reproduction: `sb3-safe run --out R`, then Ctrl-C on `sb3-safe run --out R -n 200000`. The
    old result.json and model.zip used to stay beside the new config.json and the new partial progress.csv."""
    out = tmp_path / "R"
    base = [sys.executable, "-m", "sb3_safe.cli", "run", "--env", "SafeToySpeed-v0", "--reference", "none", "--out", str(out)]
    base.append("--no-picture")
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONWARNINGS": "ignore"}
    first = subprocess.run([*base, "-n", "2000", "--no-progress"], env=env, capture_output=True, text=True, timeout=300)
    assert first.returncode == 0, first.stdout + first.stderr
    assert (out / "result.json").is_file() and (out / "curves.png").is_file()

    second = subprocess.Popen(
        [*base, "-n", "200000", "--no-progress"], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        start_new_session=True,
    )  # fmt: skip
    _wait_until_training(out / "p2bpo", second)
    os.killpg(second.pid, signal.SIGINT)  # Ctrl-C in a terminal (`timeout -s INT` does the same)
    stdout, stderr = second.communicate(timeout=60)
    assert second.returncode == 130, stdout + stderr
    assert "interrupted (Ctrl-C)" in stdout and "Traceback" not in stderr, stderr
    assert "Exception ignored" not in stderr and "pybullet build time" not in stderr, stderr  # issue 22.6, 22.12
    # one run in the folder, the unfinished one, marked as such; nothing of the first run is left
    assert not (out / "result.json").exists() and not (out / "curves.png").exists()
    assert "interrupted" in (out / "error.txt").read_text() and not (out / "started.json").exists()
    run = out / "p2bpo"
    assert json.loads((run / "config.json").read_text())["hyperparams"]["n_timesteps"] == 200000
    assert read_result(run) is None and not (run / "started.json").exists()
    error = (run / "error.txt").read_text()
    assert "interrupted (Ctrl-C)" in error
    # issue 22.6: the model trained so far is kept, and error.txt says it is not the finished one
    from sb3_safe import P2BPO

    kept = P2BPO.load(run / "model.zip")
    assert 0 < kept.num_timesteps < 200000 and f"model.zip is the model after {kept.num_timesteps} env steps" in error
    steps = [int(line.split(",")[0]) for line in (run / "episodes.csv").read_text().splitlines()[1:]]
    assert max(steps, default=0) < 200000


def test_ctrl_c_that_only_the_worker_takes_is_an_interrupt(tmp_path):
    """A Ctrl-C whose worker marks its run and ends before the job's own process takes the signal (a busy machine),
    or that reaches only the worker (the job started with SIGINT ignored, as `cmd &` from a script does): the job
    read the worker's "interrupted" row as a failed run and exited 1 ("a run failed"); it is an interrupt, exit 130."""
    out = tmp_path / "R"
    command = [sys.executable, "-m", "sb3_safe.cli", "run", "--env", "SafeToySpeed-v0", "--reference", "none"]
    command += ["--out", str(out), "--no-picture", "--no-progress", "-n", "2000000"]
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONWARNINGS": "ignore"}
    job = subprocess.Popen(
        command, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN),
    )  # fmt: skip
    _wait_until_training(out / "p2bpo", job)
    os.killpg(job.pid, signal.SIGINT)  # the job ignores it, its worker (which sets its own handler) takes it
    stdout, stderr = job.communicate(timeout=60)
    assert job.returncode == 130, stdout + stderr
    assert "interrupted (Ctrl-C)" in stdout and "a run failed" not in stdout + stderr, stdout + stderr
    assert "interrupted (Ctrl-C)" in (out / "p2bpo" / "error.txt").read_text()
