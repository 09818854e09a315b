"""Named training profiles: OmniSafe's settings (every ``omnisafe_profile``), SafePO-legacy's loop (the base of every
``paper_profile``), and the class defaults they differ from (SB3's PPO, sb3-contrib's TRPO).

``docs/algorithms/profiles.rst`` lists every value with the source line it was read from.
"""

from __future__ import annotations

from typing import Any

from stable_baselines3.common.utils import LinearSchedule
from torch import nn

#: the network of both references: separate [64, 64] tanh MLPs for the actor and the two critics (SB3's default too)
REFERENCE_NET: dict[str, Any] = {"net_arch": {"pi": [64, 64], "vf": [64, 64], "vc": [64, 64]}, "activation_fn": nn.Tanh}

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
    "policy_kwargs": REFERENCE_NET,
}

#: OmniSafe's PPO-style loop (PKU-Alignment/omnisafe @ 15603dd, ``omnisafe/configs/on-policy/PPOLag.yaml``; the other
#: algorithms' yaml files agree unless their ``omnisafe_profile`` says otherwise): the defaults of the PPO-style
#: classes until 0.2.0. Every ``omnisafe_profile`` of a PPO-style class builds on it. OmniSafe also normalises
#: observations, a wrapper rather than a constructor argument: the packaged zoo entries and the ``omnisafe``
#: benchmark suite add ``VecNormalize(norm_obs=True, norm_reward=False)``.
OMNISAFE_PROFILE: dict[str, Any] = {
    "n_steps": 20_000,  # steps_per_epoch, on one env
    "batch_size": 64,
    "n_epochs": 40,  # update_iters (IPO.yaml, P3O.yaml: 10)
    "learning_rate": LinearSchedule(3e-4, 0.0, 1.0),  # actor lr 3e-4, linear_lr_decay (the actor only)
    "critic_learning_rate": 3e-4,  # constant
    "gamma": 0.99,
    "gae_lambda": 0.95,  # lam and lam_c
    "clip_range": 0.2,
    "cost_limit": 25.0,
    "ent_coef": 0.0,
    "vf_coef": 1.0,  # the critics' losses added unscaled
    "critic_l2_coef": 1e-3,  # critic_norm_coef, every critic parameter
    "max_grad_norm": 40.0,
    "target_kl": 0.02,  # kl_early_stop after each pass
    "kl_check": "per_epoch_exact",  # exact KL over the rollout, summed over action dims
    "normalize_advantage": True,
    "cost_adv_norm": "center",  # OmniSafe centres the cost advantages only
    "ep_cost_source": "window",  # J_c over the last window_lens = 100 episodes
    "policy_kwargs": REFERENCE_NET,
}

#: OmniSafe's trust-region loop (``omnisafe/configs/on-policy/CPO.yaml``, ``PCPO.yaml``, ``TRPOLag.yaml``): the
#: defaults of CPO, PCPO and TRPOLag until 0.2.0; each class adds its line-search length.
OMNISAFE_TRUST_REGION_PROFILE: dict[str, Any] = {
    "n_steps": 20_000,
    "learning_rate": 1e-3,  # the critics' rate (critic.lr)
    "batch_size": 128,
    "n_critic_updates": 10,
    "gamma": 0.99,
    "gae_lambda": 0.95,
    "cg_max_steps": 15,
    "cg_damping": 0.1,
    "line_search_shrinking_factor": 0.8,
    "line_search_kl_factor": 1.0,
    "target_kl": 0.01,
    "kl_dims": "mean",
    "fisher_sub_sampling": 1,
    "cost_limit": 25.0,
    "critic_l2_coef": 1e-3,
    "max_grad_norm": 40.0,
    "normalize_advantage": True,
    "cost_adv_norm": "center",
    "ep_cost_source": "window",
    "policy_kwargs": REFERENCE_NET,
}

#: deprecated (0.2.0): the actor's default learning rate until 0.2.0, OmniSafe's linear decay from 3e-4 to 0. The
#: defaults are now SB3's constant 3e-4; ``OMNISAFE_PROFILE["learning_rate"]`` is this schedule.
DEFAULT_LEARNING_RATE = LinearSchedule(3e-4, 0.0, 1.0)
