"""Shared test settings: one torch thread (determinism, no oversubscription under pytest-xdist)."""

import torch

torch.set_num_threads(1)
