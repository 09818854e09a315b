"""Shared test settings: one torch thread (determinism, no oversubscription under pytest-xdist)."""

import os
import sys

import pytest
import torch

# MuJoCo renders headless through EGL on this machine kind (gymnasium reads this when a renderer is created)
os.environ.setdefault("MUJOCO_GL", "egl")

torch.set_num_threads(1)


@pytest.fixture(autouse=True)
def _no_rl_zoo3_in_process():
    """rl-zoo3 patches gymnasium's TimeLimit globally when imported, which changes every later test's envs:
    zoo code must run in subprocesses. Fail the test that imported it, not the one that trips over it."""
    yield
    assert sys.modules.get("rl_zoo3") is None, "this test imported rl_zoo3 in the test process; run the zoo in a subprocess"
