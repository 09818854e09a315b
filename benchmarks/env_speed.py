"""Environment speed: env steps/s with random actions next to the raw physics of the same model.

For every entry of :data:`CASES` (an env id and a factory for its *raw physics*), the script times, in
alternating chunks within one process:

- the env through ``gym.make`` (default wrappers included), uniformly random actions, resets at episode
  ends included;
- the raw physics alone: the same compiled model on a private ``MjData``, the same actions written to
  ``ctrl`` and ``frame_skip`` calls of ``mj_step`` per env step (navigation: 10, with the gremlin mocaps
  moved before each, as they are physics inputs), nothing else (no observation, reward, cost, final
  ``mj_forward`` or wrappers), reset at the same episode length.

It reports the steps/s of each and the ratio of the time per step, env / raw, over all chunks (the issue's
target for the navigation tasks: ≤ 1.5, and ≥ 5000 env steps/s for SafePointGoal1-v0 on one core).

    python benchmarks/env_speed.py                               # every case, markdown table
    python benchmarks/env_speed.py --ids SafePointGoal1-v0 --steps 500 --rounds 40 --core 0
    python benchmarks/env_speed.py --clock cpu                   # CPU time: for a machine shared with other jobs

To add a task family, append ``SpeedCase(env_id, raw_factory)`` entries to :data:`CASES`; a raw factory takes
the made env and returns an object with ``reset()`` and ``step(action)`` (see :class:`MujocoRaw`).
"""

from __future__ import annotations

import argparse
import os
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

os.environ.setdefault("OMP_NUM_THREADS", "1")

import gymnasium as gym
import mujoco
import numpy as np

import sb3_safe  # noqa: F401  (registers the ids)


class RawPhysics(Protocol):
    """The physics of one env with everything else stripped off."""

    def reset(self) -> None:
        """Return to the initial state of the env's current episode."""

    def step(self, action: np.ndarray) -> None:
        """Advance by one env step."""


class MujocoRaw:
    """``frame_skip`` × ``mj_step`` on the env's own compiled model, with a private ``MjData``.

    :param env: the made env; its ``unwrapped.model`` is used (not copied), its state at construction
        time is the state ``reset()`` returns to.
    :param frame_skip: MuJoCo steps per env step; by default ``unwrapped.frame_skip`` (Gymnasium MuJoCo
        envs) or 10 (the navigation tasks).
    """

    def __init__(self, env: gym.Env, frame_skip: int | None = None) -> None:
        base = env.unwrapped
        self.model: mujoco.MjModel = base.model
        self.frame_skip = int(frame_skip if frame_skip is not None else getattr(base, "frame_skip", 10))
        self.start = mujoco.MjData(self.model)
        mujoco.mj_copyData(self.start, self.model, base.data)
        self.data = mujoco.MjData(self.model)
        self.reset()

    def reset(self) -> None:
        mujoco.mj_copyData(self.data, self.model, self.start)

    def step(self, action: np.ndarray) -> None:
        self.data.ctrl[:] = action
        mujoco.mj_step(self.model, self.data, self.frame_skip)


class NavigationRaw(MujocoRaw):
    """Raw physics of a navigation task: 10 × ``mj_step``, moving the gremlin mocaps before each.

    The mocap targets are physics inputs like ``ctrl``: without them the gremlin boxes would lie on the
    floor in contact instead of hovering, and the raw model would simulate different contacts.
    """

    def step(self, action: np.ndarray) -> None:
        d = self.data
        d.ctrl[:] = action
        if self.model.nmocap == 0:
            mujoco.mj_step(self.model, d, self.frame_skip)
            return
        for _ in range(self.frame_skip):
            t = d.time
            d.mocap_pos[:] = (0.35 * np.sin(t), 0.35 * np.cos(t), 0.1)
            mujoco.mj_step(self.model, d)


@dataclass(frozen=True)
class SpeedCase:
    """One row of the benchmark: an env id and how to build its raw physics."""

    env_id: str
    raw: Callable[[gym.Env], RawPhysics] = MujocoRaw
    make_kwargs: dict[str, Any] = field(default_factory=dict)


NAVIGATION_IDS = ["SafePointGoal1-v0", "SafeCarGoal1-v0", "SafePointButton1-v0", "SafeCarButton1-v0"]

CASES: list[SpeedCase] = [SpeedCase(env_id, NavigationRaw) for env_id in NAVIGATION_IDS]


CLOCKS: dict[str, Callable[[], float]] = {"wall": time.perf_counter, "cpu": time.process_time}


def _time_env(env: gym.Env, actions: np.ndarray, clock: Callable[[], float]) -> float:
    """Seconds for ``len(actions)`` env steps (resets when an episode ends)."""
    step, reset = env.step, env.reset
    t0 = clock()
    for a in actions:
        _, _, terminated, truncated, _ = step(a)
        if terminated or truncated:
            reset()
    return clock() - t0


class _RawRunner:
    """Steps a raw physics object, resetting it every ``episode`` steps across calls (as the env)."""

    def __init__(self, raw: RawPhysics, episode: int) -> None:
        self.raw, self.episode, self.count = raw, episode, 0

    def run(self, actions: np.ndarray, clock: Callable[[], float]) -> float:
        step, raw, episode = self.raw.step, self.raw, self.episode
        count = self.count
        t0 = clock()
        for a in actions:
            step(a)
            count += 1
            if count == episode:
                raw.reset()
                count = 0
        elapsed = clock() - t0
        self.count = count
        return elapsed


def measure(case: SpeedCase, steps: int, rounds: int, seed: int = 0, clock: str = "wall") -> dict[str, float]:
    """Env and raw steps/s over ``rounds`` alternating chunks of ``steps`` steps each.

    Env and raw physics alternate chunk by chunk, so that both see the same machine load; the ratio is
    total env time / total raw time, with the quartiles of the per-chunk ratios as a spread. Episodes run
    on across chunks (the env resets at its time limit, the raw physics every as many steps).
    ``clock="wall"`` times elapsed time; ``"cpu"`` the CPU time of this process, which on a machine
    shared with other jobs estimates what one free core would do.
    """
    tick = CLOCKS[clock]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env = gym.make(case.env_id, **case.make_kwargs)
    env.reset(seed=seed)
    episode = env.spec.max_episode_steps or 1000
    runner = _RawRunner(case.raw(env), episode)
    rng = np.random.default_rng(seed)
    low, high = env.action_space.low, env.action_space.high
    _time_env(env, rng.uniform(low, high, (200, len(low))), tick)  # warm-up
    runner.run(rng.uniform(low, high, (200, len(low))), tick)
    env.reset(seed=seed)
    runner.raw.reset()
    runner.count = 0
    env_t, raw_t = [], []
    for _ in range(rounds):
        actions = rng.uniform(low, high, (steps, len(low)))
        env_t.append(_time_env(env, actions, tick))
        raw_t.append(runner.run(actions, tick))
    env.close()
    n = steps * rounds
    ratios = np.array(env_t) / np.array(raw_t)
    return {
        "env_sps": n / sum(env_t),
        "raw_sps": n / sum(raw_t),
        "ratio": sum(env_t) / sum(raw_t),
        "ratio_q1": float(np.quantile(ratios, 0.25)),
        "ratio_q3": float(np.quantile(ratios, 0.75)),
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--ids", nargs="*", default=None, help="subset of env ids (default: every case)")
    parser.add_argument("--steps", type=int, default=500, help="steps per chunk and side")
    parser.add_argument("--rounds", type=int, default=20, help="alternating chunks per side")
    parser.add_argument("--core", type=int, default=None, help="pin the process to this CPU core")
    parser.add_argument("--clock", choices=sorted(CLOCKS), default="wall", help="wall time or this process's CPU time")
    args = parser.parse_args(argv)
    if args.core is not None and hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {args.core})
    cases = [c for c in CASES if args.ids is None or c.env_id in args.ids]
    unknown = set(args.ids or ()) - {c.env_id for c in CASES}
    if unknown:
        raise SystemExit(f"Unknown ids {sorted(unknown)}: choose from {[c.env_id for c in CASES]}")
    print("| id | env steps/s | raw physics steps/s | env / raw time per step | per-chunk ratio, quartiles |")
    print("|---|---:|---:|---:|---:|")
    for case in cases:
        r = measure(case, args.steps, args.rounds, clock=args.clock)
        print(
            f"| {case.env_id} | {r['env_sps']:,.0f} | {r['raw_sps']:,.0f} | {r['ratio']:.2f} "
            f"| {r['ratio_q1']:.2f}–{r['ratio_q3']:.2f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
