"""sb3-safe: safe (constrained) reinforcement learning for Stable-Baselines3.

Importing the package registers the task ids (``SafePointGoal1-v0``, ...) with gymnasium.
It never imports rl_zoo3, ray or optuna (those live behind ``sb3_safe.zoo`` and ``sb3_safe.sweep``).
"""

import os

from sb3_safe.tasks.registration import register_tasks

register_tasks()

with open(os.path.join(os.path.dirname(__file__), "version.txt")) as _file_handler:
    __version__ = _file_handler.read().strip()

__all__ = ["__version__"]
