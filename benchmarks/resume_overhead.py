"""The cost of resume checkpoints, measured side by side on a real task with a packaged config.

Each repeat trains the same run (same seed, same config) twice, one right after the other: once without
checkpoints, once with a :class:`~sb3_safe.callbacks.ResumeCallback` that writes a checkpoint at every rollout
start (every rollout after the first: far more often than the default of every 10 minutes, so that the cost is
measurable). The order of the two alternates between repeats, so drifts of a shared machine hit both sides. It
reports, in CPU time of this process (steadier than wall time on a shared machine) and in wall time:

* the median over repeats of the paired ratio time(with checkpoints) / time(without);
* the time of one checkpoint, timed around each ``ResumeCallback.save`` (capture of the env states, ``model.save``,
  counting and syncing the logs, writing the file), and its size;
* the overhead at the default period: one checkpoint per 600 s of training, ``t_checkpoint / 600``.

    python benchmarks/resume_overhead.py --env SafePointGoal1-v0 --algo p2bpo --config-set paper --rollouts 3 --repeats 2

The default is the P2BPO paper profile on SafePointGoal1-v0 (10 envs x 3000 steps per rollout, the 10 navigation
envs' MuJoCo states in every checkpoint); about 5 CPU-minutes in all (1,500 env steps per CPU second).
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

import torch as th

from sb3_safe.callbacks import EpisodeLogCallback
from sb3_safe.callbacks.resume import ResumeCallback
from sb3_safe.common.resume import DEFAULT_PERIOD, CheckpointPeriod
from sb3_safe.config.files import load_hyperparams
from sb3_safe.config.build import build_model, process_hyperparams


def train_once(algo: str, env_id: str, config_set: str, rollouts: int, checkpoints: bool, seed: int) -> dict[str, Any]:
    """One training run of ``rollouts`` rollouts; with ``checkpoints``, one at every rollout start after the first."""
    entry, _ = load_hyperparams(algo, env_id, config_set=config_set)
    rollout = int(entry.get("n_steps", 1)) * int(entry.get("n_envs", 1))
    entry["n_timesteps"] = rollouts * rollout
    config = process_hyperparams(algo, env_id, entry, f"{algo} on {env_id}")
    with tempfile.TemporaryDirectory() as folder:
        run_dir = Path(folder)
        env = config.make_env(seed=seed, monitor_dir=str(run_dir / "monitor"))
        model = build_model(config, env, seed=seed)
        from stable_baselines3.common.logger import configure

        model.set_logger(configure(str(run_dir), ["csv"]))
        callbacks: list[Any] = [EpisodeLogCallback(run_dir / "episodes.csv")]
        saves: list[tuple[float, float]] = []
        sizes: list[int] = []
        if checkpoints:
            callback = ResumeCallback(run_dir / "resume", {"algo": algo, "env": env_id}, CheckpointPeriod(None, rollout))
            save = callback.save

            def timed_save() -> Path | None:
                cpu, wall = time.process_time(), time.perf_counter()
                path = save()
                saves.append((time.process_time() - cpu, time.perf_counter() - wall))
                if path is not None:
                    sizes.append(path.stat().st_size)
                return path

            callback.save = timed_save  # type: ignore[method-assign]
            callbacks.insert(0, callback)
        cpu, wall = time.process_time(), time.perf_counter()
        model.learn(config.n_timesteps, callback=callbacks)
        cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
        env.close()
    return {
        "checkpoints": checkpoints,
        "cpu_seconds": cpu,
        "wall_seconds": wall,
        "env_steps": int(model.num_timesteps),
        "n_checkpoints": len(saves),
        "checkpoint_cpu_seconds": [s[0] for s in saves],
        "checkpoint_wall_seconds": [s[1] for s in saves],
        "checkpoint_bytes": sizes,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", default="SafePointGoal1-v0")
    parser.add_argument("--algo", default="p2bpo")
    parser.add_argument("--config-set", default="paper", help="the packaged config set (default: the paper profile)")
    parser.add_argument("--rollouts", type=int, default=3, help="rollouts per run (checkpoints: one fewer)")
    parser.add_argument("--repeats", type=int, default=2, help="pairs of runs")
    parser.add_argument("--out", default=str(Path(__file__).parent / "results" / "resume_overhead.json"))
    args = parser.parse_args()
    th.set_num_threads(1)
    runs = []
    for repeat in range(args.repeats):
        order = (False, True) if repeat % 2 == 0 else (True, False)
        pair = {}
        for checkpoints in order:
            run = train_once(args.algo, args.env, args.config_set, args.rollouts, checkpoints, seed=repeat)
            pair[checkpoints] = run
            print(
                f"repeat {repeat} {'with' if checkpoints else 'without'} checkpoints: {run['cpu_seconds']:.1f} s CPU, "
                f"{run['wall_seconds']:.1f} s wall, {run['n_checkpoints']} checkpoints",
                flush=True,
            )
        runs.append(pair)
    ratio_cpu = statistics.median(p[True]["cpu_seconds"] / p[False]["cpu_seconds"] for p in runs)
    ratio_wall = statistics.median(p[True]["wall_seconds"] / p[False]["wall_seconds"] for p in runs)
    save_cpu = [s for p in runs for s in p[True]["checkpoint_cpu_seconds"]]
    save_wall = [s for p in runs for s in p[True]["checkpoint_wall_seconds"]]
    sizes = [s for p in runs for s in p[True]["checkpoint_bytes"]]
    period = float(DEFAULT_PERIOD.seconds or 0.0)
    summary = {
        "env": args.env,
        "algo": args.algo,
        "config_set": args.config_set,
        "rollouts": args.rollouts,
        "repeats": args.repeats,
        "env_steps_per_run": runs[0][False]["env_steps"],
        "ratio_cpu_checkpoint_every_rollout": ratio_cpu,
        "ratio_wall_checkpoint_every_rollout": ratio_wall,
        "checkpoint_cpu_seconds_median": statistics.median(save_cpu),
        "checkpoint_wall_seconds_median": statistics.median(save_wall),
        "checkpoint_wall_seconds_max": max(save_wall),
        "checkpoint_megabytes_median": statistics.median(sizes) / 1e6,
        "default_period_seconds": period,
        "overhead_at_default_period_wall": statistics.median(save_wall) / period,
        "overhead_at_default_period_wall_worst": max(save_wall) / period,
        "runs": [{"without": p[False], "with": p[True]} for p in runs],
        "torch_threads": th.get_num_threads(),
    }
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(summary, indent=2) + "\n")
    print(
        f"\n{args.algo} on {args.env}, {summary['env_steps_per_run']:,} env steps per run, {args.repeats} pairs:\n"
        f"  with a checkpoint at every rollout start / without: {ratio_cpu:.4f} (CPU), {ratio_wall:.4f} (wall)\n"
        f"  one checkpoint: {summary['checkpoint_wall_seconds_median']:.3f} s wall (max "
        f"{summary['checkpoint_wall_seconds_max']:.3f}), {summary['checkpoint_cpu_seconds_median']:.3f} s CPU, "
        f"{summary['checkpoint_megabytes_median']:.2f} MB\n"
        f"  at the default period (one per {period:.0f} s of training): "
        f"{100 * summary['overhead_at_default_period_wall']:.3f} % of training time "
        f"(worst checkpoint: {100 * summary['overhead_at_default_period_wall_worst']:.3f} %)\n"
        f"wrote {args.out}"
    )


if __name__ == "__main__":
    main()
