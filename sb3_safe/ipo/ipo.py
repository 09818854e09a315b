"""IPO: Interior-point Policy Optimization with a log-barrier cost weight (``docs/algorithms/ipo.rst``)."""

from __future__ import annotations

import math
import warnings
from typing import Any, ClassVar, Literal

import numpy as np
import torch as th
from stable_baselines3.common.type_aliases import GymEnv, Schedule

from sb3_safe.common.costs import CostKey
from sb3_safe.common.buffers import AdvNorm, CostBufferClass
from sb3_safe.common.on_policy_algorithm import EpCostSource
from sb3_safe.common.policies import CostActorCriticPolicy
from sb3_safe.common.ppo_base import KLCheck, SafePPOBase
from sb3_safe.common.profiles import OMNISAFE_PROFILE, SAFEPO_LEGACY_PROFILE
from sb3_safe.common.penalty_state import CostValue
from sb3_safe.common.surrogates import clipped_surrogate, cost_surrogate, pessimistic_cost_surrogate, weighted_cost

#: the argument of the log barrier below which the barrier falls back to the capped weight
LOG_BARRIER_EPS = 1e-6


def ipo_cost_weight(jc: float, cost_limit: float, kappa: float, cost_weight_max: float) -> float:
    """The barrier's cost weight ``φ = κ/(d − J_c + 1e-8)``, set to ``cost_weight_max`` when negative
    (infeasible, ``J_c > d``) or larger than ``cost_weight_max`` (near the boundary)."""
    weight = kappa / (cost_limit - jc + 1e-8)
    if weight < 0 or weight > cost_weight_max:
        return cost_weight_max
    return weight


class IPO(SafePPOBase):
    """IPO (Liu, Ding & Liu, AAAI 2020, "IPO: Interior-point Policy Optimization under Constraints").

    The paper maximises ``L_clip + (1/t)·log(d − Ĵ_c)``; its gradient weights the cost surrogate by
    ``κ/(d − J_c)`` with ``κ = 1/t``. As both references (OmniSafe, SafePO) do, the default evaluates that
    weight once per iteration, ``φ = κ/(d − J_c)``, forced to ``cost_weight_max`` when infeasible or larger, and
    runs PPO on ``(A_r − φ·A_c)/(1 + φ)`` (``loss_form="mixed"``). ``loss_form="separate"`` is SafePO-legacy's
    ``−S_R + φ·S_C^max`` (no ``1/(1 + φ)``). ``loss_form="log_barrier"`` is the paper's form
    ``−S_R − κ·log(d − Ĵ_c(θ))`` with ``Ĵ_c(θ) = J_c + mean(ρ·A_c)/(1 − γ)``; where its argument is not positive
    (``J_c >= d``, or the surrogate pushes it there) it falls back to the capped weight, so the loss and its
    gradient stay finite. φ is logged as ``train/cost_weight``, ``train/infeasible`` is 1 when ``J_c >= d``.

    Defaults: SB3's PPO loop (2048 steps per rollout, 10 passes of minibatches of 64, lr 3e-4) with OmniSafe's
    barrier (IPO.yaml: ``kappa=0.01``, ``cost_weight_max=1.0``). ``IPO.omnisafe_profile`` is OmniSafe's IPO.yaml
    without its reward/cost normalisation wrappers (the defaults until 0.2.0); the P2BPO paper's baseline is
    ``IPO.paper_profile``.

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
    :param kappa: κ = 1/t, the barrier coefficient
    :param cost_weight_max: cap of the cost weight φ (also its value when infeasible)
    :param loss_form: ``"mixed"`` (default), ``"separate"`` (SafePO-legacy) or ``"log_barrier"`` (the paper)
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

    #: the P2BPO paper's IPO baseline: ``IPO("MlpPolicy", env, **IPO.paper_profile)``
    paper_profile: ClassVar[dict[str, Any]] = {
        **SAFEPO_LEGACY_PROFILE,
        "kappa": 0.01,  # appendix Table 2
        "cost_weight_max": 1.0,  # SafePO-legacy ipo.py
        "loss_form": "separate",
    }
    #: OmniSafe's IPO.yaml without its reward and cost normalisation wrappers (the defaults until 0.2.0):
    #: ``IPO("MlpPolicy", env, **IPO.omnisafe_profile)``
    omnisafe_profile: ClassVar[dict[str, Any]] = {
        **OMNISAFE_PROFILE,
        "n_epochs": 10,  # IPO.yaml update_iters
        "kappa": 0.01,
        "cost_weight_max": 1.0,
        "loss_form": "mixed",
    }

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
        kappa: float = 0.01,
        cost_weight_max: float = 1.0,
        loss_form: Literal["mixed", "separate", "log_barrier"] = "mixed",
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
        if loss_form not in ("mixed", "separate", "log_barrier"):
            raise ValueError(f"loss_form must be 'mixed', 'separate' or 'log_barrier', got {loss_form!r}.")
        if kappa <= 0 or cost_weight_max <= 0:
            raise ValueError(
                f"IPO needs kappa > 0 and cost_weight_max > 0, got kappa={kappa}, cost_weight_max={cost_weight_max}."
            )
        self.kappa = kappa
        self.cost_weight_max = cost_weight_max
        self.loss_form = loss_form
        if _init_setup_model:
            self._setup_model()

    supports_several_costs: ClassVar[bool] = True  # a sum of log barriers, one per constraint

    def _setup_model(self) -> None:
        super()._setup_model()
        if self.n_costs == 1 and self.cost_limit == 0:
            warnings.warn(
                "IPO with cost_limit=0: every cost is infeasible, so the weight stays at cost_weight_max.",
                stacklevel=2,
            )

    def _cost_weight(self, jc: CostValue) -> float | th.Tensor:
        if self.n_costs == 1:
            return ipo_cost_weight(jc, self.cost_limit, self.kappa, self.cost_weight_max)  # type: ignore[arg-type]
        jcs = np.asarray(jc, dtype=np.float64)
        weights = [ipo_cost_weight(jcs[i], self.cost_limits[i], self.kappa, self.cost_weight_max) for i in range(self.n_costs)]
        return self._per_constraint(weights)

    def _actor_loss(
        self, ratio: th.Tensor, log_ratio: th.Tensor, adv: th.Tensor, cost_adv: th.Tensor, clip_range: float, jc: CostValue
    ) -> tuple[th.Tensor, dict[str, th.Tensor]]:
        if self.loss_form == "mixed":
            return super()._actor_loss(ratio, log_ratio, adv, cost_adv, clip_range, jc)
        reward_surrogate = clipped_surrogate(ratio, adv, clip_range)
        if self.loss_form == "log_barrier" and self.n_costs > 1:
            return self._log_barriers(reward_surrogate, ratio, cost_adv, clip_range, jc)
        if self.loss_form == "log_barrier":
            estimated_cost = jc + (ratio * cost_adv).mean() / (1.0 - self.gamma)
            slack = self._single_cost_limit - estimated_cost
            if slack.item() > LOG_BARRIER_EPS:
                # ∂/∂S_C of −κ·log(slack) is κ/((1 − γ)·slack): the barrier's cost weight on this minibatch
                barrier_weight = self.kappa / ((1.0 - self.gamma) * slack.detach())
                extra = {"barrier_active": th.ones(()), "cost_weight": barrier_weight}
                return -reward_surrogate - self.kappa * th.log(slack), extra
            # Outside the barrier's domain: the capped weight (finite, pushes the cost down)
            weight = self._cost_weight(jc)
            extra = {"barrier_active": th.zeros(()), "cost_weight": th.tensor(weight)}
            return -reward_surrogate + weight * (ratio * cost_adv).mean(), extra
        weight = self._cost_weight(jc)
        return -reward_surrogate + weighted_cost(pessimistic_cost_surrogate(ratio, cost_adv, clip_range), weight), {}

    def _log_barriers(
        self, reward_surrogate: th.Tensor, ratio: th.Tensor, cost_adv: th.Tensor, clip_range: float, jc: CostValue
    ) -> tuple[th.Tensor, dict[str, th.Tensor]]:
        """The sum of k log barriers ``−κ·Σ_i log(d_i − Ĵ_c,i)``; a constraint outside its barrier's domain falls
        back to its capped weight, as one constraint does (``docs/algorithms/constraints.rst``)."""
        estimated = self._per_constraint(jc) + cost_surrogate(ratio, cost_adv, clip_range) / (1.0 - self.gamma)
        slack = self._per_constraint(self.cost_limits) - estimated
        inside = slack.detach() > LOG_BARRIER_EPS
        capped = self._cost_weight(jc)
        assert isinstance(capped, th.Tensor)
        barrier = -self.kappa * th.log(th.clamp(slack, min=LOG_BARRIER_EPS))
        fallback = capped * cost_surrogate(ratio, cost_adv, clip_range)
        terms = th.where(inside, barrier, fallback)
        weight = th.where(inside, self.kappa / ((1.0 - self.gamma) * th.clamp(slack.detach(), min=LOG_BARRIER_EPS)), capped)
        extra = {"barrier_active": inside.float(), "cost_weight": weight}
        return -reward_surrogate + terms.sum(), extra

    def _record_penalty_logs(self, jc: CostValue) -> None:
        if self.n_costs == 1:
            self.logger.record("train/infeasible", int(jc >= self.cost_limit or not math.isfinite(jc)))  # type: ignore[operator, arg-type]
            return
        jcs = np.asarray(jc, dtype=np.float64)
        self._record_per_constraint("train/infeasible", ((jcs >= self.cost_limits) | ~np.isfinite(jcs)).astype(float))
