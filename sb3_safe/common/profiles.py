"""Shared training profiles: SafePO-legacy's loop (the base of every ``paper_profile``) and the default actor rate.

``docs/algorithms/profiles.rst`` lists every value with the source line it was read from.
"""

from __future__ import annotations

from typing import Any

from stable_baselines3.common.utils import LinearSchedule
from torch import nn

#: The loop the P2BPO paper's experiments ran: SafePO-legacy (PKU-Alignment/Safe-Policy-Optimization @ 91f86a1,
#: ``safepo/algos/policy_gradient.py`` and ``safepo/cfgs/*.yaml``, Safety-Gym ``defaults`` sections) with the
#: appendix's Table 1 values. Every ``paper_profile`` builds on it; ``docs/algorithms/profiles.rst`` gives the
#: source line of each value and what the SB3 loop cannot reproduce.
SAFEPO_LEGACY_PROFILE: dict[str, Any] = {
    "n_steps": 30_000,  # steps per epoch (all MPI processes together)
    "learning_rate": LinearSchedule(3e-4, 0.0, 1.0),  # actor: Adam 3e-4 × (1 − epoch/epochs)
    "critic_learning_rate": 1e-4,  # appendix Table 1 (SafePO-legacy's own default is 1e-3), constant
    "gamma": 0.99,
    "gae_lambda": 0.95,  # reward and cost streams (the appendix: 0.97 on Ant Run only)
    "clip_range": 0.2,
    "cost_limit": 25.0,
    "ent_coef": 0.0,
    "normalize_advantage": True,
    "cost_adv_norm": "standardize",  # mean and std, despite the reference's "re-center" comment
    "ep_cost_source": "last_rollout",  # episodes that finished in the epoch's rollout
    "critic_l2_coef": 0.0,
    "max_grad_norm": None,  # use_max_grad_norm is off in the Safety-Gym sections
    "actor_epochs": 80,  # train_pi_iterations: full-batch Adam steps
    "actor_batch_size": None,
    "critic_epochs": 40,  # train_v_iterations
    "critic_batch_size": 1875,  # 16 minibatches of a 30 000-step rollout
    "target_kl": 2.0,  # hard-coded threshold of the legacy early stop (it practically never fires)
    "kl_check": "per_epoch_exact_dim_mean",  # KL(old‖new) averaged over batch and action dims, after each step
    "std_schedule": LinearSchedule(0.509, 0.01, 1.0),  # fixed std 0.499·(1 − epoch/epochs) + 0.01, not trained
    "policy_kwargs": {"net_arch": {"pi": [64, 64], "vf": [64, 64], "vc": [64, 64]}, "activation_fn": nn.Tanh},
}

#: the actor's default learning rate: 3e-4 decayed linearly to 0 over training (OmniSafe, SafePO)
DEFAULT_LEARNING_RATE = LinearSchedule(3e-4, 0.0, 1.0)
