"""P2BPO: Permeable Penalty Barrier-based Policy Optimization (``docs/algorithms/p2bpo.rst``) — a reconstruction."""

from __future__ import annotations

from typing import Any, ClassVar, Literal

import torch as th
from stable_baselines3.common.type_aliases import GymEnv, Schedule
from torch.nn import functional as F

from sb3_safe.common.costs import CostKey
from sb3_safe.common.buffers import AdvNorm, CostBufferClass
from sb3_safe.common.lagrangian import LagrangianMixin, MultiplierOptimizer
from sb3_safe.common.on_policy_algorithm import EpCostSource
from sb3_safe.common.penalty_state import CostValue, LagrangeMultiplier
from sb3_safe.common.policies import CostActorCriticPolicy
from sb3_safe.common.ppo_base import KLCheck, SafePPOBase
from sb3_safe.common.profiles import OMNISAFE_PROFILE, SAFEPO_LEGACY_PROFILE
from sb3_safe.common.surrogates import clipped_surrogate, cost_surrogate, resolve_violation_scale, total_weight


def p2bpo_barrier(
    violation: th.Tensor, chi: float | th.Tensor, beta: float, form: str = "chi_inside", threshold: float = 20.0
) -> tuple[th.Tensor, th.Tensor]:
    """The permeable barrier ``B``: ``softplus_β(χ·x)`` (R1, ``"chi_inside"``) or ``χ·softplus_β(x)`` (R2).

    ``softplus_β(z) = ln(1 + e^{βz})/β``; its derivative is ``sigmoid(βz)``, so for ``x < 0`` (constraint
    met) the barrier and its gradient are small but not zero (the "permeable" part), unlike P3O's ReLU.

    :return: the barrier and its gate (``∂B/∂x`` divided by χ: ``sigmoid(β·χ·x)`` for R1, ``sigmoid(β·x)`` for R2)
    """
    if form == "chi_inside":
        return F.softplus(chi * violation, beta=beta, threshold=threshold), th.sigmoid(beta * chi * violation)
    if form == "chi_outside":
        return chi * F.softplus(violation, beta=beta, threshold=threshold), th.sigmoid(beta * violation)
    raise ValueError(f"barrier_form must be 'chi_inside' (R1) or 'chi_outside' (R2), got {form!r}.")


class P2BPO(LagrangianMixin, SafePPOBase):
    """P2BPO (Dey, Dasgupta & Dey, AAAI 2024, "P2BPO: Permeable Penalty Barrier-based Policy Optimization
    for Safe RL").

    **This is a reconstruction.** The main paper text and the authors' code were not available; only the
    appendix (softplus barrier with sharpness β, Lemma 1, the hyperparameter tables) and a third-party port
    were (``docs/algorithms/p2bpo.rst``). The reconstructed update ("R1") is: a penalty parameter χ ≥ 0
    trained once per iteration like a Lagrange multiplier (Adam on ``−χ·(J_c − d)``), and the actor loss

        ``x = S_C + s·(J_c − d)``,  ``B = softplus_β(χ·x)``,  ``L = (−S_R + B)/(1 + χ)``

    with ``S_C = mean(ρ·A_c)``, ``s = 1 − γ``. The choices that are reconstructed, not known, each have a
    switch: where χ sits (``barrier_form``: ``"chi_inside"`` R1 or ``"chi_outside"`` R2, ``B = χ·softplus_β(x)``);
    the factor of ``J_c − d`` (``violation_scale``: ``"1-gamma"`` or a number); the division by ``1 + χ``
    (``normalize_loss``); clipping of the cost ratio (``cost_ratio_clip``); and the ``J_c`` definition
    (``ep_cost_source``; the paper's SafePO-legacy base used ``"last_rollout"``).

    Why R1 is the default: a third-party port of P2BPO (github willsharpless/vdppo,
    ``rraa_rl/src/rl/utils/alg_utils.py``, ``_p2bpo_update_both``), which names the authors' code as its source,
    computes ``softplus_β(χ·(mean(ρ·A_c) + (1−γ)(J_c−d)))`` and divides by ``1 + χ``: R1 term for term. With χ
    inside the softplus the effective sharpness is ``β·χ`` (the barrier is nearly linear until χ ≳ 1); R2 keeps β.

    The gate ``sigmoid(β·χ·x)`` is ½ at the boundary, → 1 while violating and small but positive while
    feasible; the cost weight (``train/cost_weight``) is ``χ·gate``. Logs ``train/chi``, ``train/violation``,
    ``train/barrier`` and ``train/barrier_gate``.

    Defaults: the appendix's penalty (χ init 0.001, χ lr 0.2, β = 10, d = 25) on SB3's PPO loop
    (2048 steps per rollout, 10 passes of minibatches of 64, lr 3e-4).
    ``P2BPO.omnisafe_profile`` is the same penalty on OmniSafe's loop (the defaults until 0.2.0).
    ``P2BPO.paper_profile`` is what the paper ran: the appendix's values on SafePO-legacy's loop (30 000 steps per
    iteration, 80 full-batch actor steps, critics at 1e-4 in 40 passes of 16 minibatches, the fixed annealed std,
    ``J_c`` of the last rollout, standardised cost advantages); the appendix sets ``gae_lambda=0.97`` for Ant Run.

    :param policy: The policy model to use (MlpPolicy, CnnPolicy, MultiInputPolicy)
    :param env: The environment to learn from (if registered in gymnasium, can be str); it must put the
        per-step cost in ``info[cost_info_key]``
    :param learning_rate: actor learning rate, a float or a schedule of the progress remaining (1 to 0)
    :param n_steps: steps per env per rollout
    :param batch_size: minibatch size (a rollout smaller than it is one batch)
    :param n_epochs: passes over the rollout per update
    :param gamma: discount factor
    :param gae_lambda: GAE λ of the reward stream
    :param clip_range: PPO clipping parameter (float or schedule)
    :param clip_range_vf: clipping of the reward value function around the old values (None: off)
    :param clip_range_cost_vf: the same for the cost value function (None: off)
    :param normalize_advantage: standardise the reward advantages once over the whole rollout
        (not per minibatch as SB3's PPO does, which would undo the ``1/(1+λ)`` scaling)
    :param cost_adv_norm: normalisation of the cost advantages over the rollout:
        ``"center"`` (subtract the mean; OmniSafe), ``"standardize"`` (SafePO-legacy) or ``"none"``
    :param ent_coef: entropy coefficient
    :param vf_coef: reward value loss coefficient
    :param cost_vf_coef: cost value loss coefficient (None: ``vf_coef``)
    :param critic_l2_coef: L2 penalty on every critic parameter, weights and biases (OmniSafe's ``critic_norm_coef``)
    :param max_grad_norm: gradient-norm clip, applied per param group (actor, reward critic, cost critic);
        None: no clipping (SafePO-legacy's default)
    :param use_sde: use generalized State Dependent Exploration
    :param sde_sample_freq: sample a new gSDE noise matrix every n steps (-1: once per rollout)
    :param target_kl: KL limit for early stopping of the epochs (None: no limit, as SB3's PPO)
    :param kl_check: how ``target_kl`` is checked: ``"sb3"`` (SB3's PPO: the approximate KL of each minibatch
        against 1.5·target_kl), ``"per_epoch_exact"`` (exact KL over the whole rollout after each pass, summed over
        action dimensions; OmniSafe) or ``"per_epoch_exact_dim_mean"`` (the same averaged over action dimensions;
        SafePO-legacy)
    :param actor_epochs: separate schedule only: passes of the actor over the rollout (None: ``n_epochs``),
        the exact KL checked after each
    :param actor_batch_size: separate schedule only: the actor's batch size (None: the whole rollout, one
        full-batch step per pass, as SafePO-legacy)
    :param critic_epochs: separate schedule only: passes of the critics over the rollout (None: ``n_epochs``)
    :param critic_batch_size: None (default): the joint loop, where each minibatch step of ``batch_size`` trains
        actor and critics together (OmniSafe). A number: the separate schedule, the actor's passes first, then the
        critics' passes in minibatches of this size (SafePO-legacy)
    :param std_schedule: None (learned std) or a fixed, untrained std for Gaussian policies: a number or a
        schedule of the progress remaining, applied at the start of every rollout
    :param cost_limit: d, the limit on the undiscounted episode cost (a list of k limits for k constraints)
    :param cost_gamma: discount of the cost stream (None: ``gamma``)
    :param cost_gae_lambda: GAE λ of the cost stream (None: ``gae_lambda``)
    :param cost_info_key: the ``info`` key holding the per-step cost
    :param ep_cost_source: ``"window"`` (last ``stats_window_size`` episodes) or ``"last_rollout"``
    :param ep_cost_confidence: z of the upper bound on ``J_c``, the mean episode cost plus z standard errors
        (0: the mean; ``docs/algorithms/common.rst``, "The episode-cost estimate J_c")
    :param critic_learning_rate: learning rate of both critics, a float or a schedule (None: constant at the actor's
        initial learning rate; OmniSafe decays only the actor's rate)
    :param multiplier_init: initial χ
    :param multiplier_lr: learning rate of χ's optimizer
    :param multiplier_optimizer: ``"Adam"`` or ``"SGD"``
    :param multiplier_max: upper bound of χ (None: unbounded)
    :param beta: the softplus sharpness β ("permeability": larger is closer to ReLU)
    :param barrier_form: ``"chi_inside"`` (R1, default) or ``"chi_outside"`` (R2)
    :param violation_scale: the factor ``s`` of ``J_c − d``: ``"1-gamma"`` (default) or a number (1.0 is P3O's)
    :param normalize_loss: divide the actor loss by ``1 + χ``
    :param cost_ratio_clip: ``"none"`` (unclipped ratio in ``S_C``) or ``"pessimistic"``
    :param softplus_threshold: above ``β·z`` this the softplus is computed as linear (torch's ``threshold``)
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

    #: what the paper ran: ``P2BPO("MlpPolicy", env, **P2BPO.paper_profile)``
    paper_profile: ClassVar[dict[str, Any]] = {
        **SAFEPO_LEGACY_PROFILE,
        "multiplier_init": 0.001,  # appendix Table 2: χ init, χ lr, β
        "multiplier_lr": 0.2,
        "beta": 10.0,
    }
    #: OmniSafe's shared loop (OmniSafe has no P2BPO) with the appendix's penalty (the defaults until 0.2.0):
    #: ``P2BPO("MlpPolicy", env, **P2BPO.omnisafe_profile)``
    omnisafe_profile: ClassVar[dict[str, Any]] = {
        **OMNISAFE_PROFILE,
        "n_epochs": 10,
        "multiplier_init": 0.001,
        "multiplier_lr": 0.2,
        "multiplier_optimizer": "Adam",
        "multiplier_max": None,
        "beta": 10.0,
        "barrier_form": "chi_inside",
        "violation_scale": "1-gamma",
        "normalize_loss": True,
        "cost_ratio_clip": "none",
        "softplus_threshold": 20.0,
    }
    penalty_state: LagrangeMultiplier

    def __init__(
        self,
        policy: str | type[CostActorCriticPolicy],
        env: GymEnv | str,
        learning_rate: float | Schedule = 3e-4,
        n_steps: int = 2048,
        batch_size: int = 64,
        n_epochs: int = 10,
        gamma: float = 0.99,
        gae_lambda: float = 0.95,
        clip_range: float | Schedule = 0.2,
        clip_range_vf: float | Schedule | None = None,
        clip_range_cost_vf: float | Schedule | None = None,
        normalize_advantage: bool = True,
        cost_adv_norm: AdvNorm = "center",
        ent_coef: float = 0.0,
        vf_coef: float = 0.5,
        cost_vf_coef: float | None = None,
        critic_l2_coef: float = 0.0,
        max_grad_norm: float | None = 0.5,
        use_sde: bool = False,
        sde_sample_freq: int = -1,
        target_kl: float | None = None,
        kl_check: KLCheck = "sb3",
        actor_epochs: int | None = None,
        actor_batch_size: int | None = None,
        critic_epochs: int | None = None,
        critic_batch_size: int | None = None,
        std_schedule: float | Schedule | None = None,
        cost_limit: float | list[float] = 25.0,
        cost_gamma: float | None = None,
        cost_gae_lambda: float | None = None,
        cost_info_key: CostKey = "cost",
        ep_cost_source: EpCostSource = "window",
        ep_cost_confidence: float = 0.0,
        critic_learning_rate: float | Schedule | None = None,
        multiplier_init: float = 0.001,
        multiplier_lr: float = 0.2,
        multiplier_optimizer: MultiplierOptimizer = "Adam",
        multiplier_max: float | None = None,
        beta: float = 10.0,
        barrier_form: Literal["chi_inside", "chi_outside"] = "chi_inside",
        violation_scale: float | Literal["1-gamma"] = "1-gamma",
        normalize_loss: bool = True,
        cost_ratio_clip: Literal["none", "pessimistic"] = "none",
        softplus_threshold: float = 20.0,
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
            n_epochs=n_epochs,
            gamma=gamma,
            gae_lambda=gae_lambda,
            clip_range=clip_range,
            clip_range_vf=clip_range_vf,
            clip_range_cost_vf=clip_range_cost_vf,
            normalize_advantage=normalize_advantage,
            cost_adv_norm=cost_adv_norm,
            ent_coef=ent_coef,
            vf_coef=vf_coef,
            cost_vf_coef=cost_vf_coef,
            critic_l2_coef=critic_l2_coef,
            max_grad_norm=max_grad_norm,
            use_sde=use_sde,
            sde_sample_freq=sde_sample_freq,
            target_kl=target_kl,
            kl_check=kl_check,
            actor_epochs=actor_epochs,
            actor_batch_size=actor_batch_size,
            critic_epochs=critic_epochs,
            critic_batch_size=critic_batch_size,
            std_schedule=std_schedule,
            cost_limit=cost_limit,
            cost_gamma=cost_gamma,
            cost_gae_lambda=cost_gae_lambda,
            cost_info_key=cost_info_key,
            ep_cost_source=ep_cost_source,
            ep_cost_confidence=ep_cost_confidence,
            critic_learning_rate=critic_learning_rate,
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
        if barrier_form not in ("chi_inside", "chi_outside"):
            raise ValueError(f"barrier_form must be 'chi_inside' (R1) or 'chi_outside' (R2), got {barrier_form!r}.")
        if cost_ratio_clip not in ("none", "pessimistic"):
            raise ValueError(f"cost_ratio_clip must be 'none' or 'pessimistic', got {cost_ratio_clip!r}.")
        if beta <= 0:
            raise ValueError(f"beta must be > 0, got {beta}.")
        resolve_violation_scale(violation_scale, self.gamma)
        self._set_multiplier_parameters(multiplier_init, multiplier_lr, multiplier_optimizer, multiplier_max)
        self.beta = beta
        self.barrier_form = barrier_form
        self.violation_scale = violation_scale
        self.normalize_loss = normalize_loss
        self.cost_ratio_clip = cost_ratio_clip
        self.softplus_threshold = softplus_threshold
        if _init_setup_model:
            self._setup_model()

    supports_several_costs: ClassVar[bool] = True  # a barrier and a χ per constraint

    @property
    def chi(self) -> float:
        """The current penalty parameter χ (>= 0); with k constraints the first (``penalty_state.values``: all k)."""
        return self.penalty_state.first

    def _actor_loss(
        self, ratio: th.Tensor, log_ratio: th.Tensor, adv: th.Tensor, cost_adv: th.Tensor, clip_range: float, jc: CostValue
    ) -> tuple[th.Tensor, dict[str, th.Tensor]]:
        chi = self._penalty_values()
        reward_surrogate = clipped_surrogate(ratio, adv, clip_range)
        scale = resolve_violation_scale(self.violation_scale, self.gamma)
        violation = cost_surrogate(ratio, cost_adv, clip_range, self.cost_ratio_clip) + scale * self._limit_gap(jc)
        # k constraints: a barrier per constraint (χ a tensor of k, element by element), summed
        barrier, gate = p2bpo_barrier(violation, chi, self.beta, self.barrier_form, self.softplus_threshold)
        loss = -reward_surrogate + (barrier if self.n_costs == 1 else barrier.sum())
        if self.normalize_loss:
            loss = loss / (1.0 + total_weight(chi))
        extra = {
            "violation": violation.detach(),
            "barrier": barrier.detach(),
            "barrier_gate": gate.detach(),
            "cost_weight": chi * gate.detach(),
        }
        return loss, extra

    def _record_penalty_logs(self, jc: CostValue) -> None:
        self._record_per_constraint("train/chi", self.penalty_state.values)
