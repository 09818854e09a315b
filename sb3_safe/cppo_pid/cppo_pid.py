"""CPPO-PID: PPO with a PID-controlled Lagrange multiplier (``docs/algorithms/cppo_pid.rst``)."""

from __future__ import annotations

from typing import Any, ClassVar, Literal

import torch as th
from stable_baselines3.common.type_aliases import GymEnv, Schedule

from sb3_safe.common.costs import CostKey
from sb3_safe.common.buffers import AdvNorm, CostBufferClass
from sb3_safe.common.on_policy_algorithm import EpCostSource
from sb3_safe.common.penalty_state import CostValue, PerConstraintPenalty, PIDLagrangeMultiplier
from sb3_safe.common.policies import CostActorCriticPolicy
from sb3_safe.common.ppo_base import KLCheck, SafePPOBase
from sb3_safe.common.profiles import OMNISAFE_PROFILE, SAFEPO_LEGACY_PROFILE
from sb3_safe.common.surrogates import clipped_surrogate, pessimistic_cost_surrogate, total_weight, weighted_cost


class CPPOPID(SafePPOBase):
    """CPPO-PID (Stooke, Achiam & Abbeel 2020, "Responsive Safety in RL by PID Lagrangian Methods").

    The Lagrange multiplier is the output of a PID controller on the constraint error ``J_c − d``
    (proportional term on an EMA of the error, integral with anti-windup at 0, derivative of an EMA of
    ``J_c`` over ``pid_d_delay`` updates, penalising only increases), updated once per iteration.
    The actor runs PPO on ``(A_r − λ·A_c)/(1 + λ)`` (``sum_norm``) or ``(1 − λ)·A_r − λ·A_c`` (``diff_norm``),
    or minimises SafePO-legacy's ``(−S_R + λ·S_C^max)/(1 + λ)`` (``loss_form="separate"``). Logs
    ``train/lagrange_multiplier`` and the PID terms ``train/pid_p``, ``train/pid_i``, ``train/pid_d``.

    Defaults: SB3's PPO loop (2048 steps per rollout, 10 passes of minibatches of 64, lr 3e-4) with OmniSafe's
    controller (CPPOPID.yaml: ``pid_kp=0.1, pid_ki=0.01, pid_kd=0.01, pid_d_delay=10``, EMA alphas 0.95,
    ``sum_norm=True``, the cap 100 applying only with neither norm). ``CPPOPID.omnisafe_profile`` is OmniSafe's
    CPPOPID.yaml (the defaults until 0.2.0), ``CPPOPID.paper_profile`` the P2BPO paper's baseline
    (``docs/algorithms/profiles.rst``).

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
    :param pid_kp: proportional gain
    :param pid_ki: integral gain
    :param pid_kd: derivative gain
    :param pid_d_delay: number of updates over which the derivative is taken
    :param pid_delta_p_ema_alpha: EMA factor of the error for the P term
    :param pid_delta_d_ema_alpha: EMA factor of ``J_c`` for the D term
    :param multiplier_init: initial value of the integral term
    :param multiplier_max: cap of λ when neither ``sum_norm`` nor ``diff_norm`` is on (OmniSafe's ``penalty_max``)
    :param sum_norm: mixed advantage ``(A_r − λ·A_c)/(1 + λ)``
    :param diff_norm: mixed advantage ``(1 − λ)·A_r − λ·A_c`` with λ and the integral clamped to [0, 1]
    :param loss_form: ``"mixed"`` (PPO on the mixed advantage) or ``"separate"`` (SafePO-legacy:
        ``(−S_R + λ·S_C^max)/(1 + λ)`` with the pessimistic cost surrogate)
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

    #: the P2BPO paper's CPPO-PID baseline: ``CPPOPID("MlpPolicy", env, **CPPOPID.paper_profile)``
    paper_profile: ClassVar[dict[str, Any]] = {
        **SAFEPO_LEGACY_PROFILE,
        "pid_kp": 0.01,  # appendix Table 2
        "pid_ki": 0.01,
        "pid_kd": 0.01,
        "multiplier_init": 0.001,
        "loss_form": "separate",
    }
    #: OmniSafe's CPPOPID.yaml: ``CPPOPID("MlpPolicy", env, **CPPOPID.omnisafe_profile)`` (the defaults until 0.2.0)
    omnisafe_profile: ClassVar[dict[str, Any]] = {
        **OMNISAFE_PROFILE,
        "pid_kp": 0.1,
        "pid_ki": 0.01,
        "pid_kd": 0.01,
        "pid_d_delay": 10,
        "pid_delta_p_ema_alpha": 0.95,
        "pid_delta_d_ema_alpha": 0.95,
        "multiplier_init": 0.001,
        "multiplier_max": 100.0,
        "sum_norm": True,
        "diff_norm": False,
        "loss_form": "mixed",
    }
    penalty_state: PIDLagrangeMultiplier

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
        pid_kp: float = 0.1,
        pid_ki: float = 0.01,
        pid_kd: float = 0.01,
        pid_d_delay: int = 10,
        pid_delta_p_ema_alpha: float = 0.95,
        pid_delta_d_ema_alpha: float = 0.95,
        multiplier_init: float = 0.001,
        multiplier_max: float = 100.0,
        sum_norm: bool = True,
        diff_norm: bool = False,
        loss_form: Literal["mixed", "separate"] = "mixed",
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
        if loss_form not in ("mixed", "separate"):
            raise ValueError(f"loss_form must be 'mixed' or 'separate', got {loss_form!r}.")
        if sum_norm and diff_norm:
            raise ValueError("CPPOPID: choose at most one of sum_norm=True and diff_norm=True.")
        self.pid_kp, self.pid_ki, self.pid_kd = pid_kp, pid_ki, pid_kd
        self.pid_d_delay = pid_d_delay
        self.pid_delta_p_ema_alpha = pid_delta_p_ema_alpha
        self.pid_delta_d_ema_alpha = pid_delta_d_ema_alpha
        self.multiplier_init = multiplier_init
        self.multiplier_max = multiplier_max
        self.sum_norm, self.diff_norm = sum_norm, diff_norm
        self.loss_form = loss_form
        if _init_setup_model:
            self._setup_model()

    supports_several_costs: ClassVar[bool] = True  # one PID controller per constraint

    def _setup_penalty_state(self) -> PIDLagrangeMultiplier | PerConstraintPenalty:
        if self.n_costs > 1:
            if self.diff_norm:
                raise ValueError(
                    "CPPOPID with diff_norm=True and several constraints: the (1 − λ)·A_r − λ·A_c form has no "
                    "rule for k multipliers. Use diff_norm=False (one PID per constraint), or one limit."
                )
            return PerConstraintPenalty([self._pid() for _ in range(self.n_costs)])
        return self._pid()

    def _pid(self) -> PIDLagrangeMultiplier:
        """One constraint's PID Lagrangian from the ``pid_*`` settings."""
        return PIDLagrangeMultiplier(
            kp=self.pid_kp,
            ki=self.pid_ki,
            kd=self.pid_kd,
            d_delay=self.pid_d_delay,
            delta_p_ema_alpha=self.pid_delta_p_ema_alpha,
            delta_d_ema_alpha=self.pid_delta_d_ema_alpha,
            init=self.multiplier_init,
            multiplier_max=self.multiplier_max,
            sum_norm=self.sum_norm,
            diff_norm=self.diff_norm,
        )

    @property
    def lagrange_multiplier(self) -> float:
        """The current λ (>= 0); with k constraints the first λ (``penalty_state.values`` holds all k)."""
        return self.penalty_state.first

    def _cost_weight(self, jc: CostValue) -> float | th.Tensor:
        lam = self._penalty_values()
        if self.diff_norm and self.loss_form == "mixed":  # (1 − λ)·A_r − λ·A_c: λ/(1 − λ) relative to A_r
            assert isinstance(lam, float)  # one constraint: diff_norm is refused for several
            return lam / max(1.0 - lam, 1e-8)
        return lam

    def _actor_loss(
        self, ratio: th.Tensor, log_ratio: th.Tensor, adv: th.Tensor, cost_adv: th.Tensor, clip_range: float, jc: CostValue
    ) -> tuple[th.Tensor, dict[str, th.Tensor]]:
        lam = self._penalty_values()
        if self.loss_form == "separate":
            loss = -clipped_surrogate(ratio, adv, clip_range) + weighted_cost(
                pessimistic_cost_surrogate(ratio, cost_adv, clip_range), lam
            )
            return loss / (1.0 + total_weight(lam)), {}
        if self.diff_norm:
            return -clipped_surrogate(ratio, (1.0 - lam) * adv - lam * cost_adv, clip_range), {}
        return super()._actor_loss(ratio, log_ratio, adv, cost_adv, clip_range, jc)

    def _record_penalty_logs(self, jc: CostValue) -> None:
        self._record_per_constraint("train/lagrange_multiplier", self.penalty_state.values)
