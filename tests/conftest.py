"""Shared test settings: one torch thread (determinism, no oversubscription under pytest-xdist)."""

import os

import torch

# MuJoCo renders headless through EGL on this machine kind (gymnasium reads this when a renderer is created)
os.environ.setdefault("MUJOCO_GL", "egl")

torch.set_num_threads(1)
