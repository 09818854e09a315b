"""sb3-safe: safe (constrained) reinforcement learning for Stable-Baselines3.

Importing the package registers the task ids (``SafeToySpeed-v0``, ``SafePointGoal1-v0``, ...) with
gymnasium and **adds** ``"sb3_safe"`` **to the process-wide forkserver preload**
(``multiprocessing.set_forkserver_preload``; modules already listed stay), so that ``SubprocVecEnv`` workers know
the ids; ``SB3_SAFE_FORKSERVER_PRELOAD=0`` turns that off (``sb3_safe._bootstrap``;
``docs/guide/quickstart.rst``, "Subprocess envs and the forkserver preload"). It never imports rl_zoo3, ray or
optuna (those live behind ``sb3_safe.zoo`` and ``sb3_safe.sweep``).
"""

from sb3_safe._bootstrap import __version__
from sb3_safe.common.evaluation import evaluate_safe_policy
from sb3_safe.cppo_pid import CPPOPID
from sb3_safe.cpo import CPO
from sb3_safe.ddpg_lag import DDPGLag
from sb3_safe.focops import FOCOPS
from sb3_safe.ipo import IPO
from sb3_safe.p2bpo import P2BPO
from sb3_safe.p3o import P3O
from sb3_safe.pcpo import PCPO
from sb3_safe.ppo_lag import PPOLag
from sb3_safe.sac_lag import SACLag
from sb3_safe.td3_lag import TD3Lag
from sb3_safe.trpo_lag import TRPOLag
from sb3_safe.unconstrained_ppo import UnconstrainedPPO

__all__ = [
    "CPO",
    "CPPOPID",
    "FOCOPS",
    "IPO",
    "P2BPO",
    "P3O",
    "PCPO",
    "DDPGLag",
    "PPOLag",
    "SACLag",
    "TD3Lag",
    "TRPOLag",
    "UnconstrainedPPO",
    "__version__",
    "evaluate_safe_policy",
]
