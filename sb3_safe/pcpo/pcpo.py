"""PCPO: Projection-Based Constrained Policy Optimization (``docs/algorithms/pcpo.rst``)."""

from __future__ import annotations

from typing import Any, ClassVar

import torch as th
from stable_baselines3.common.type_aliases import GymEnv, Schedule

from sb3_safe.common.costs import CostKey
from sb3_safe.common.buffers import AdvNorm, CostBufferClass
from sb3_safe.common.on_policy_algorithm import EpCostSource
from sb3_safe.common.policies import CostActorCriticPolicy
from sb3_safe.common.profiles import OMNISAFE_TRUST_REGION_PROFILE
from sb3_safe.common.trust_region import Projection, constraint_value, pcpo_step
from sb3_safe.common.trust_region_algorithm import (
    SAFEPO_LEGACY_TRUST_REGION_PROFILE,
    KLDims,
    SafeTrustRegionBase,
    SearchRule,
    TrustRegionProblem,
)


class PCPO(SafeTrustRegionBase):
    """PCPO (Yang, Rosca, Narasimhan & Ramadge, ICLR 2020, "Projection-Based Constrained Policy Optimization").

    Each iteration takes TRPO's reward step ``d½ = √(2δ/q)·H⁻¹g`` on the whole rollout, then projects it onto the
    linearised constraint set ``{d : c + bᵀd ≤ 0}`` (``c = violation_scale·(J_c − d)``) in the KL norm
    (``projection="kl"``: ``d = d½ − max(0, (c + bᵀd½)/(bᵀH⁻¹b))·H⁻¹b``) or the L2 norm (``"l2"``: ``b`` in place of
    ``H⁻¹b``). A backtracking line search then checks the KL, the cost surrogate and, with
    ``require_improvement``, the reward surrogate. Logs ``train/projection_coefficient`` and ``train/cost_weight``
    (the projection's coefficient over the reward step's length).

    Defaults: sb3-contrib's TRPO (2048 steps per rollout, critics 10 passes of minibatches of 128 at 1e-3, KL
    0.01, 10 line-search steps). ``PCPO.omnisafe_profile`` is OmniSafe's PCPO.yaml (the defaults until 0.2.0),
    ``PCPO.paper_profile`` the P2BPO paper's baseline.

    :param policy: The policy model to use (MlpPolicy, CnnPolicy, MultiInputPolicy)
    :param env: The environment to learn from (if registered in gymnasium, can be str); it must put the
        per-step cost in ``info[cost_info_key]``
    :param learning_rate: the critics' learning rate, a float or a schedule of the progress remaining (1 to 0)
    :param n_steps: steps per env per rollout
    :param batch_size: the critics' minibatch size (a rollout smaller than it is one batch)
    :param gamma: discount factor
    :param cg_max_steps: conjugate-gradient iterations per solve
    :param cg_damping: damping added to the Fisher matrix, ``(H + damping·I)``
    :param line_search_shrinking_factor: the factor a rejected step is shrunk by
    :param line_search_max_iter: steps tried by the line search before the update is rejected
    :param line_search_kl_factor: a step is accepted only when its KL is at most this times ``target_kl``
        (OmniSafe: 1, SafePO-legacy: 1.5)
    :param n_critic_updates: passes of the critics over the rollout per update
    :param gae_lambda: GAE λ of the reward stream
    :param use_sde: use generalized State Dependent Exploration
    :param sde_sample_freq: sample a new gSDE noise matrix every n steps (-1: once per rollout)
    :param normalize_advantage: standardise the reward advantages over the rollout
    :param cost_adv_norm: normalisation of the cost advantages over the rollout:
        ``"center"`` (subtract the mean; OmniSafe), ``"standardize"`` (SafePO-legacy) or ``"none"``
    :param target_kl: δ, the trust region's size: the step is scaled to ``KL = δ`` under the quadratic model
    :param kl_dims: how a factorised action distribution's per-dimension KLs combine, in the Fisher matrix and the
        line search: ``"mean"`` (both references and sb3-contrib) or ``"sum"`` (the KL of the joint distribution)
    :param fisher_sub_sampling: the Fisher-vector products use every n-th sample (OmniSafe 1, SafePO-legacy 4)
    :param critic_l2_coef: L2 penalty on every critic parameter, weights and biases (OmniSafe's ``critic_norm_coef``)
    :param max_grad_norm: gradient-norm clip of each critic (None: no clipping)
    :param std_schedule: None (learned std) or a fixed, untrained std for Gaussian policies: a number or a
        schedule of the progress remaining, applied at the start of every rollout
    :param cost_limit: d, the limit on the undiscounted episode cost (a list of k limits for k constraints)
    :param cost_gamma: discount of the cost stream (None: ``gamma``)
    :param cost_gae_lambda: GAE λ of the cost stream (None: ``gae_lambda``)
    :param cost_info_key: the ``info`` key holding the per-step cost
    :param ep_cost_source: ``"window"`` (last ``stats_window_size`` episodes) or ``"last_rollout"``
    :param ep_cost_confidence: z of the upper bound on ``J_c``, the mean episode cost plus z standard errors
        (0: the mean; ``docs/algorithms/common.rst``, "The episode-cost estimate J_c")
    :param violation_scale: the factor ``s`` of the constraint value ``c = s·(J_c − d)``: a number (OmniSafe: 1)
        or ``"1/ep_len"`` (SafePO-legacy: divided by the mean length of the episodes ``J_c`` comes from)
    :param projection: the norm of the projection onto the constraint set: ``"kl"`` (the Fisher matrix; both
        references) or ``"l2"``
    :param require_improvement: the line search also demands that the reward surrogate does not decrease
        (SafePO-legacy: True; OmniSafe: False)
    :param rollout_buffer_class: a cost rollout buffer class (None: chosen from the observation space)
    :param rollout_buffer_kwargs: keyword arguments for the rollout buffer
    :param stats_window_size: window of episodes for the rollout logs and for ``J_c`` ("window")
    :param tensorboard_log: the log location for tensorboard (None: no logging)
    :param policy_kwargs: additional arguments for the policy (``net_arch`` may have a ``vc`` key)
    :param verbose: verbosity level: 0 none, 1 info, 2 debug
    :param seed: seed for the pseudo random generators
    :param device: device (cpu, cuda, auto)
    :param _init_setup_model: whether to build the network at the creation of the instance
    """

    #: the P2BPO paper's PCPO baseline: ``PCPO("MlpPolicy", env, **PCPO.paper_profile)``
    paper_profile: ClassVar[dict[str, Any]] = {
        **SAFEPO_LEGACY_TRUST_REGION_PROFILE,
        "line_search_max_iter": 25,  # appendix Table 2 "Search Steps" (SafePO-legacy's call: 20)
        "violation_scale": "1/ep_len",  # c = (J_c − d)/EpLen, safepo/algos/pcpo.py:179-181
        "require_improvement": True,  # the line search with optim_case=2, safepo/algos/pcpo.py:204-212
    }
    #: OmniSafe's PCPO.yaml: ``PCPO("MlpPolicy", env, **PCPO.omnisafe_profile)`` (the defaults until 0.2.0)
    omnisafe_profile: ClassVar[dict[str, Any]] = {
        **OMNISAFE_TRUST_REGION_PROFILE,
        "line_search_max_iter": 200,
        "violation_scale": 1.0,
        "projection": "kl",
        "require_improvement": False,
    }

    def __init__(
        self,
        policy: str | type[CostActorCriticPolicy],
        env: GymEnv | str,
        learning_rate: float | Schedule = 1e-3,
        n_steps: int = 2048,
        batch_size: int = 128,
        gamma: float = 0.99,
        cg_max_steps: int = 15,
        cg_damping: float = 0.1,
        line_search_shrinking_factor: float = 0.8,
        line_search_max_iter: int = 10,
        line_search_kl_factor: float = 1.0,
        n_critic_updates: int = 10,
        gae_lambda: float = 0.95,
        use_sde: bool = False,
        sde_sample_freq: int = -1,
        normalize_advantage: bool = True,
        cost_adv_norm: AdvNorm = "center",
        target_kl: float = 0.01,
        kl_dims: KLDims = "mean",
        fisher_sub_sampling: int = 1,
        critic_l2_coef: float = 0.0,
        max_grad_norm: float | None = None,
        std_schedule: float | Schedule | None = None,
        cost_limit: float | list[float] = 25.0,
        cost_gamma: float | None = None,
        cost_gae_lambda: float | None = None,
        cost_info_key: CostKey = "cost",
        ep_cost_source: EpCostSource = "window",
        ep_cost_confidence: float = 0.0,
        violation_scale: float | str = 1.0,
        projection: Projection = "kl",
        require_improvement: bool = False,
        rollout_buffer_class: CostBufferClass | None = None,
        rollout_buffer_kwargs: dict[str, Any] | None = None,
        stats_window_size: int = 100,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        _init_setup_model: bool = True,
    ):
        super().__init__(
            policy,
            env,
            learning_rate=learning_rate,
            n_steps=n_steps,
            batch_size=batch_size,
            gamma=gamma,
            cg_max_steps=cg_max_steps,
            cg_damping=cg_damping,
            line_search_shrinking_factor=line_search_shrinking_factor,
            line_search_max_iter=line_search_max_iter,
            line_search_kl_factor=line_search_kl_factor,
            n_critic_updates=n_critic_updates,
            gae_lambda=gae_lambda,
            use_sde=use_sde,
            sde_sample_freq=sde_sample_freq,
            normalize_advantage=normalize_advantage,
            cost_adv_norm=cost_adv_norm,
            target_kl=target_kl,
            kl_dims=kl_dims,
            fisher_sub_sampling=fisher_sub_sampling,
            critic_l2_coef=critic_l2_coef,
            max_grad_norm=max_grad_norm,
            std_schedule=std_schedule,
            cost_limit=cost_limit,
            cost_gamma=cost_gamma,
            cost_gae_lambda=cost_gae_lambda,
            cost_info_key=cost_info_key,
            ep_cost_source=ep_cost_source,
            ep_cost_confidence=ep_cost_confidence,
            rollout_buffer_class=rollout_buffer_class,
            rollout_buffer_kwargs=rollout_buffer_kwargs,
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            policy_kwargs=policy_kwargs,
            verbose=verbose,
            seed=seed,
            device=device,
            _init_setup_model=False,
        )
        constraint_value(0.0, 0.0, violation_scale, 1.0)  # validates the value
        if projection not in ("kl", "l2"):
            raise ValueError(f"projection must be 'kl' or 'l2', got {projection!r}.")
        self.violation_scale = violation_scale
        self.projection: Projection = projection
        self.require_improvement = require_improvement
        if _init_setup_model:
            self._setup_model()

    def _step_direction(self, problem: TrustRegionProblem) -> tuple[th.Tensor, SearchRule, dict[str, float]]:
        b = problem.cost_gradient()
        p = problem.solve(b) if self.projection == "kl" else b
        c = constraint_value(float(problem.jc), self._single_cost_limit, self.violation_scale, self._mean_episode_length())
        step, scale, coefficient = pcpo_step(problem.x, p, b, problem.q, c, self.target_kl, self.projection)
        rule = SearchRule(require_improvement=self.require_improvement, cost_change_limit=max(-c, 0.0))
        logs = {
            "projection_coefficient": coefficient,
            "constraint_value": c,
            "q": problem.q,
            "cost_weight": coefficient / scale if scale > 0 else 0.0,
        }
        return step, rule, logs
