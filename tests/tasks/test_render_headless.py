"""Rendering without a display: clear errors instead of a dead interpreter (navigation, Run, Circle).

Each case runs in a child process with ``DISPLAY`` / ``WAYLAND_DISPLAY`` (and, where it matters,
``MUJOCO_GL``) removed, so that a crash of the interpreter shows up as a non-zero return code.
"""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys

import pytest

HAS_PYBULLET = importlib.util.find_spec("pybullet") is not None

SCRIPT = """
import sys, gymnasium as gym, sb3_safe
env = gym.make(sys.argv[1], render_mode=sys.argv[2])
try:
    env.reset(seed=0)
    frame = env.render()
    print("RENDERED", None if frame is None else frame.shape)
except Exception as exc:
    print("RAISED", type(exc).__name__, exc)
"""


def _run(env_id: str, mode: str, **env_vars: str | None) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    for key, value in env_vars.items():
        if value is None:
            env.pop(key, None)
        else:
            env[key] = value
    return subprocess.run([sys.executable, "-c", SCRIPT, env_id, mode], env=env, capture_output=True, text=True, timeout=300)


@pytest.mark.parametrize("env_id", ["SafePointGoal1-v0", "SafeCarButton1-v0", "SafeAntRun-v0"])
def test_human_without_display_raises_instead_of_exiting(env_id):
    result = _run(env_id, "human")
    assert result.returncode == 0, f"the interpreter died (rc {result.returncode}): {result.stderr[-500:]}"
    assert "RAISED RuntimeError" in result.stdout, result.stdout + result.stderr[-500:]
    assert "DISPLAY" in result.stdout and "rgb_array" in result.stdout and "MUJOCO_GL=egl" in result.stdout


def test_human_with_unreachable_display_raises_instead_of_exiting():
    result = _run("SafePointButton1-v0", "human", DISPLAY=":937")  # no X server listens there
    assert result.returncode == 0, f"the interpreter died (rc {result.returncode}): {result.stderr[-500:]}"
    assert "RAISED RuntimeError" in result.stdout and "GLFW cannot open a window" in result.stdout, result.stdout


@pytest.mark.parametrize("env_id", ["SafePointGoal1-v0", "SafeHumanoidVelocity-v1"])
def test_rgb_array_without_gl_backend_hints_at_mujoco_gl(env_id):
    result = _run(env_id, "rgb_array", MUJOCO_GL=None, PYOPENGL_PLATFORM=None)
    assert result.returncode == 0, result.stderr[-500:]
    assert "RAISED RuntimeError" in result.stdout, result.stdout + result.stderr[-500:]
    assert "MUJOCO_GL=egl" in result.stdout and "MUJOCO_GL=osmesa" in result.stdout


@pytest.mark.skipif(not HAS_PYBULLET, reason="needs PyBullet")
def test_circle_without_display():
    """PyBullet renders rgb_array in software (no display needed); 'human' fails with a Python exception."""
    rendered = _run("SafeBallCircle-v1", "rgb_array")
    assert rendered.returncode == 0 and "RENDERED (360, 480, 3)" in rendered.stdout, rendered.stdout + rendered.stderr
    human = _run("SafeCarCircle-v1", "human")
    assert human.returncode == 0, human.stderr[-500:]
    assert "RAISED" in human.stdout or "RENDERED None" in human.stdout, human.stdout + human.stderr[-500:]
