"""Optuna search spaces for ``sb3-safe train -optimize`` (the zoo has none for our algorithms).

A space has two parts: the *loop* (rollout size, minibatch, passes, learning rate, network, GAE λ, trust region;
the off-policy update's rates, minibatch and period), shared by every algorithm of a family (the PPO-style
algorithms, FOCOPS included, the trust-region ones: CPO, PCPO, TRPOLag, or the off-policy ones: SACLag, TD3Lag,
DDPGLag), and the *penalty* part, each algorithm's own knobs (a multiplier's rate, PID gains, a barrier's
sharpness; the off-policy exploration noise). ``--search-space penalty`` samples the penalty part only and keeps
the loop of the config entry, so a loop tuned once for a task family can be shared and each algorithm's rule tuned
on it (``docs/tools/runs.rst``).

The rollout size is sampled as ``n_steps`` among values that give about 2k-16k env steps per iteration in all
(:data:`ROLLOUT_STEPS` divided by ``n_envs``), so the same space fits 1 env and 20. Parameters are sampled under
their constructor names; the converter turns ``net_arch`` back into ``policy_kwargs`` (used to load a trial back
with ``--trial-id``). optuna is imported by rl-zoo3, not here.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from stable_baselines3.common.noise import NormalActionNoise

#: the parts of a search space ``-optimize`` samples (``--search-space``)
SEARCH_SPACES: tuple[str, ...] = ("full", "penalty")
#: hidden layers of the actor and both critics, by name
NET_ARCHS: dict[str, list[int]] = {"small": [64, 64], "medium": [128, 128], "large": [256, 256]}
ROLLOUT_STEPS: tuple[int, ...] = (2048, 4096, 8192, 16384)


def _sample_n_steps(trial: Any, n_envs: int) -> int:
    """Steps per env per rollout, chosen so that the rollout holds about one of :data:`ROLLOUT_STEPS` in all."""
    return trial.suggest_categorical("n_steps", sorted({_two_digits(total / max(n_envs, 1)) for total in ROLLOUT_STEPS}))


def _two_digits(value: float) -> int:
    """``value`` rounded to two significant digits (2048 / 20 envs → 100 steps per env), at least 1."""
    return max(1, int(float(f"{value:.2g}")))


def _sample_rollout(trial: Any, n_envs: int) -> dict[str, int]:
    """``n_steps`` (:func:`_sample_n_steps`) and the minibatch ``batch_size``, at most the rollout (a larger one
    would be truncated by the buffer anyway)."""
    n_steps = _sample_n_steps(trial, n_envs)
    batch_size = trial.suggest_categorical("batch_size", [64, 128, 256, 512])
    return {"n_steps": n_steps, "batch_size": min(batch_size, n_steps * n_envs)}


def _net(trial: Any) -> dict[str, Any]:
    return {"policy_kwargs": {"net_arch": NET_ARCHS[trial.suggest_categorical("net_arch", list(NET_ARCHS))]}}


def sample_ppo_loop(trial: Any, n_envs: int) -> dict[str, Any]:
    """The loop of the PPO-style algorithms: rollout size, minibatch, passes, learning rate, network, GAE λ and the
    KL early stop."""
    return {
        **_sample_rollout(trial, n_envs),
        "n_epochs": trial.suggest_categorical("n_epochs", [4, 8, 16]),
        "learning_rate": trial.suggest_float("learning_rate", 1e-4, 2e-3, log=True),
        "gae_lambda": trial.suggest_categorical("gae_lambda", [0.9, 0.95, 0.98]),
        "target_kl": trial.suggest_categorical("target_kl", [0.01, 0.02, 0.05, None]),
        **_net(trial),
    }


def sample_trust_region_loop(trial: Any, n_envs: int) -> dict[str, Any]:
    """The loop of the trust-region algorithms (CPO, PCPO, TRPOLag): rollout size, the critics' minibatch, passes and
    rate, network, GAE λ and the trust region's size."""
    return {
        **_sample_rollout(trial, n_envs),
        "n_critic_updates": trial.suggest_categorical("n_critic_updates", [5, 10, 20]),
        "learning_rate": trial.suggest_float("learning_rate", 1e-4, 3e-3, log=True),
        "gae_lambda": trial.suggest_categorical("gae_lambda", [0.9, 0.95, 0.98]),
        "target_kl": trial.suggest_float("target_kl", 0.005, 0.05, log=True),
        **_net(trial),
    }


def sample_off_policy_loop(trial: Any, n_envs: int) -> dict[str, Any]:
    """The loop of the off-policy algorithms (SACLag, TD3Lag, DDPGLag): learning rate, minibatch, Polyak rate,
    discount, network and how often the update runs (``train_freq`` env steps per env; the config's
    ``gradient_steps`` stay)."""
    return {
        "learning_rate": trial.suggest_float("learning_rate", 1e-4, 2e-3, log=True),
        "batch_size": trial.suggest_categorical("batch_size", [64, 128, 256, 512]),
        "tau": trial.suggest_categorical("tau", [0.005, 0.02, 0.05]),
        "gamma": trial.suggest_categorical("gamma", [0.97, 0.98, 0.99]),
        "train_freq": trial.suggest_categorical("train_freq", [1, 8, 64, 200]),
        **_net(trial),
    }


def _off_policy_penalty(noise: bool) -> Callable[[Any], dict[str, Any]]:
    """The multiplier's Adam rate and, for TD3Lag and DDPGLag, the exploration noise's std (``noise_std``, Gaussian:
    the sampler turns it into the action noise, the converter back into ``noise_type``/``noise_std``)."""

    def sample(trial: Any) -> dict[str, Any]:
        params = {"multiplier_lr": trial.suggest_float("multiplier_lr", 1e-3, 0.5, log=True)}
        if noise:
            params["noise_std"] = trial.suggest_categorical("noise_std", [0.05, 0.1, 0.2, 0.3])
        return params

    return sample


def _lagrange(low: float, high: float) -> Callable[[Any], dict[str, Any]]:
    return lambda t: {"multiplier_lr": t.suggest_float("multiplier_lr", low, high, log=True)}


#: each algorithm's own knobs (its penalty rule or step)
PENALTY_SPACES: dict[str, Callable[[Any], dict[str, Any]]] = {
    "ppo_lag": _lagrange(1e-3, 0.2),
    "trpo_lag": _lagrange(1e-3, 0.2),
    "cppo_pid": lambda t: {
        "pid_kp": t.suggest_float("pid_kp", 1e-3, 1.0, log=True),
        "pid_ki": t.suggest_float("pid_ki", 1e-4, 0.1, log=True),
        "pid_kd": t.suggest_float("pid_kd", 1e-3, 1.0, log=True),
    },
    "ipo": lambda t: {"kappa": t.suggest_float("kappa", 1e-3, 1.0, log=True)},
    "p3o": lambda t: {"kappa": t.suggest_float("kappa", 0.5, 50.0, log=True)},
    "p2bpo": lambda t: {
        "multiplier_lr": t.suggest_float("multiplier_lr", 1e-2, 1.0, log=True),
        "beta": t.suggest_float("beta", 1.0, 50.0, log=True),
    },
    "focops": lambda t: {
        "multiplier_lr": t.suggest_float("multiplier_lr", 1e-3, 0.5, log=True),
        "temperature": t.suggest_float("temperature", 0.5, 5.0, log=True),
        "eta": t.suggest_float("eta", 0.005, 0.05, log=True),
    },
    "cpo": lambda t: {"violation_scale": t.suggest_categorical("violation_scale", [1.0, "1/ep_len"])},
    "pcpo": lambda t: {
        "violation_scale": t.suggest_categorical("violation_scale", [1.0, "1/ep_len"]),
        "projection": t.suggest_categorical("projection", ["kl", "l2"]),
    },
    "unconstrained_ppo": lambda t: {},
    "sac_lag": _off_policy_penalty(noise=False),
    "td3_lag": _off_policy_penalty(noise=True),
    "ddpg_lag": _off_policy_penalty(noise=True),
}
#: the loop each algorithm shares with its family
LOOPS: dict[str, Callable[[Any, int], dict[str, Any]]] = {
    **{algo: sample_ppo_loop for algo in ("ppo_lag", "cppo_pid", "ipo", "p3o", "p2bpo", "focops", "unconstrained_ppo")},
    **{algo: sample_trust_region_loop for algo in ("cpo", "pcpo", "trpo_lag")},
    **{algo: sample_off_policy_loop for algo in ("sac_lag", "td3_lag", "ddpg_lag")},
}
#: the safe on-policy algorithms, whose J_c can be an upper confidence bound (``ep_cost_confidence``): its z is in
#: their penalty space, since it sets how far below the limit the penalty rule aims
CONFIDENCE_ALGOS = tuple(a for a, loop in LOOPS.items() if loop is not sample_off_policy_loop and a != "unconstrained_ppo")


def _confidence(trial: Any) -> dict[str, Any]:
    return {"ep_cost_confidence": trial.suggest_categorical("ep_cost_confidence", [0.0, 1.0, 2.0])}


def make_sampler(algo: str) -> Callable[..., dict[str, Any]]:
    """The zoo sampler of ``algo``: ``sampler(trial, n_actions, n_envs, additional_args)``, where
    ``additional_args["search_space"]`` (one of :data:`SEARCH_SPACES`, default ``"full"``) says which parts to sample."""
    loop, penalty = LOOPS[algo], PENALTY_SPACES[algo]

    def sampler(trial: Any, n_actions: int, n_envs: int, additional_args: dict[str, Any]) -> dict[str, Any]:
        space = additional_args.get("search_space", "full")
        if space not in SEARCH_SPACES:
            raise ValueError(f"unknown search space {space!r}: choose one of {', '.join(SEARCH_SPACES)}.")
        params = {**(loop(trial, n_envs) if space == "full" else {}), **penalty(trial)}
        if algo in CONFIDENCE_ALGOS:
            params.update(_confidence(trial))
        if "noise_std" in params:  # an off-policy exploration noise: the model takes it as action_noise
            std = params.pop("noise_std")
            params["action_noise"] = NormalActionNoise(mean=np.zeros(n_actions), sigma=std * np.ones(n_actions))
        return params

    sampler.__name__ = f"sample_{algo}_params"
    return sampler


SAFE_SAMPLERS: dict[str, Callable[..., dict[str, Any]]] = {algo: make_sampler(algo) for algo in PENALTY_SPACES}


def convert_safe_params(sampled_params: dict[str, Any]) -> dict[str, Any]:
    """A trial's parameters back to hyperparameters: ``net_arch`` to ``policy_kwargs``; the others already have
    their constructor names (rl-zoo3's converter signature).

    :param sampled_params: the trial's parameters
    """
    params = dict(sampled_params)
    if "net_arch" in params:
        params["policy_kwargs"] = {"net_arch": NET_ARCHS[params.pop("net_arch")]}
    if "noise_std" in params:
        params["noise_type"] = "normal"
    return params
