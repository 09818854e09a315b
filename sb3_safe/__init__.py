"""sb3-safe: safe (constrained) reinforcement learning for Stable-Baselines3.

Importing the package registers the task ids (``SafeToySpeed-v0``, ``SafePointGoal1-v0``, ...) with
gymnasium. It never imports rl_zoo3, ray or optuna (those live behind ``sb3_safe.zoo`` and ``sb3_safe.sweep``).
"""

import os

from sb3_safe.common.evaluation import evaluate_safe_policy
from sb3_safe.cppo_pid import CPPOPID
from sb3_safe.ipo import IPO
from sb3_safe.p2bpo import P2BPO
from sb3_safe.p3o import P3O
from sb3_safe.ppo_lag import PPOLag
from sb3_safe.tasks.registration import register_tasks

register_tasks()

with open(os.path.join(os.path.dirname(__file__), "version.txt")) as _file_handler:
    __version__ = _file_handler.read().strip()

__all__ = ["CPPOPID", "IPO", "P2BPO", "P3O", "PPOLag", "__version__", "evaluate_safe_policy"]
