"""sb3-safe: safe (constrained) reinforcement learning for Stable-Baselines3.

Importing the package registers the task ids (``SafeToySpeed-v0``, ``SafePointGoal1-v0``, ...) with
gymnasium. It never imports rl_zoo3, ray or optuna (those live behind ``sb3_safe.zoo`` and ``sb3_safe.sweep``).
"""

import multiprocessing.forkserver
import os

from sb3_safe.common.evaluation import evaluate_safe_policy
from sb3_safe.cppo_pid import CPPOPID
from sb3_safe.ipo import IPO
from sb3_safe.p2bpo import P2BPO
from sb3_safe.p3o import P3O
from sb3_safe.ppo_lag import PPOLag
from sb3_safe.tasks.registration import register_tasks
from sb3_safe.unconstrained_ppo import UnconstrainedPPO

register_tasks()


def _preload_in_forkserver() -> None:
    """Make SB3's ``SubprocVecEnv`` (forkserver start method) see our ids: its workers are forked from a
    server process that does not inherit this interpreter's imports, so the server preloads sb3_safe.
    (With ``start_method="spawn"``, use ids of the form ``"sb3_safe:SafeToySpeed-v0"``.)"""
    preload = list(getattr(multiprocessing.forkserver._forkserver, "_preload_modules", []))
    if "sb3_safe" not in preload:
        multiprocessing.set_forkserver_preload([*preload, "sb3_safe"])


_preload_in_forkserver()

with open(os.path.join(os.path.dirname(__file__), "version.txt")) as _file_handler:
    __version__ = _file_handler.read().strip()

__all__ = ["CPPOPID", "IPO", "P2BPO", "P3O", "PPOLag", "UnconstrainedPPO", "__version__", "evaluate_safe_policy"]
