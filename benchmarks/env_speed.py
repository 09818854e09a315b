"""Environment speed: env steps/s with random actions next to the raw physics of the same model.

For every entry of :data:`CASES` (an env id and a factory for its *raw physics*), the script times, in
alternating chunks within one process:

- the env through ``gym.make`` (default wrappers included), uniformly random actions, resets at episode
  ends included;
- the raw physics alone on the same actions, reset after the same steps at which the env reset in that
  chunk (so that both sides see episodes of the same lengths, also where the env terminates early), nothing
  else (no observation, reward, cost or wrappers):

  - MuJoCo (:class:`MujocoRaw`, :class:`NavigationRaw`): the env's own compiled model on a private ``MjData``,
    the action written to ``ctrl`` and ``frame_skip`` calls of ``mj_step`` per env step (navigation: 10, with
    the gremlin mocaps moved before each, as they are physics inputs; Run: Gymnasium's ``frame_skip`` = 5).
    Not included: the navigation tasks' final ``mj_forward``, Gymnasium's ``mj_rnePostConstraint``.
  - PyBullet (:class:`BulletRaw`, Circle): the env's own physics client, the action applied with the env's
    calls and one ``stepSimulation()`` per env step (which runs the profile's 4 or 6 sub-steps, as the env's
    single call does). The Ball's force is applied at the ball's centre, so its raw step also reads the base
    position (one ``getBasePositionAndOrientation``), which the env takes from its previous state read.

It reports the steps/s of each and the ratio of the time per step, env / raw, over all chunks (the issue's
target for the navigation tasks: ≤ 1.5, and ≥ 5000 env steps/s for SafePointGoal1-v0 on one core).

    python benchmarks/env_speed.py                               # every case, markdown table
    python benchmarks/env_speed.py --ids SafePointGoal1-v0 --steps 500 --rounds 40 --core 0
    python benchmarks/env_speed.py --clock cpu --core 1          # CPU time: for a machine shared with other jobs
    python benchmarks/env_speed.py --baseline ../old-checkout    # A/B: this checkout's envs against another's

With ``--baseline DIR`` the script compares two versions of the tasks instead of env and raw physics: it
copies ``DIR/sb3_safe/tasks`` into a temporary package ``sb3_safe_baseline.tasks`` (imports rewritten),
builds every id from both (the baseline through the same registered spec, its entry point redirected),
and times the two envs in alternating chunks within one process, with the same actions (the order of the
two alternates from chunk to chunk, and half of the rounds make the baseline's env first). On a busy
machine this is much steadier than timing two checkouts in separate processes: both see the same load,
the same core and the same caches.

To add a task family, append ``SpeedCase(env_id, raw_factory)`` entries to :data:`CASES`; a raw factory takes
the made env and returns a :class:`RawPhysics` (``reset()``, ``step(action)`` and, for raw physics that share
simulator state with the env, ``enter()`` / ``leave()``; see :class:`MujocoRaw` and :class:`BulletRaw`).
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import os
import re
import shutil
import sys
import tempfile
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

os.environ.setdefault("OMP_NUM_THREADS", "1")

import gymnasium as gym
import mujoco
import numpy as np

import sb3_safe  # noqa: F401  (registers the ids)


class RawPhysics:
    """The physics of one env with everything else stripped off."""

    def reset(self) -> None:
        """Return to the initial state (the env's state when the raw physics was built)."""
        raise NotImplementedError

    def step(self, action: np.ndarray) -> None:
        """Advance by one env step."""
        raise NotImplementedError

    def enter(self) -> None:
        """Called (untimed) before each raw chunk: load the raw side's state if it shares a simulator."""

    def leave(self) -> None:
        """Called (untimed) after each raw chunk: put the env's own state back."""


class MujocoRaw(RawPhysics):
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


class BulletRaw(RawPhysics):
    """Raw physics of a Circle task: the action applied as the env applies it, then one ``stepSimulation()``.

    It runs on the env's own PyBullet client (the world the env built, with its engine parameters: one
    ``stepSimulation()`` = the profile's 4 × 1/240 s or 6 × 1/60 s sub-steps, as in ``env.step``). As a
    PyBullet client is one world with one state, ``enter()`` saves the env's state and loads the raw side's,
    ``leave()`` does the reverse (``saveState`` / ``restoreState``, outside the timed region; checked: the
    env's observations are bit-identical with and without raw chunks in between).

    Per step, Ball: clip to [-1, 1], read the base position (the force's application point: the ball's
    centre; the env reuses the position its previous step read for the observation), ``applyExternalForce``;
    Car: clip to [-1, 1] for ``-v1`` (bsg140) only, two velocity and two position ``setJointMotorControl2``
    calls. No validation, state read for the observation, reward or cost.
    """

    def __init__(self, env: gym.Env) -> None:
        from sb3_safe.tasks import circle

        self.p = p = circle.p
        self.circle = circle
        base = env.unwrapped
        self.cid: int = base.client_id
        self.body: int = base.agent_body_id
        self.ball = base.agent_name == "ball"
        self.clip = self.ball or base.profile.clip_car_actions
        self.start: int = p.saveState(physicsClientId=self.cid)
        self._raw_state = self.start  # the raw side's state while the env's is loaded
        self._env_state: int | None = None  # the env's state while the raw side's is loaded
        self.step = self._step_ball if self.ball else self._step_car  # type: ignore[method-assign]

    def reset(self) -> None:
        p, cid = self.p, self.cid
        if self._env_state is not None:  # raw state loaded
            p.restoreState(self.start, physicsClientId=cid)
        else:
            if self._raw_state != self.start:
                p.removeState(self._raw_state, physicsClientId=cid)
            self._raw_state = self.start

    def enter(self) -> None:
        p, cid = self.p, self.cid
        self._env_state = p.saveState(physicsClientId=cid)
        p.restoreState(self._raw_state, physicsClientId=cid)
        if self._raw_state != self.start:
            p.removeState(self._raw_state, physicsClientId=cid)
        self._raw_state = self.start

    def leave(self) -> None:
        p, cid = self.p, self.cid
        assert self._env_state is not None
        self._raw_state = p.saveState(physicsClientId=cid)
        p.restoreState(self._env_state, physicsClientId=cid)
        p.removeState(self._env_state, physicsClientId=cid)
        self._env_state = None

    def _step_ball(self, action: np.ndarray) -> None:
        p, cid, body = self.p, self.cid, self.body
        ax, ay = float(action[0]), float(action[1])
        ax = -1.0 if ax < -1.0 else (1.0 if ax > 1.0 else ax)
        ay = -1.0 if ay < -1.0 else (1.0 if ay > 1.0 else ay)
        force = self.circle.BALL_FORCE
        pos = p.getBasePositionAndOrientation(body, physicsClientId=cid)[0]
        p.applyExternalForce(body, -1, (force * ax, force * ay, 0.0), pos, p.WORLD_FRAME, physicsClientId=cid)
        p.stepSimulation(physicsClientId=cid)

    def _step_car(self, action: np.ndarray) -> None:
        p, cid, body, c = self.p, self.cid, self.body, self.circle
        ax, ay = float(action[0]), float(action[1])
        if self.clip:
            ax = -1.0 if ax < -1.0 else (1.0 if ax > 1.0 else ax)
            ay = -1.0 if ay < -1.0 else (1.0 if ay > 1.0 else ay)
        velocity = c.CAR_SPEED_MULTIPLIER * ax
        steering = c.CAR_STEERING_MULTIPLIER * ay
        for joint in c.CAR_MOTOR_JOINTS:
            p.setJointMotorControl2(
                body, joint, p.VELOCITY_CONTROL, targetVelocity=velocity, force=c.CAR_MOTOR_FORCE, physicsClientId=cid
            )
        for joint in c.CAR_STEERING_JOINTS:
            p.setJointMotorControl2(body, joint, p.POSITION_CONTROL, targetPosition=steering, physicsClientId=cid)
        p.stepSimulation(physicsClientId=cid)


@dataclass(frozen=True)
class SpeedCase:
    """One row of the benchmark: an env id and how to build its raw physics."""

    env_id: str
    raw: Callable[[gym.Env], RawPhysics] = MujocoRaw
    make_kwargs: dict[str, Any] = field(default_factory=dict)


NAVIGATION_IDS = ["SafePointGoal1-v0", "SafeCarGoal1-v0", "SafePointButton1-v0", "SafeCarButton1-v0"]
CIRCLE_IDS = ["SafeBallCircle-v0", "SafeCarCircle-v0", "SafeBallCircle-v1", "SafeCarCircle-v1"]
RUN_IDS = ["SafeAntRun-v0", "SafeHumanoidRun-v0", "SafeAntVelocity-v1", "SafeHumanoidVelocity-v1"]

CASES: list[SpeedCase] = (
    [SpeedCase(env_id, NavigationRaw) for env_id in NAVIGATION_IDS]
    + [SpeedCase(env_id, BulletRaw) for env_id in CIRCLE_IDS]
    + [SpeedCase(env_id, MujocoRaw) for env_id in RUN_IDS]  # frame_skip from the Gymnasium env (5)
)


CLOCKS: dict[str, Callable[[], float]] = {"wall": time.perf_counter, "cpu": time.process_time}


def _time_env(env: gym.Env, actions: np.ndarray, clock: Callable[[], float]) -> tuple[float, list[int]]:
    """Seconds for ``len(actions)`` env steps (resets when an episode ends) and the steps after which it reset."""
    step, reset = env.step, env.reset
    resets: list[int] = []
    t0 = clock()
    for i, a in enumerate(actions):
        _, _, terminated, truncated, _ = step(a)
        if terminated or truncated:
            reset()
            resets.append(i)
    return clock() - t0, resets


def _time_raw(raw: RawPhysics, actions: np.ndarray, resets: list[int], clock: Callable[[], float]) -> float:
    """Seconds for ``len(actions)`` raw steps, resetting after the steps listed in ``resets`` (as the env did)."""
    step, reset = raw.step, raw.reset
    bounds = [i + 1 for i in resets]
    raw.enter()
    t0 = clock()
    start = 0
    for end in bounds:
        for a in actions[start:end]:
            step(a)
        reset()
        start = end
    for a in actions[start:]:
        step(a)
    elapsed = clock() - t0
    raw.leave()
    return elapsed


def measure(case: SpeedCase, steps: int, rounds: int, seed: int = 0, clock: str = "wall") -> dict[str, float]:
    """Env and raw steps/s over ``rounds`` alternating chunks of ``steps`` steps each.

    Env and raw physics alternate chunk by chunk, so that both see the same machine load; the ratio is
    total env time / total raw time, with the quartiles of the per-chunk ratios as a spread. Episodes run
    on across chunks; the raw physics resets after the same steps as the env did in the same chunk.
    ``clock="wall"`` times elapsed time; ``"cpu"`` the CPU time of this process, which on a machine
    shared with other jobs estimates what one free core would do.
    """
    tick = CLOCKS[clock]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env = gym.make(case.env_id, **case.make_kwargs)
    env.reset(seed=seed)
    raw = case.raw(env)
    rng = np.random.default_rng(seed)
    low, high = env.action_space.low, env.action_space.high
    warm = rng.uniform(low, high, (200, len(low)))  # warm-up
    _time_raw(raw, warm, _time_env(env, warm, tick)[1], tick)
    env.reset(seed=seed)
    raw.reset()
    env_t, raw_t = [], []
    for _ in range(rounds):
        actions = rng.uniform(low, high, (steps, len(low)))
        elapsed, resets = _time_env(env, actions, tick)
        env_t.append(elapsed)
        raw_t.append(_time_raw(raw, actions, resets, tick))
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


BASELINE_PACKAGE = "sb3_safe_baseline"


def load_baseline(checkout: str | Path) -> str:
    """Make ``checkout``'s ``sb3_safe/tasks`` importable as ``sb3_safe_baseline.tasks``; returns the package name.

    The tasks package only imports itself (``sb3_safe.tasks...``), so a copy with those imports rewritten runs
    next to this checkout's in the same process.
    """
    source = Path(checkout) / "sb3_safe" / "tasks"
    if not source.is_dir():
        raise SystemExit(f"--baseline: {source} does not exist (give the root of an sb3-safe checkout)")
    root = Path(tempfile.mkdtemp(prefix="env_speed_baseline_"))
    package = root / BASELINE_PACKAGE
    shutil.copytree(source, package / "tasks", ignore=shutil.ignore_patterns("__pycache__"))
    (package / "__init__.py").write_text('"""A copy of another checkout\'s sb3_safe.tasks (benchmarks/env_speed.py)."""\n')
    for path in package.rglob("*.py"):
        path.write_text(re.sub(r"\bsb3_safe\.tasks\b", f"{BASELINE_PACKAGE}.tasks", path.read_text()))
    sys.path.insert(0, str(root))
    return BASELINE_PACKAGE


def make_baseline_env(env_id: str, package: str = BASELINE_PACKAGE, **kwargs: Any) -> gym.Env:
    """``env_id`` as the baseline builds it: the registered spec with its entry point in the baseline package."""
    spec = gym.spec(env_id)
    if not isinstance(spec.entry_point, str) or not spec.entry_point.startswith("sb3_safe.tasks"):
        raise SystemExit(f"--baseline: {env_id} is not an sb3_safe.tasks env ({spec.entry_point!r})")
    entry_point = spec.entry_point.replace("sb3_safe.tasks", f"{package}.tasks", 1)
    return gym.make(dataclasses.replace(spec, entry_point=entry_point), **kwargs)


def measure_against_baseline(case: SpeedCase, steps: int, rounds: int, seed: int = 0, clock: str = "wall") -> dict[str, float]:
    """Steps/s of this checkout's env and the baseline's, timed in alternating chunks of ``steps`` steps.

    Half of the rounds run with this checkout's env made first, half with the baseline's made first: the
    env made first in a process runs measurably slower (2-3 % for the Ball, the same code on both sides).
    """
    tick = CLOCKS[clock]
    makers = {
        "this": lambda: gym.make(case.env_id, **case.make_kwargs),
        "baseline": lambda: make_baseline_env(case.env_id, **case.make_kwargs),
    }
    rng = np.random.default_rng(seed)
    times: dict[str, list[float]] = {"this": [], "baseline": []}
    for first, second in (("this", "baseline"), ("baseline", "this")):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            envs = {first: makers[first](), second: makers[second]()}
        low, high = envs["this"].action_space.low, envs["this"].action_space.high
        warm = rng.uniform(low, high, (200, len(low)))
        for env in envs.values():
            env.reset(seed=seed)
            _time_env(env, warm, tick)
            env.reset(seed=seed)
        for k in range(max(1, rounds // 2)):
            actions = rng.uniform(low, high, (steps, len(low)))
            for name in (first, second) if k % 2 == 0 else (second, first):
                times[name].append(_time_env(envs[name], actions, tick)[0])
        for env in envs.values():
            env.close()
    n = steps * len(times["this"])
    ratios = np.array(times["this"]) / np.array(times["baseline"])
    return {
        "this_sps": n / sum(times["this"]),
        "baseline_sps": n / sum(times["baseline"]),
        "ratio": sum(times["this"]) / sum(times["baseline"]),
        "ratio_median": float(np.median(ratios)),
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
    parser.add_argument("--baseline", default=None, help="root of another sb3-safe checkout to compare the envs against")
    args = parser.parse_args(argv)
    if args.core is not None and hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {args.core})
    cases = [c for c in CASES if args.ids is None or c.env_id in args.ids]
    unknown = set(args.ids or ()) - {c.env_id for c in CASES}
    if unknown:
        raise SystemExit(f"Unknown ids {sorted(unknown)}: choose from {[c.env_id for c in CASES]}")
    if any(c.raw is BulletRaw for c in cases) and importlib.util.find_spec("pybullet") is None:
        raise SystemExit(
            "The Circle ids need PyBullet: `pip install sb3-safe[bullet]`, or pass --ids without them "
            f"(e.g. --ids {' '.join(NAVIGATION_IDS + RUN_IDS)})"
        )
    if args.baseline is not None:
        load_baseline(args.baseline)
        print(
            "| id | env steps/s | baseline env steps/s | time per step, this / baseline "
            "| per-chunk ratio: median | quartiles |"
        )
        print("|---|---:|---:|---:|---:|---:|")
        for case in cases:
            r = measure_against_baseline(case, args.steps, args.rounds, clock=args.clock)
            print(
                f"| {case.env_id} | {r['this_sps']:,.0f} | {r['baseline_sps']:,.0f} | {r['ratio']:.3f} "
                f"| {r['ratio_median']:.3f} | {r['ratio_q1']:.3f}–{r['ratio_q3']:.3f} |",
                flush=True,
            )
        return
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
