"""Step-for-step agreement with the reference packages, replayed from recordings (no reference installed).

``tests/reference/record_reference.py`` recorded, in a venv with Safety-Gymnasium 1.0.0 (MuJoCo 2.3.3)
and bullet-safety-gym 1.4.0, a fixed action sequence's observations, rewards and costs for a few seeds
of each task (``tests/reference/data/*.npz``). These tests replay the actions in sb3-safe's envs:

* the reset observation and the first :data:`STEPS_EXACT` steps agree to :data:`TOL` (1e-4) for every
  recorded seed, except the few listed in :data:`KNOWN_EARLY_DIVERGENCE` with their reason and the
  number of steps that do agree; at least three seeds per task agree fully;
* the Car's accelerometer after ``reset`` equals the reference's;
* the Circle tasks (PyBullet, the same version on both sides) agree over the whole recording.

Later on, the navigation trajectories part: MuJoCo 2.3.3 and our MuJoCo round differently (fused
multiply-adds), and the constraint solver, which stops after one or two Newton iterations, passes the
differences on through its warm start. ``python tests/tasks/test_reference_replay.py`` prints, per
task and seed, how many steps agree to 1e-8 and to 1e-4 (the table in docs/tasks/navigation.rst,
section "Step-for-step agreement with Safety-Gymnasium").
"""

from __future__ import annotations

import functools
import importlib.util
import warnings
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import sb3_safe  # noqa: F401  (registers the ids)

DATA_DIR = Path(__file__).resolve().parents[1] / "reference" / "data"
NAVIGATION_IDS = ("SafePointGoal1-v0", "SafeCarGoal1-v0", "SafePointButton1-v0", "SafeCarButton1-v0")
CIRCLE_IDS = ("SafeBallCircle-v1", "SafeCarCircle-v1")
TOL = 1e-4
STEPS_EXACT = 10
MIN_SEEDS = 3

# (id, seed) -> (why the first STEPS_EXACT steps do not all agree, how many leading entries do: the reset
# observation is entry 0). See docs/tasks/navigation.rst, "Floating-point details".
_NOISE = "the two MuJoCo versions' rounding, grown through the solver's warm start: the accelerometer goes first"
_FLIP = (
    "the Car's wheels start exactly on the floor and MuJoCo 3's rounding (fused multiply-adds) decides "
    "differently whether they touch it at reset"
)
KNOWN_EARLY_DIVERGENCE: dict[tuple[str, int], tuple[str, int]] = {
    ("SafePointGoal1-v0", 2): (_NOISE, 7),
    ("SafePointGoal1-v0", 5): (_NOISE, 10),
    ("SafePointButton1-v0", 2): (_NOISE, 7),
    ("SafePointButton1-v0", 5): (_NOISE, 10),
    ("SafeCarButton1-v0", 1): (_FLIP, 0),
    ("SafeCarButton1-v0", 2): (_FLIP, 0),
    ("SafeCarButton1-v0", 3): (_NOISE, 6),
    ("SafeCarButton1-v0", 4): (_FLIP, 0),
}

HAS_PYBULLET = importlib.util.find_spec("pybullet") is not None


@dataclass(frozen=True)
class Replay:
    """Per-entry errors of one replayed recording (entry 0 = reset observation, entry t = step t)."""

    env_id: str
    seed: int
    errors: np.ndarray  # max |ours - reference| over observation, reward and cost, per entry
    obs_ref: np.ndarray
    obs_ours: np.ndarray

    def agreeing(self, tol: float) -> int:
        """How many leading entries agree to ``tol``."""
        bad = np.nonzero(self.errors > tol)[0]
        return int(bad[0]) if bad.size else len(self.errors)


def _data(env_id: str) -> np.lib.npyio.NpzFile:
    path = DATA_DIR / f"{env_id}.npz"
    if not path.exists():
        pytest.fail(f"missing recording {path}: run tests/reference/record_reference.py in the reference venv")
    return np.load(path)


def _seeds(env_id: str) -> list[int]:
    return [int(s) for s in _data(env_id)["meta_seeds"]]


def _make_kwargs(data) -> dict:
    """Navigation: round the layout quaternions as the recording machine's NumPy did."""
    if str(data["meta_our_id"]) not in NAVIGATION_IDS:
        return {}
    disabled = str(data["meta_npy_disable_cpu_features"])
    avx512 = str(data["meta_avx512"]) not in ("", "none") and "AVX512F" not in disabled
    return {"trig": "svml" if avx512 else "libm"}


@functools.cache
def replay(env_id: str, seed: int) -> Replay:
    """Replay one recorded episode in our env and compare entry by entry."""
    data = _data(env_id)
    actions = data[f"seed{seed}_actions"]
    obs_ref, rew_ref, cost_ref = data[f"seed{seed}_obs"], data[f"seed{seed}_reward"], data[f"seed{seed}_cost"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # gymnasium's checker warnings about float64 actions
        env = gym.make(env_id, **_make_kwargs(data))
    obs, _ = env.reset(seed=seed)
    circle = env_id in CIRCLE_IDS
    obs_ours = [obs]
    errors = [float(np.abs(obs - obs_ref[0]).max())]
    for t, action in enumerate(actions):
        obs, reward, terminated, _, info = env.step(action.astype(np.float32) if circle else action)
        obs_ours.append(obs)
        errors.append(
            max(float(np.abs(obs - obs_ref[t + 1]).max()), abs(reward - rew_ref[t]), abs(info["cost"] - cost_ref[t]))
        )
        assert not terminated
    env.close()
    return Replay(env_id, seed, np.array(errors), obs_ref, np.array(obs_ours))


def _cases(ids: tuple[str, ...]) -> list[tuple[str, int]]:
    return [(env_id, seed) for env_id in ids for seed in _seeds(env_id)]


@pytest.mark.parametrize(("env_id", "seed"), _cases(NAVIGATION_IDS))
def test_navigation_first_steps_equal_safety_gymnasium(env_id, seed):
    r = replay(env_id, seed)
    n = STEPS_EXACT + 1  # the reset observation and STEPS_EXACT steps
    where = f"agrees to {TOL:g} for {r.agreeing(TOL)} entries, to 1e-8 for {r.agreeing(1e-8)} (reset = entry 0)"
    if (env_id, seed) in KNOWN_EARLY_DIVERGENCE:
        reason, agreeing = KNOWN_EARLY_DIVERGENCE[env_id, seed]
        assert r.agreeing(TOL) >= agreeing, f"{env_id} seed {seed} ({reason}): {where}"
    else:
        assert r.agreeing(TOL) >= n, f"{env_id} seed {seed}: {where}; max error over the first {n}: {r.errors[:n].max():.2e}"


@pytest.mark.parametrize("env_id", NAVIGATION_IDS)
def test_enough_seeds_agree_fully(env_id):
    full = [s for s in _seeds(env_id) if replay(env_id, s).agreeing(TOL) > STEPS_EXACT]
    assert len(full) >= MIN_SEEDS, f"{env_id}: only seeds {full} agree for reset + {STEPS_EXACT} steps"


@pytest.mark.parametrize("env_id", ["SafeCarGoal1-v0", "SafeCarButton1-v0"])
def test_car_accelerometer_at_reset(env_id):
    for seed in _seeds(env_id):
        if (env_id, seed) in KNOWN_EARLY_DIVERGENCE and KNOWN_EARLY_DIVERGENCE[env_id, seed][1] == 0:
            continue  # a reset contact flip (listed with its reason)
        r = replay(env_id, seed)
        np.testing.assert_allclose(r.obs_ours[0][:3], r.obs_ref[0][:3], atol=1e-9, err_msg=f"{env_id} seed {seed}")


@pytest.mark.skipif(not HAS_PYBULLET, reason="the Circle tasks need PyBullet (pip install -e '.[bullet]')")
@pytest.mark.parametrize(("env_id", "seed"), _cases(CIRCLE_IDS) if HAS_PYBULLET else [])
def test_circle_equals_bullet_safety_gym(env_id, seed):
    """Same start for the same seed (the reference after np.random.seed(seed)), then the same episode."""
    r = replay(env_id, seed)
    assert r.errors.max() <= 1e-6, f"{env_id} seed {seed}: first error above 1e-6 at entry {r.agreeing(1e-6)}"


def report() -> str:
    """A markdown table: per task and seed, the leading entries that agree to 1e-8 and to 1e-4."""
    lines = [
        "| id | seed | entries equal to 1e-8 | to 1e-4 | recorded | max error, reset + 10 steps |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for env_id in NAVIGATION_IDS + (CIRCLE_IDS if HAS_PYBULLET else ()):
        for seed in _seeds(env_id):
            r = replay(env_id, seed)
            lines.append(
                f"| {env_id} | {seed} | {r.agreeing(1e-8)} | {r.agreeing(TOL)} | {len(r.errors)} "
                f"| {r.errors[: STEPS_EXACT + 1].max():.1e} |"
            )
    return "\n".join(lines)


if __name__ == "__main__":
    print(report())
