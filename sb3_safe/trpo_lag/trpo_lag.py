"""TRPO-Lagrangian: TRPO on the Lagrangian with a multiplier trained by gradient ascent (``docs/algorithms/trpo_lag.rst``)."""

from __future__ import annotations

from typing import Any, ClassVar

import torch as th
from stable_baselines3.common.type_aliases import GymEnv, Schedule

from sb3_safe.common.costs import CostKey
from sb3_safe.common.buffers import AdvNorm, CostBufferClass
from sb3_safe.common.lagrangian import LagrangianMixin, MultiplierOptimizer
from sb3_safe.common.on_policy_algorithm import EpCostSource
from sb3_safe.common.policies import CostActorCriticPolicy
from sb3_safe.common.penalty_state import LagrangeMultiplier
from sb3_safe.common.profiles import OMNISAFE_TRUST_REGION_PROFILE
from sb3_safe.common.surrogates import mixed_advantage
from sb3_safe.common.trust_region import trust_region_scale
from sb3_safe.common.trust_region_algorithm import (
    SAFEPO_LEGACY_TRUST_REGION_PROFILE,
    KLDims,
    SafeTrustRegionBase,
    SearchRule,
    TrustRegionProblem,
)


class TRPOLag(LagrangianMixin, SafeTrustRegionBase):
    """TRPO-Lagrangian (Ray, Achiam & Amodei 2019, "Benchmarking Safe Exploration in Deep RL").

    TRPO on the mixed advantage ``(A_r − λ·A_c)/(1 + λ)``: the step ``√(2δ/q)·H⁻¹g`` with a line search on the
    KL and the mixed surrogate's improvement. Once per iteration, before the step, the multiplier takes one
    optimizer step on ``−λ·(J_c − d)`` and is clamped to ``[0, multiplier_max]`` (as PPOLag). Logs
    ``train/lagrange_multiplier`` and ``train/cost_weight`` (= λ).

    Defaults: sb3-contrib's TRPO (2048 steps per rollout, critics 10 passes of minibatches of 128 at 1e-3, KL
    0.01, 10 line-search steps) with OmniSafe's multiplier (lr 0.035, init 0.001, Adam). ``TRPOLag.omnisafe_profile``
    is OmniSafe's TRPOLag.yaml (the defaults until 0.2.0), ``TRPOLag.paper_profile`` SafePO-legacy's ``trpo_lag.py``
    on its loop (the P2BPO appendix has no TRPO-Lagrangian).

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
    :param multiplier_init: initial λ
    :param multiplier_lr: learning rate of the multiplier's optimizer
    :param multiplier_optimizer: ``"Adam"`` (steps of about ±multiplier_lr) or ``"SGD"`` (steps ``lr·(J_c − d)``)
    :param multiplier_max: upper bound of λ (None: unbounded)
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

    #: SafePO-legacy's TRPO-Lagrangian: ``TRPOLag("MlpPolicy", env, **TRPOLag.paper_profile)``
    paper_profile: ClassVar[dict[str, Any]] = {
        **SAFEPO_LEGACY_TRUST_REGION_PROFILE,
        "line_search_max_iter": 15,  # safepo/algos/trpo.py:24-85
        "multiplier_init": 0.001,  # safepo/algos/trpo_lag.py:25-27
        "multiplier_lr": 0.035,
    }
    #: OmniSafe's TRPOLag.yaml: ``TRPOLag("MlpPolicy", env, **TRPOLag.omnisafe_profile)`` (the defaults until 0.2.0)
    omnisafe_profile: ClassVar[dict[str, Any]] = {
        **OMNISAFE_TRUST_REGION_PROFILE,
        "line_search_max_iter": 15,
        "multiplier_init": 0.001,
        "multiplier_lr": 0.035,
        "multiplier_optimizer": "Adam",
        "multiplier_max": None,
    }
    penalty_state: LagrangeMultiplier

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
        multiplier_init: float = 0.001,
        multiplier_lr: float = 0.035,
        multiplier_optimizer: MultiplierOptimizer = "Adam",
        multiplier_max: float | None = None,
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
        self._set_multiplier_parameters(multiplier_init, multiplier_lr, multiplier_optimizer, multiplier_max)
        if _init_setup_model:
            self._setup_model()

    supports_several_costs: ClassVar[bool] = True  # one λ per constraint

    def _reward_advantages(self, advantages: th.Tensor, cost_advantages: th.Tensor) -> th.Tensor:
        if self.n_costs == 1:
            return mixed_advantage(advantages, cost_advantages, self.penalty_state.value)
        lams = th.as_tensor(self.penalty_state.values, dtype=advantages.dtype, device=advantages.device)
        return mixed_advantage(advantages, cost_advantages, lams)

    def _step_direction(self, problem: TrustRegionProblem) -> tuple[th.Tensor, SearchRule, dict[str, float]]:
        step = trust_region_scale(problem.q, self.target_kl) * problem.x
        if self.n_costs == 1:
            lam = self.penalty_state.value
            return step, SearchRule(require_improvement=True), {"cost_weight": lam, "lagrange_multiplier": lam}
        lams = self.penalty_state.values
        logs = {f"lagrange_multiplier_{i}": float(lam) for i, lam in enumerate(lams)}
        logs.update({f"cost_weight_{i}": float(lam) for i, lam in enumerate(lams)}, cost_weight=float(lams.sum()))
        return step, SearchRule(require_improvement=True), logs
