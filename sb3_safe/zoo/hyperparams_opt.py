"""Optuna search spaces for ``sb3-safe train -optimize`` (the zoo has none for our algorithms).

The shared PPO-style space is the same for the PPO-style algorithms (FOCOPS included), the trust-region space for
CPO, PCPO and TRPOLag; each adds the one or two knobs of its penalty or step.
The parameters are sampled under their constructor names, so the converter (used to load a trial back with
``--trial-id``) is the identity. optuna is imported by rl-zoo3, not here.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any


def sample_safe_ppo_params(trial: Any, n_actions: int, n_envs: int, additional_args: dict[str, Any]) -> dict[str, Any]:
    """The part of the space shared by the safe PPO-style algorithms (rollout size, minibatch, lr, discount, clip)."""
    n_steps = trial.suggest_categorical("n_steps", [128, 256, 512, 1024, 2048])
    batch_size = trial.suggest_categorical("batch_size", [32, 64, 128, 256, 512])
    params = {
        "n_steps": n_steps,
        # a minibatch larger than the rollout would be truncated by the buffer anyway
        "batch_size": min(batch_size, n_steps * n_envs),
        "n_epochs": trial.suggest_categorical("n_epochs", [5, 10, 20]),
        "learning_rate": trial.suggest_float("learning_rate", 1e-5, 3e-3, log=True),
        "gamma": trial.suggest_categorical("gamma", [0.98, 0.99, 0.995]),
        "gae_lambda": trial.suggest_categorical("gae_lambda", [0.9, 0.95, 0.98]),
        "clip_range": trial.suggest_categorical("clip_range", [0.1, 0.2, 0.3]),
    }
    return params


def sample_safe_trust_region_params(
    trial: Any, n_actions: int, n_envs: int, additional_args: dict[str, Any]
) -> dict[str, Any]:
    """The space shared by the trust-region algorithms (CPO, PCPO, TRPOLag): rollout size, the critics' minibatch
    and rate, discount, the trust region's size and the conjugate-gradient and line-search budgets."""
    n_steps = trial.suggest_categorical("n_steps", [512, 1024, 2048, 4096])
    batch_size = trial.suggest_categorical("batch_size", [64, 128, 256, 512])
    return {
        "n_steps": n_steps,
        "batch_size": min(batch_size, n_steps * n_envs),
        "n_critic_updates": trial.suggest_categorical("n_critic_updates", [5, 10, 20]),
        "learning_rate": trial.suggest_float("learning_rate", 1e-4, 3e-3, log=True),
        "gamma": trial.suggest_categorical("gamma", [0.98, 0.99, 0.995]),
        "gae_lambda": trial.suggest_categorical("gae_lambda", [0.9, 0.95, 0.98]),
        "target_kl": trial.suggest_float("target_kl", 0.005, 0.05, log=True),
        "cg_max_steps": trial.suggest_categorical("cg_max_steps", [10, 15, 25]),
        "line_search_max_iter": trial.suggest_categorical("line_search_max_iter", [10, 20, 50]),
    }


def _with(extra: Callable[[Any], dict[str, Any]]) -> Callable[..., dict[str, Any]]:
    def sampler(trial: Any, n_actions: int, n_envs: int, additional_args: dict[str, Any]) -> dict[str, Any]:
        return {**sample_safe_ppo_params(trial, n_actions, n_envs, additional_args), **extra(trial)}

    return sampler


def _trust_region_with(extra: Callable[[Any], dict[str, Any]]) -> Callable[..., dict[str, Any]]:
    def sampler(trial: Any, n_actions: int, n_envs: int, additional_args: dict[str, Any]) -> dict[str, Any]:
        return {**sample_safe_trust_region_params(trial, n_actions, n_envs, additional_args), **extra(trial)}

    return sampler


SAFE_SAMPLERS: dict[str, Callable[..., dict[str, Any]]] = {
    "ppo_lag": _with(lambda t: {"multiplier_lr": t.suggest_float("multiplier_lr", 1e-3, 0.5, log=True)}),
    "cppo_pid": _with(
        lambda t: {
            "pid_kp": t.suggest_float("pid_kp", 1e-3, 1.0, log=True),
            "pid_ki": t.suggest_float("pid_ki", 1e-4, 0.1, log=True),
            "pid_kd": t.suggest_float("pid_kd", 1e-4, 0.1, log=True),
        }
    ),
    "ipo": _with(lambda t: {"kappa": t.suggest_float("kappa", 1e-3, 1.0, log=True)}),
    "p3o": _with(lambda t: {"kappa": t.suggest_float("kappa", 1.0, 50.0, log=True)}),
    "unconstrained_ppo": sample_safe_ppo_params,
    "p2bpo": _with(
        lambda t: {
            "multiplier_lr": t.suggest_float("multiplier_lr", 1e-2, 1.0, log=True),
            "beta": t.suggest_float("beta", 1.0, 50.0, log=True),
        }
    ),
    "cpo": _trust_region_with(lambda t: {"violation_scale": t.suggest_categorical("violation_scale", [1.0, "1/ep_len"])}),
    "pcpo": _trust_region_with(
        lambda t: {
            "violation_scale": t.suggest_categorical("violation_scale", [1.0, "1/ep_len"]),
            "projection": t.suggest_categorical("projection", ["kl", "l2"]),
        }
    ),
    "trpo_lag": _trust_region_with(lambda t: {"multiplier_lr": t.suggest_float("multiplier_lr", 1e-3, 0.5, log=True)}),
    "focops": _with(
        lambda t: {
            "multiplier_lr": t.suggest_float("multiplier_lr", 1e-3, 0.5, log=True),
            "temperature": t.suggest_float("temperature", 0.5, 5.0, log=True),
            "eta": t.suggest_float("eta", 0.005, 0.05, log=True),
        }
    ),
}


def convert_safe_params(params: dict[str, Any]) -> dict[str, Any]:
    """Trial parameters back to hyperparameters: our samplers use the constructor names, so a copy."""
    return dict(params)
