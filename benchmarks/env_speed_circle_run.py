"""Environment speed of the Circle (PyBullet) and Run/Velocity (MuJoCo) tasks, next to their raw physics step.

For every id: env steps per second through ``gym.make`` (with its default wrappers) with uniformly random
actions, resets included, on one core, and, measured in the same rollout, the raw physics step of the same model
on the same states: the time spent inside ``p.stepSimulation()`` (Circle: all sub-steps of one env step) or
inside ``mujoco.mj_step`` (Run: ``frame_skip`` MuJoCo steps per env step), expressed as env-step equivalents
per second. (Timing the physics inside the rollout matters: a free-running physics loop drifts into states
unlike the env's, e.g. a fallen Humanoid with many contacts, and then measures something else.) The ratio
env/raw is the share of the step time spent in the physics engine; the rest is Python (action handling, state
reads, reward, cost, wrappers). For the Run ids the plain Gymnasium base env is timed as well.

    python benchmarks/env_speed_circle_run.py             # all eight ids, markdown table
    python benchmarks/env_speed_circle_run.py --steps 500 --ids SafeBallCircle-v0
"""

from __future__ import annotations

import argparse
import json
import os
import time
import warnings

os.environ.setdefault("OMP_NUM_THREADS", "1")

import gymnasium as gym
import numpy as np

import sb3_safe  # noqa: F401  (registers the ids)

CIRCLE_IDS = ["SafeBallCircle-v0", "SafeCarCircle-v0", "SafeBallCircle-v1", "SafeCarCircle-v1"]
RUN_IDS = ["SafeAntRun-v0", "SafeHumanoidRun-v0", "SafeAntVelocity-v1", "SafeHumanoidVelocity-v1"]
BASE_IDS = {
    "SafeAntRun-v0": "Ant-v4",
    "SafeHumanoidRun-v0": "Humanoid-v4",
    "SafeAntVelocity-v1": "Ant-v4",
    "SafeHumanoidVelocity-v1": "Humanoid-v4",
}


def _make(env_id: str) -> gym.Env:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "out of date" notices for v0/v4 ids
        return gym.make(env_id)


class _PhysicsTimer:
    """Wrap a module's physics step function and add up the wall time spent inside it."""

    def __init__(self, module, name: str) -> None:
        self.module, self.name, self.original = module, name, getattr(module, name)
        self.seconds = 0.0

    def __enter__(self) -> _PhysicsTimer:
        original, clock = self.original, time.perf_counter

        def timed(*args, **kwargs):
            start = clock()
            try:
                return original(*args, **kwargs)
            finally:
                self.seconds += clock() - start

        setattr(self.module, self.name, timed)
        return self

    def __exit__(self, *exc) -> None:
        setattr(self.module, self.name, self.original)


def rollout_speed(env: gym.Env, steps: int, seed: int = 0) -> tuple[float, float]:
    """(env steps/s, raw physics steps/s) of one random-action rollout, resets at episode ends included."""
    space = env.action_space
    actions = np.random.default_rng(seed).uniform(space.low, space.high, size=(steps, *space.shape)).astype(space.dtype)
    if hasattr(env.unwrapped, "client_id"):  # Circle: PyBullet
        import pybullet as physics_module

        name = "stepSimulation"
    else:
        import mujoco as physics_module

        name = "mj_step"
    env.reset(seed=seed)
    with _PhysicsTimer(physics_module, name) as timer:
        timer.seconds = 0.0
        start = time.perf_counter()
        for action in actions:
            _, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                env.reset()
        total = time.perf_counter() - start
    return steps / total, steps / timer.seconds


def measure(env_id: str, steps: int) -> dict[str, float | str]:
    env = _make(env_id)
    env_speed, raw_speed = rollout_speed(env, steps)
    env.close()
    row: dict[str, float | str] = {"id": env_id, "env_steps_per_s": env_speed, "raw_steps_per_s": raw_speed}
    row["ratio"] = env_speed / raw_speed
    if env_id in BASE_IDS:
        base = _make(BASE_IDS[env_id])
        row["base_env_steps_per_s"] = rollout_speed(base, steps)[0]
        base.close()
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3000, help="timed steps per measurement (default 3000)")
    parser.add_argument("--ids", nargs="+", default=CIRCLE_IDS + RUN_IDS, help="task ids to time")
    parser.add_argument("--json", help="also write the rows to this JSON file")
    args = parser.parse_args()
    try:  # one core, as the figures are reported
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    except (AttributeError, OSError):
        pass
    rows = [measure(env_id, args.steps) for env_id in args.ids]
    print("| id | env steps/s (random actions) | raw physics steps/s | env / raw | Gymnasium base env steps/s |")
    print("|---|---:|---:|---:|---:|")
    for r in rows:
        base = f"{r['base_env_steps_per_s']:,.0f}" if "base_env_steps_per_s" in r else "—"
        print(f"| {r['id']} | {r['env_steps_per_s']:,.0f} | {r['raw_steps_per_s']:,.0f} | {r['ratio']:.2f} | {base} |")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=2)


if __name__ == "__main__":
    main()
