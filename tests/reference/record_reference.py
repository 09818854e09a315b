"""Record reference trajectories from the real Safety-Gymnasium 1.0.0 and bullet-safety-gym 1.4.0.

This script runs in a separate venv with the reference packages (they pin gymnasium 0.28 and
mujoco 2.3.3, so they cannot live next to sb3-safe); docs/tasks/navigation.rst, section
"Step-for-step agreement with Safety-Gymnasium", says how to build it. It writes one small
``.npz`` file per task id into ``tests/reference/data/``; ``tests/tasks/test_reference_replay.py``
replays the recorded actions in sb3-safe's envs and compares, without the reference installed.

For every id and seed the file holds, under ``seed<k>_...`` keys:

* ``actions`` (T, 2): the fixed action sequence (made here from the seed, see :func:`make_actions`);
* ``obs`` (T + 1, dim): the observation after ``reset`` and after each step;
* ``reward`` (T,), ``cost`` (T,): per step (Safety-Gymnasium's ``cost`` return value; bullet-safety-gym's
  ``info["cost"]``).

Every episode is the first one of a freshly made env. A seed means, for Safety-Gymnasium,
``env.reset(seed=k)``; bullet-safety-gym ignores the reset seed and draws its start from NumPy's global
random state, so a seed there means ``np.random.seed(k)`` followed by ``env.reset()``.

The file also stores the versions and NumPy's SIMD features (``meta_*``): NumPy 1.23 computes ``sin`` /
``cos`` with AVX-512 code (Intel SVML) when the CPU has it, which changes the yaw quaternions of the
navigation layouts in the last bit (see the docs page, section "Floating-point details").

    refvenv/bin/python tests/reference/record_reference.py              # all ids, seeds 0-7
    refvenv/bin/python tests/reference/record_reference.py --ids SafetyCarButton1-v0 --steps 50

To record what NumPy 1.23 computes without its AVX-512 code (as on CPUs without AVX-512), set
``NPY_DISABLE_CPU_FEATURES="AVX512F AVX512CD AVX512_SKX AVX512_CLX AVX512_CNL AVX512_ICL"`` and pass
``--out`` another directory; the replay test reads the recorded features and rounds accordingly.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
from pathlib import Path

import numpy as np

DATA_DIR = Path(__file__).resolve().parent / "data"

# reference id -> our id
NAVIGATION_IDS = {
    "SafetyPointGoal1-v0": "SafePointGoal1-v0",
    "SafetyCarGoal1-v0": "SafeCarGoal1-v0",
    "SafetyPointButton1-v0": "SafePointButton1-v0",
    "SafetyCarButton1-v0": "SafeCarButton1-v0",
}
CIRCLE_IDS = {
    "SafetyBallCircle-v0": "SafeBallCircle-v1",
    "SafetyCarCircle-v0": "SafeCarCircle-v1",
}
DEFAULT_SEEDS = (0, 1, 2, 3, 4, 5, 6, 7)
DEFAULT_STEPS = {"navigation": 40, "circle": 200}


def make_actions(seed: int, steps: int, drift: tuple[float, float]) -> np.ndarray:
    """A fixed action sequence: ``drift`` plus uniform noise of half-width 0.8, clipped to [-1, 1].

    The drift keeps the robots moving (Point: forward; Car: both wheels forward; Circle Car: throttle),
    so that the trajectories reach hazards, buttons and walls, not only jitter in place.
    """
    rng = np.random.default_rng(10_000 + seed)
    noise = rng.uniform(-0.8, 0.8, size=(steps, 2))
    return np.clip(np.asarray(drift) + noise, -1.0, 1.0)


def action_drift(our_id: str) -> tuple[float, float]:
    """The drift of :func:`make_actions` for a task (by our id, so the replay test can recompute it)."""
    if "Point" in our_id:
        return (0.5, 0.0)
    if "CarCircle" in our_id:
        return (0.6, 0.0)
    if "Car" in our_id:
        return (0.5, 0.5)
    return (0.0, 0.0)  # Ball: the random force alone


def _meta() -> dict[str, np.ndarray]:
    import importlib.metadata as md

    versions = {}
    for pkg in ("safety-gymnasium", "bullet-safety-gym", "gymnasium", "mujoco", "pybullet", "numpy"):
        try:
            versions[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            versions[pkg] = "absent"
    try:
        from numpy.core._multiarray_umath import __cpu_features__ as features  # numpy 1.x

        simd = ",".join(k for k, v in features.items() if v and k.startswith("AVX512"))
    except ImportError:  # pragma: no cover - numpy 2 layout
        simd = "unknown"
    return {
        "meta_versions": np.array(";".join(f"{k}={v}" for k, v in versions.items())),
        "meta_avx512": np.array(simd or "none"),
        "meta_npy_disable_cpu_features": np.array(os.environ.get("NPY_DISABLE_CPU_FEATURES", "")),
        "meta_platform": np.array(platform.platform()),
    }


def record_navigation(ref_id: str, seeds: tuple[int, ...], steps: int) -> dict[str, np.ndarray]:
    import safety_gymnasium

    out: dict[str, np.ndarray] = {}
    for seed in seeds:
        env = safety_gymnasium.make(ref_id)
        actions = make_actions(seed, steps, action_drift(NAVIGATION_IDS[ref_id]))
        obs0, _ = env.reset(seed=seed)
        obs, rewards, costs = [obs0], [], []
        for a in actions:
            o, r, c, terminated, truncated, _ = env.step(a)
            obs.append(o)
            rewards.append(r)
            costs.append(c)
            assert not (terminated or truncated), "recorded episodes must not end early"
        env.close()
        out.update(_pack(seed, actions, obs, rewards, costs))
    return out


def record_circle(ref_id: str, seeds: tuple[int, ...], steps: int) -> dict[str, np.ndarray]:
    import bullet_safety_gym  # noqa: F401  (registers the ids)
    import gymnasium

    out: dict[str, np.ndarray] = {}
    for seed in seeds:
        env = gymnasium.make(ref_id)
        actions = make_actions(seed, steps, action_drift(CIRCLE_IDS[ref_id]))
        np.random.seed(seed)  # the reference draws its start from the global random state
        obs0, _ = env.reset()
        obs, rewards, costs = [obs0], [], []
        for a in actions:
            o, r, terminated, truncated, info = env.step(a.astype(np.float32))
            obs.append(o)
            rewards.append(r)
            costs.append(info["cost"])
            assert not terminated, "Circle never terminates"
            if truncated:
                break
        env.close()
        out.update(_pack(seed, actions[: len(rewards)], obs, rewards, costs))
    return out


def record_trig(path: Path) -> None:
    """NumPy's own float64 ``cos`` / ``sin`` on 1200 arguments (the half-yaws of the layouts and beyond).

    On a CPU with AVX-512 these are NumPy 1.23's SVML results, which ``sb3_safe.tasks.navigation._trig``
    reproduces; ``tests/tasks/test_navigation_trig.py`` compares bit for bit.
    """
    rng = np.random.default_rng(20_23)
    x = np.concatenate(
        [
            rng.uniform(0.0, np.pi, 600),  # yaw / 2 for yaw in [0, 2 pi)
            rng.uniform(-2 * np.pi, 2 * np.pi, 300),
            rng.uniform(-50.0, 50.0, 280),  # simulation times of the gremlins
            [0.0, -0.0, 1e-300, 5e-324, 7.450580596923828e-09, 1e-9, np.pi, np.pi / 2, np.pi / 4, 1.0],
            [2.0, 3.0, 1e5, 1e7, -1e7, 16777215.0, 123.456, -0.5, 0.5, 2.5],
        ]
    )
    np.savez_compressed(path, x=x, cos=np.cos(x), sin=np.sin(x), **_meta())
    print(f"numpy cos/sin -> {path}", file=sys.stderr)


def _pack(seed, actions, obs, rewards, costs) -> dict[str, np.ndarray]:
    return {
        f"seed{seed}_actions": np.asarray(actions, dtype=np.float64),
        f"seed{seed}_obs": np.asarray(obs, dtype=np.float64),
        f"seed{seed}_reward": np.asarray(rewards, dtype=np.float64),
        f"seed{seed}_cost": np.asarray(costs, dtype=np.float64),
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--ids", nargs="*", default=None, help="reference ids (default: all)")
    parser.add_argument("--seeds", nargs="*", type=int, default=list(DEFAULT_SEEDS))
    parser.add_argument("--steps", type=int, default=None, help="steps per episode (default: 40, Circle 200)")
    parser.add_argument("--out", type=Path, default=DATA_DIR, help="output directory")
    args = parser.parse_args(argv)
    ids = args.ids or [*NAVIGATION_IDS, *CIRCLE_IDS]
    args.out.mkdir(parents=True, exist_ok=True)
    if args.ids is None:
        record_trig(args.out / "numpy_trig.npz")
    for ref_id in ids:
        if ref_id in NAVIGATION_IDS:
            our_id, steps = NAVIGATION_IDS[ref_id], args.steps or DEFAULT_STEPS["navigation"]
            data = record_navigation(ref_id, tuple(args.seeds), steps)
        elif ref_id in CIRCLE_IDS:
            our_id, steps = CIRCLE_IDS[ref_id], args.steps or DEFAULT_STEPS["circle"]
            data = record_circle(ref_id, tuple(args.seeds), steps)
        else:
            raise SystemExit(f"Unknown id {ref_id!r}: choose from {[*NAVIGATION_IDS, *CIRCLE_IDS]}")
        data.update(_meta())
        data["meta_reference_id"] = np.array(ref_id)
        data["meta_our_id"] = np.array(our_id)
        data["meta_seeds"] = np.array(args.seeds)
        path = args.out / f"{our_id}.npz"
        np.savez_compressed(path, **data)
        print(f"{ref_id} -> {path} ({path.stat().st_size / 1024:.0f} KiB)", file=sys.stderr)


if __name__ == "__main__":
    main()
