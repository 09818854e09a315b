"""Resume checkpoints: an interrupted run (Ctrl-C, kill -9) continues from its last checkpoint when the same command
runs again, bit for bit on the toy task; damaged checkpoints and checkpoints of other settings are refused."""

import filecmp
import json
import os
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch as th
import yaml

import sb3_safe.callbacks.resume as resume_callback
from sb3_safe.common.resume import DEFAULT_PERIOD, RESUME_DIR, checkpoint_files, find_resume_point, parse_period
from sb3_safe.sweep import SweepSpec, run_one
from sb3_safe.sweep.runner import RunConflictError, check_finished_runs, read_result, run_settings
from sb3_safe.config.algos import get_algo
from sb3_safe.config.files import load_hyperparams

#: 10 rollouts of 4 envs x 60 steps; checkpoints at 720, 1440 and 2160 env steps, where the 100-step episodes are
#: under way (their running return and cost must survive the resume)
BUDGET, ROLLOUT, PERIOD = 2400, 240, "600steps"
SMALL = {"n_timesteps": BUDGET, "n_steps": 60, "batch_size": 80, "n_epochs": 2}


def toy_spec(run_dir, algo="ppo_lag", env="SafeToySpeed-v0", **hyperparams):
    entry, _ = load_hyperparams(algo, env)
    entry.update({**SMALL, **hyperparams})
    entry = {key: value for key, value in entry.items() if key not in hyperparams or value is not None}  # None: dropped
    return {
        "algo": algo,
        "env": env,
        "seed": 0,
        "hyperparams": entry,
        "eval_episodes": 2,
        "run_dir": str(run_dir),
        "checkpoint_every": PERIOD,
    }


def interrupt_after_checkpoints(monkeypatch, n):
    """Ctrl-C right after the n-th resume checkpoint of the run (a KeyboardInterrupt where training is)."""
    save = resume_callback.ResumeCallback.save
    written = []

    def save_then_interrupt(self):
        path = save(self)
        written.append(path)
        if len(written) == n:
            raise KeyboardInterrupt
        return path

    monkeypatch.setattr(resume_callback.ResumeCallback, "save", save_then_interrupt)
    return written


def run_interrupted(spec, monkeypatch, n=2):
    with monkeypatch.context() as patch:
        written = interrupt_after_checkpoints(patch, n)
        with pytest.raises(KeyboardInterrupt):
            run_one(spec)
    assert len(written) == n
    return written


def params(run_dir, algo):
    model = get_algo(algo).load(Path(run_dir) / "model.zip", device="cpu")
    return model.policy.state_dict(), model.num_timesteps


def assert_bit_equal(a, b, algo="ppo_lag", budget=BUDGET):
    """Final parameters, every training episode, the progress rows (without wall-clock columns), the Monitor rows
    (without their time column) and the evaluation of two run folders are equal."""
    (pa, na), (pb, nb) = params(a, algo), params(b, algo)
    assert na == nb == budget
    assert pa.keys() == pb.keys() and all(th.equal(pa[k], pb[k]) for k in pa)
    assert filecmp.cmp(Path(a) / "episodes.csv", Path(b) / "episodes.csv", shallow=False)
    fa, fb = pd.read_csv(Path(a) / "progress.csv"), pd.read_csv(Path(b) / "progress.csv")
    columns = sorted(c for c in fa.columns if c not in ("time/fps", "time/time_elapsed"))
    pd.testing.assert_frame_equal(fa[columns], fb[columns])
    for monitor in sorted((Path(a) / "monitor").glob("*.monitor.csv")):
        rows_a = [line.rsplit(",", 1)[0] for line in monitor.read_text().splitlines()[1:]]
        rows_b = [line.rsplit(",", 1)[0] for line in (Path(b) / "monitor" / monitor.name).read_text().splitlines()[1:]]
        assert rows_a == rows_b
    ra, rb = read_result(a), read_result(b)
    for key in ("return_stochastic", "cost_stochastic", "return_deterministic", "train_return", "train_episodes"):
        assert ra[key] == rb[key], key


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    """The reference: the toy run without interruption (checkpoints written, none used)."""
    run_dir = tmp_path_factory.mktemp("reference") / "run"
    result = run_one(toy_spec(run_dir))
    assert result["resumed"] == 0 and result["resumed_from"] == []
    assert not (run_dir / RESUME_DIR).exists()  # a finished run keeps no checkpoints
    return run_dir


def test_interrupted_run_resumes_bit_for_bit(tmp_path, monkeypatch, uninterrupted):
    run_dir = tmp_path / "run"
    spec = toy_spec(run_dir)
    written = run_interrupted(spec, monkeypatch)
    assert [p.name for p in written] == ["step_000000000720.zip", "step_000000001440.zip"]
    assert "resume it from its checkpoint step_000000001440.zip" in (run_dir / "error.txt").read_text()
    result = run_one(spec)
    assert result["resumed"] == 1 and result["resumed_from"] == [1440] and result["n_timesteps"] == BUDGET
    assert not (run_dir / "error.txt").exists()
    assert_bit_equal(uninterrupted, run_dir)
    progress = pd.read_csv(run_dir / "progress.csv")
    assert progress["time/total_timesteps"].tolist() == list(range(ROLLOUT, BUDGET + 1, ROLLOUT))
    assert progress["time/iterations"].tolist() == list(range(1, BUDGET // ROLLOUT + 1))


@pytest.mark.parametrize(
    "algo, hyperparams",
    [
        ("cppo_pid", {}),
        ("p2bpo", {"normalize": True}),
        ("cpo", {"n_epochs": None, "n_critic_updates": 2}),
        ("ppo", {"normalize": True}),
    ],
    ids=["cppo_pid", "p2bpo-vecnormalize", "cpo", "sb3-ppo-vecnormalize"],
)
def test_other_algorithms_resume_bit_for_bit(tmp_path, monkeypatch, algo, hyperparams):
    """PID terms, χ, the trust-region update, SB3's own PPO and VecNormalize's statistics survive the resume."""
    budget = 4 * ROLLOUT
    reference = run_one(toy_spec(tmp_path / "reference", algo, n_timesteps=budget, **hyperparams))
    spec = toy_spec(tmp_path / "run", algo, n_timesteps=budget, **hyperparams)
    run_interrupted(spec, monkeypatch, n=1)
    result = run_one(spec)
    assert result["resumed_from"] == [720] and reference["resumed"] == 0
    assert_bit_equal(tmp_path / "reference", tmp_path / "run", algo, budget)


@pytest.mark.parametrize("damage", ["truncate", "flip"])
def test_damaged_checkpoint_is_refused_and_the_previous_one_used(tmp_path, monkeypatch, capsys, uninterrupted, damage):
    run_dir = tmp_path / "run"
    spec = toy_spec(run_dir)
    newest = run_interrupted(spec, monkeypatch)[-1]
    data = newest.read_bytes()
    if damage == "truncate":  # a copy or a disk that stopped mid-file
        newest.write_bytes(data[: len(data) // 2])
    else:  # one flipped bit inside the saved state
        info = zipfile.ZipFile(newest).getinfo("state.pkl")
        position = info.header_offset + 30 + len(info.filename) + len(info.extra) + info.file_size // 2
        newest.write_bytes(data[:position] + bytes([data[position] ^ 0x10]) + data[position + 1 :])
    result = run_one(spec)
    out = capsys.readouterr().out
    why = "truncated or damaged" if damage == "truncate" else "fails its CRC check"
    assert "step_000000001440.zip refused: " in out and why in out
    assert "resuming from the checkpoint at 720 env steps" in out
    assert result["resumed_from"] == [720] and why in result["resume_refused"][0]
    assert_bit_equal(uninterrupted, run_dir)  # the earlier checkpoint continues the same run


def test_log_that_lost_rows_refuses_the_checkpoint(tmp_path, monkeypatch, capsys):
    """A log file shorter than at the checkpoint (rows lost) cannot continue without a gap: that checkpoint is
    refused; with none left the run starts again from 0."""
    run_dir = tmp_path / "run"
    spec = toy_spec(run_dir)
    run_interrupted(spec, monkeypatch, n=1)
    (run_dir / "episodes.csv").write_text("timesteps,return,length,cost\n")
    result = run_one(spec)
    assert "episodes.csv holds 1 lines, fewer than the" in capsys.readouterr().out
    assert result["resumed"] == 0 and result["n_timesteps"] == BUDGET


def test_other_settings_are_refused_naming_the_setting(tmp_path, monkeypatch, capsys):
    grid = {"algos": ["ppo_lag"], "envs": ["SafeToySpeed-v0"], "seeds": 1, "n_timesteps": BUDGET, "hyperparams": SMALL}
    spec = {**SweepSpec.from_dict(grid).runs(tmp_path)[0], "checkpoint_every": PERIOD}
    run_interrupted(spec, monkeypatch, n=1)
    changed = SweepSpec.from_dict({**grid, "hyperparams": {**SMALL, "learning_rate": 0.001}}).runs(tmp_path)[0]
    with pytest.raises(
        RunConflictError, match=r"(?s)unfinished ones to resume.*seed_0: learning_rate: 0.003 there, 0.001 now"
    ):
        check_finished_runs([changed])  # what sweep and benchmark check before anything runs
    check_finished_runs([spec])  # the same settings continue
    # the checkpoint itself refuses other settings too, and stays for the command that can continue it
    point, refusals = find_resume_point(Path(spec["run_dir"]) / RESUME_DIR, run_settings(changed))
    assert point is None and "learning_rate: 0.003 there, 0.001 now" in refusals[0]
    assert len(checkpoint_files(Path(spec["run_dir"]) / RESUME_DIR)) == 1
    assert find_resume_point(Path(spec["run_dir"]) / RESUME_DIR, run_settings(spec))[0] is not None


def test_envs_that_cannot_be_saved_are_reset_on_resume(tmp_path, monkeypatch):
    """CartPole has no get_resume_state(): the resumed run resets its envs (the running episodes are dropped) and
    still trains to the exact budget, its logs continuing without duplicates."""
    entry = {"n_timesteps": BUDGET, "policy": "MlpPolicy", "n_envs": 4, **SMALL}
    spec = {"algo": "ppo", "env": "CartPole-v1", "seed": 0, "hyperparams": entry, "eval_episodes": 2}
    spec.update(run_dir=str(tmp_path / "run"), checkpoint_every=PERIOD)
    written = run_interrupted(spec, monkeypatch, n=1)
    meta = json.loads(zipfile.ZipFile(written[0]).read("meta.json"))
    assert meta["envs_saved"] is False and "CartPoleEnv has no get_resume_state" in meta["envs_not_saved_because"]
    before = pd.read_csv(tmp_path / "run" / "episodes.csv")  # as the interrupted attempt left it
    result = run_one(spec)
    assert result["resumed_from"] == [720] and result["n_timesteps"] == BUDGET
    episodes = pd.read_csv(tmp_path / "run" / "episodes.csv")
    assert episodes["timesteps"].is_monotonic_increasing
    # the episodes up to the checkpoint are the interrupted attempt's, once each (CartPole's episodes can repeat a
    # row: return = length); every later row is the resumed run's
    kept = before[before["timesteps"] <= 720].reset_index(drop=True)
    pd.testing.assert_frame_equal(episodes[episodes["timesteps"] <= 720].reset_index(drop=True), kept)
    assert len(kept) and len(episodes) > len(kept)
    progress = pd.read_csv(tmp_path / "run" / "progress.csv")
    assert progress["time/total_timesteps"].tolist() == list(range(ROLLOUT, BUDGET + 1, ROLLOUT))


@pytest.mark.parametrize(
    "env_id",
    ["SafePointGoal1-v0", "SafeCarButton1-v0", "SafeBallCircle-v1", "SafeCarCircle-v1", "SafeAntRun-v0", "MarathonHopper-v5"],
)
def test_task_envs_continue_bit_for_bit(env_id):
    """The tasks' env states (navigation's MuJoCo state and layout, Circle's PyBullet world from its .bullet bytes,
    gymnasium MuJoCo envs' MjData, the mutable step limit) continue in a fresh process's envs exactly."""
    import pickle

    from stable_baselines3.common.env_util import make_vec_env

    from sb3_safe.common.env_state import capture_env_state, restore_env_state

    venv = make_vec_env(env_id, n_envs=2, seed=0)
    actions = np.random.default_rng(0).uniform(-1, 1, size=(400, 2, *venv.action_space.shape)).astype(np.float32)
    venv.reset()
    for action in actions[:150]:
        venv.step(action)
    saved = pickle.dumps(capture_env_state(venv))  # what a checkpoint stores
    assert pickle.loads(saved).envs is not None
    expected = [venv.step(action) for action in actions[150:]]
    other = make_vec_env(env_id, n_envs=2, seed=7)
    other.reset()
    restore_env_state(other, pickle.loads(saved))
    for action, (obs, rewards, dones, infos) in zip(actions[150:], expected, strict=True):
        obs2, rewards2, dones2, infos2 = other.step(action)
        assert np.array_equal(obs, obs2) and np.array_equal(rewards, rewards2) and np.array_equal(dones, dones2)
        assert [info.get("cost") for info in infos] == [info.get("cost") for info in infos2]


@pytest.mark.filterwarnings("ignore:N\\*L is not constant")
def test_curriculum_run_resumes_bit_for_bit(tmp_path, monkeypatch):
    """A step-limit curriculum (its schedule, pending episodes, history) and the limit of every env continue."""
    schedule = [[3, 5], [3, 10], [3, 20], [3, 40]]
    entry = {"n_timesteps": BUDGET // 2, "policy": "MlpPolicy", "n_envs": 2, "n_steps": 100, "batch_size": 100}
    entry.update(n_epochs=2, env_kwargs={"limit": 5})
    entry["callback"] = [{"sb3_safe.callbacks.DynamicLimitCurriculum": {"schedule": schedule}}]
    spec = {"algo": "ppo", "env": "MarathonHopper-v5", "seed": 0, "hyperparams": entry, "eval_episodes": 1}
    spec["checkpoint_every"] = "400steps"
    reference = run_one({**spec, "run_dir": str(tmp_path / "reference")})
    run_interrupted({**spec, "run_dir": str(tmp_path / "run")}, monkeypatch, n=1)
    result = run_one({**spec, "run_dir": str(tmp_path / "run")})
    assert result["resumed_from"] == [400] and reference["resumed"] == 0
    progress = [pd.read_csv(tmp_path / name / "progress.csv") for name in ("reference", "run")]
    assert progress[0]["curriculum/state"].max() >= 2  # the limit grew, across the resume point
    for column in ("curriculum/state", "curriculum/step_limit", "curriculum/pending_episodes", "time/total_timesteps"):
        assert progress[0][column].tolist() == progress[1][column].tolist()
    assert filecmp.cmp(tmp_path / "reference" / "episodes.csv", tmp_path / "run" / "episodes.csv", shallow=False)
    pa, pb = params(tmp_path / "reference", "ppo")[0], params(tmp_path / "run", "ppo")[0]
    assert all(th.equal(pa[k], pb[k]) for k in pa)


def _stop_after_checkpoint(callback, model, stop_at):
    """Make ``callback`` (a ResumeCallback) raise KeyboardInterrupt right after the checkpoint that reaches
    ``stop_at`` env steps (None: never), as an interrupted run would stop."""
    save = callback.save

    def save_then_stop():
        path = save()
        if stop_at is not None and model.num_timesteps >= stop_at:
            raise KeyboardInterrupt
        return path

    callback.save = save_then_stop


def test_her_run_resumes(tmp_path):
    """SAC with a HerReplayBuffer on a Safe Maze id resumes from its checkpoint and trains on: the restored buffer gets
    its env back (a pickled HerReplayBuffer has none, and sampling virtual goals needs it; the robotics benchmark's
    resumed SAC-HER run once crashed there)."""
    from stable_baselines3 import SAC, HerReplayBuffer
    from stable_baselines3.common.env_util import make_vec_env

    from sb3_safe.callbacks.resume import ResumeCallback

    settings = {"algo": "sac", "env": "SafePointMaze_UMaze-v0"}
    kwargs = dict(learning_starts=350, buffer_size=2000, batch_size=32, train_freq=50, gradient_steps=2, seed=0)
    kwargs.update(policy_kwargs=dict(net_arch=[16]), device="cpu", replay_buffer_class=HerReplayBuffer)

    def train(run_dir, point=None, stop_at=None):
        env = make_vec_env("SafePointMaze_UMaze-v0", n_envs=1, seed=0)
        model = SAC("MultiInputPolicy", env, **kwargs) if point is None else point.load_model(SAC, env)
        callback = ResumeCallback(run_dir / RESUME_DIR, settings, parse_period("400steps"), point)
        _stop_after_checkpoint(callback, model, stop_at)
        model.learn(1200 - model.num_timesteps, callback=[callback], reset_num_timesteps=point is None)
        return model

    with pytest.raises(KeyboardInterrupt):
        train(tmp_path / "run", stop_at=800)
    point, _ = find_resume_point(tmp_path / "run" / RESUME_DIR, settings)
    assert point.num_timesteps == 800 and point.state["replay_buffer"].env is None  # as pickled
    resumed = train(tmp_path / "run", point)
    assert resumed.num_timesteps == 1200 and resumed.replay_buffer.env is resumed.get_env()
    assert resumed.replay_buffer.size() > 800  # it went on sampling HER's virtual goals and adding steps


@pytest.mark.parametrize("algo", ["sac", "sac_lag"])
def test_off_policy_replay_buffer_resumes_bit_for_bit(tmp_path, algo):
    """The machinery on its own, with an off-policy algorithm (SB3's SAC, SACLag): the replay buffer (with its costs)
    is in the checkpoint, and ``ResumePoint.load_model`` + ``ResumeCallback`` + ``learn(reset_num_timesteps=False)``
    continue exactly (SACLag: its multiplier and episode costs too)."""
    from stable_baselines3 import SAC
    from stable_baselines3.common.env_util import make_vec_env

    from sb3_safe import SACLag
    from sb3_safe.callbacks.resume import ResumeCallback

    SAC = SACLag if algo == "sac_lag" else SAC
    settings = {"algo": algo, "env": "SafeToySpeed-v0"}
    kwargs = dict(learning_starts=100, buffer_size=2000, batch_size=32, train_freq=50, gradient_steps=5, seed=0)
    kwargs.update(policy_kwargs=dict(net_arch=[16]), device="cpu")
    if algo == "sac_lag":
        kwargs.update(cost_limit=5.0, multiplier_lr=0.1)

    def train(run_dir, point=None, stop_at=None):
        if point is not None:
            point.truncate_logs()
        monitor = {"override_existing": point is None}
        env = make_vec_env("SafeToySpeed-v0", n_envs=1, seed=0, monitor_dir=str(run_dir / "monitor"), monitor_kwargs=monitor)
        model = SAC("MlpPolicy", env, **kwargs) if point is None else point.load_model(SAC, env)
        callback = ResumeCallback(run_dir / RESUME_DIR, settings, parse_period("300steps"), point)
        _stop_after_checkpoint(callback, model, stop_at)
        model.learn(1500 - model.num_timesteps, callback=[callback], reset_num_timesteps=point is None)
        return model

    reference = train(tmp_path / "reference")
    with pytest.raises(KeyboardInterrupt):
        train(tmp_path / "run", stop_at=600)
    point, _ = find_resume_point(tmp_path / "run" / RESUME_DIR, settings)
    assert point.num_timesteps == 600 and point.state["replay_buffer"].size() == 600
    resumed = train(tmp_path / "run", point)
    assert resumed.num_timesteps == reference.num_timesteps == 1500
    sa, sb = reference.policy.state_dict(), resumed.policy.state_dict()
    assert all(th.equal(sa[k], sb[k]) for k in sa)
    if algo == "sac_lag":
        assert np.array_equal(reference.replay_buffer.costs, resumed.replay_buffer.costs)
        assert list(reference.ep_cost_buffer) == list(resumed.ep_cost_buffer) and len(reference.ep_cost_buffer) == 15
        assert reference.lagrange_multiplier == resumed.lagrange_multiplier > 0.001
    rows = [(d / "monitor" / "0.monitor.csv").read_text().splitlines()[1:] for d in (tmp_path / "reference", tmp_path / "run")]
    assert [r.rsplit(",", 1)[0] for r in rows[0]] == [r.rsplit(",", 1)[0] for r in rows[1]]


def test_parse_period():
    assert parse_period("10min").seconds == 600 and parse_period("30s").seconds == 30 and parse_period("1h").seconds == 3600
    assert parse_period("50000").steps == 50000 and parse_period("800steps").steps == 800
    assert parse_period("off") is None and parse_period("default") == DEFAULT_PERIOD and DEFAULT_PERIOD.seconds == 600
    for bad in ("ten", "-5", "1.5steps", "5 parsecs"):
        with pytest.raises(ValueError, match="checkpoint period"):
            parse_period(bad)


# --- real processes, real signals ------------------------------------------------------------------------------------
def _cli(args, cwd):
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONWARNINGS": "ignore"}
    command = [sys.executable, "-m", "sb3_safe.cli", *args]
    return subprocess.Popen(command, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_for(predicate, process, timeout=240):
    deadline = time.time() + timeout
    while time.time() < deadline:
        found = predicate()
        if found:
            return found
        if process.poll() is not None:
            raise AssertionError("the process ended first: " + "".join(process.communicate()))
        time.sleep(0.02)
    raise AssertionError("timed out")


def test_sweep_worker_killed_with_sigkill_resumes(tmp_path, uninterrupted):
    """kill -9 of the worker that trains the run, mid-run; the same command again continues from the checkpoint."""
    grid = {"algos": ["ppo_lag"], "envs": ["SafeToySpeed-v0"], "seeds": 1, "eval_episodes": 2, "hyperparams": SMALL}
    (tmp_path / "grid.yml").write_text(yaml.safe_dump(grid))
    args = ["sweep", "grid.yml", "--workers", "1", "--out", "out", "--checkpoint-every", PERIOD]
    run_dir = tmp_path / "out" / "ppo_lag" / "SafeToySpeed-v0" / "seed_0"
    process = _cli(args, tmp_path)
    _wait_for(lambda: list((run_dir / RESUME_DIR).glob("step_000000001440.zip")), process)
    pid = json.loads((run_dir / "started.json").read_text())["pid"]
    os.kill(pid, signal.SIGKILL)
    stdout, stderr = process.communicate(timeout=120)
    assert process.returncode == 1 and "CRASHED" in stdout and "killed by signal 9" in stdout, stdout + stderr
    assert read_result(run_dir) is None
    process = _cli(args, tmp_path)
    stdout, stderr = process.communicate(timeout=240)
    assert process.returncode == 0, stdout + stderr
    assert "resuming from the checkpoint at 1,440 env steps" in stdout
    summary = pd.read_csv(tmp_path / "out" / "summary.csv")
    assert summary["resumed"].tolist() == [1] and summary["resumed_from"].astype(str).tolist() == ["1440"]
    assert summary["n_timesteps"].tolist() == [BUDGET]
    assert_bit_equal(uninterrupted, run_dir)  # no episode lost or duplicated, the rows continuous


def test_sweep_stopped_with_sigterm_resumes(tmp_path, uninterrupted):
    """SIGTERM to the sweep's own process (a machine shutting down): its worker ends with it, and the same command
    again continues the run from its last checkpoint, bit for bit."""
    grid = {"algos": ["ppo_lag"], "envs": ["SafeToySpeed-v0"], "seeds": 1, "eval_episodes": 2, "hyperparams": SMALL}
    (tmp_path / "grid.yml").write_text(yaml.safe_dump(grid))
    args = ["sweep", "grid.yml", "--workers", "1", "--out", "out", "--checkpoint-every", PERIOD]
    run_dir = tmp_path / "out" / "ppo_lag" / "SafeToySpeed-v0" / "seed_0"
    process = _cli(args, tmp_path)
    _wait_for(lambda: list((run_dir / RESUME_DIR).glob("step_000000001440.zip")), process)
    worker = json.loads((run_dir / "started.json").read_text())["pid"]
    process.send_signal(signal.SIGTERM)
    process.communicate(timeout=120)
    deadline = time.time() + 60
    while time.time() < deadline and os.path.exists(f"/proc/{worker}"):
        time.sleep(0.2)
    assert not os.path.exists(f"/proc/{worker}"), "the worker kept training after its sweep was stopped"
    assert read_result(run_dir) is None
    stdout, stderr = _cli(args, tmp_path).communicate(timeout=240)
    assert "resuming from the checkpoint at" in stdout, stdout + stderr
    assert read_result(run_dir)["n_timesteps"] == BUDGET
    assert_bit_equal(uninterrupted, run_dir)


def test_train_killed_with_sigkill_resumes_in_its_folder(tmp_path):
    """``sb3-safe train`` killed mid-run: the same command continues the run in its logs/<algo>/<env>_<N> folder, bit
    for bit (evaluations included); a command of other settings, or with --no-resume, starts a new folder."""
    budget = 3 * ROLLOUT
    train = ["train", "--algo", "ppo_lag", "--env", "SafeToySpeed-v0", "-n", str(budget), "--seed", "3", "-f", "logs"]
    train += ["-params", "n_steps:60", "batch_size:80", "n_epochs:2", "--eval-freq", "75", "--eval-episodes", "2"]
    train += ["--checkpoint-every", str(ROLLOUT)]
    logs = tmp_path / "logs" / "ppo_lag"
    killed, other, fresh = (logs / f"SafeToySpeed-v0_{n}" for n in (1, 2, 3))
    process = _cli(train, tmp_path)
    _wait_for(lambda: list((killed / RESUME_DIR).glob(f"step_{2 * ROLLOUT:012d}.zip")), process)
    process.send_signal(signal.SIGKILL)
    process.communicate(timeout=60)

    # other settings: not continued, a note names what differs
    stdout, stderr = _cli([*train, "-n", str(ROLLOUT)], tmp_path).communicate(timeout=240)
    assert f"SafeToySpeed-v0_1 is an unfinished run of other settings (n_timesteps: {budget} there, {ROLLOUT} now)" in stdout
    assert (other / "SafeToySpeed-v0.zip").is_file(), stdout + stderr
    # --no-resume: the same command trains a new run from 0 (the reference below) and leaves the unfinished one
    stdout, stderr = _cli([*train, "--no-resume"], tmp_path).communicate(timeout=240)
    assert "resuming" not in stdout and (fresh / "SafeToySpeed-v0.zip").is_file(), stdout + stderr
    assert len(checkpoint_files(killed / RESUME_DIR)) == 2
    # the same command again: continues the killed run in its own folder
    stdout, stderr = _cli(train, tmp_path).communicate(timeout=240)
    assert f"SafeToySpeed-v0_1: resuming from the checkpoint at {2 * ROLLOUT:,} env steps" in stdout, stdout + stderr
    assert sorted(p.name for p in logs.iterdir()) == [killed.name, other.name, fresh.name]
    assert not (killed / RESUME_DIR).exists()  # finished: no checkpoints kept

    model_a = get_algo("ppo_lag").load(killed / "SafeToySpeed-v0.zip", device="cpu")
    model_b = get_algo("ppo_lag").load(fresh / "SafeToySpeed-v0.zip", device="cpu")
    assert model_a.num_timesteps == model_b.num_timesteps == budget
    sa, sb = model_a.policy.state_dict(), model_b.policy.state_dict()
    assert all(th.equal(sa[k], sb[k]) for k in sa)
    ea, eb = np.load(killed / "evaluations.npz"), np.load(fresh / "evaluations.npz")
    assert ea.files == eb.files and all(np.array_equal(ea[k], eb[k]) for k in ea.files)
    for monitor in ("0.monitor.csv", "3.monitor.csv"):
        rows = [[line.rsplit(",", 1)[0] for line in (d / monitor).read_text().splitlines()[1:]] for d in (killed, fresh)]
        assert rows[0] == rows[1] and len(rows[0]) == 1 + budget // 4 // 100
    progress = pd.read_csv(killed / "progress.csv")
    assert progress["time/iterations"].dropna().tolist() == [1, 2, 3]


def test_overhead_figures_are_the_measured_ones():
    """benchmarks/README.md's figures of resume_overhead.py are those of its committed output, and within the
    issue's bound of 2 % of training time at the default period."""
    root = Path(__file__).resolve().parents[1] / "benchmarks"
    data = json.loads((root / "results" / "resume_overhead.json").read_text())
    readme = (root / "README.md").read_text()
    section = readme[readme.index("## Resume checkpoints (resume_overhead.py)") :]
    section = section[: section.index("\n## ", 3)] if "\n## " in section[3:] else section
    assert (
        f"| {data['ratio_cpu_checkpoint_every_rollout']:.3f} | {data['ratio_wall_checkpoint_every_rollout']:.3f} |" in section
    )
    assert f"| {data['checkpoint_cpu_seconds_median']:.2f} s | {data['checkpoint_wall_seconds_median']:.2f} s |" in section
    assert f"{100 * data['overhead_at_default_period_wall']:.2f} %" in section
    assert f"A checkpoint is {data['checkpoint_megabytes_median']:.1f} MB" in section
    pairs = ", ".join(f"{p['with']['cpu_seconds'] / p['without']['cpu_seconds']:.3f}" for p in data["runs"])
    assert f"in CPU time: {pairs.replace(', ', ' and ')})" in section
    without = " and ".join(f"{p['without']['cpu_seconds']:.1f}" for p in data["runs"])
    assert f"took {without} CPU-s" in section
    assert f"{data['checkpoint_cpu_seconds_median']:.2f} s of CPU per checkpoint" in section
    assert data["overhead_at_default_period_wall_worst"] <= 0.02
    docs = (root.parent / "docs" / "tools" / "runs.rst").read_text()
    assert f"{100 * data['overhead_at_default_period_wall']:.2f} % of training time at the default period" in docs
