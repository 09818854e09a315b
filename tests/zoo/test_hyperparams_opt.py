"""The optuna search spaces of ``sb3-safe train -optimize`` and its own flags (--objective-cost-coef, --search-space)."""

from __future__ import annotations

import optuna
import pytest

from sb3_safe.config.algos import OFF_POLICY_ALGO_CLASS_NAMES, SAFE_ALGO_CLASS_NAMES, get_algo
from sb3_safe.zoo.hyperparams_opt import LOOPS, PENALTY_SPACES, SAFE_SAMPLERS, convert_safe_params
from sb3_safe.zoo.train import configure_optimization, pop_our_flags


def _sample(algo: str, space: str, n_envs: int = 20, seed: int = 0) -> dict:
    trial = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=seed)).ask()
    return SAFE_SAMPLERS[algo](trial, 1, n_envs, {"search_space": space})


def test_every_safe_algorithm_has_a_loop_and_a_penalty_space():
    every = set(SAFE_ALGO_CLASS_NAMES) | set(OFF_POLICY_ALGO_CLASS_NAMES)
    assert set(SAFE_SAMPLERS) == every == set(LOOPS) == set(PENALTY_SPACES)


@pytest.mark.parametrize("algo", sorted(OFF_POLICY_ALGO_CLASS_NAMES))
def test_off_policy_samples_build_the_algorithm(algo):
    """SACLag, TD3Lag and DDPGLag: the update's rates, minibatch, period and network, the multiplier's rate, and for
    TD3Lag/DDPGLag a Gaussian exploration noise (built for the env's actions; the converter writes it back as the
    zoo's noise_type/noise_std). ``-optimize`` on them once failed with a KeyError."""
    from stable_baselines3.common.noise import NormalActionNoise

    trial = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=0)).ask()
    params = SAFE_SAMPLERS[algo](trial, 1, 1, {"search_space": "full"})
    assert {"learning_rate", "batch_size", "tau", "gamma", "train_freq", "policy_kwargs", "multiplier_lr"} <= set(params)
    assert (algo != "sac_lag") == isinstance(params.get("action_noise"), NormalActionNoise)
    model = get_algo(algo)("MlpPolicy", "SafeToySpeed-v0", **params, device="cpu")
    assert model.batch_size == params["batch_size"] and model.multiplier_lr == params["multiplier_lr"]
    converted = convert_safe_params(trial.params)
    assert ("noise_type" in converted) == (algo != "sac_lag") and "net_arch" not in converted
    penalty = SAFE_SAMPLERS[algo](trial, 1, 1, {"search_space": "penalty"})
    assert set(penalty) == ({"multiplier_lr"} if algo == "sac_lag" else {"multiplier_lr", "action_noise"})


@pytest.mark.parametrize("algo", sorted(SAFE_ALGO_CLASS_NAMES))
def test_sampled_parameters_build_the_algorithm(algo):
    """Every sampled key is a constructor argument (or the zoo's policy_kwargs), and the model builds with them."""
    params = _sample(algo, "full", n_envs=2)
    model = get_algo(algo)("MlpPolicy", "SafeToySpeed-v0", **params, device="cpu")
    assert model.n_steps == params["n_steps"]


def test_penalty_space_keeps_the_loop():
    full, penalty = _sample("ppo_lag", "full"), _sample("ppo_lag", "penalty")
    assert {"n_steps", "batch_size", "learning_rate", "policy_kwargs"} <= set(full)
    assert set(penalty) == {"multiplier_lr", "ep_cost_confidence"}
    assert _sample("unconstrained_ppo", "penalty") == {}
    assert set(_sample("cppo_pid", "penalty")) == {"pid_kp", "pid_ki", "pid_kd", "ep_cost_confidence"}


@pytest.mark.parametrize("algo", sorted(set(SAFE_ALGO_CLASS_NAMES) - {"unconstrained_ppo"}))
def test_the_cost_bound_is_in_every_safe_on_policy_penalty_space(algo):
    """``ep_cost_confidence`` (z of the upper bound on J_c) sets how far below the limit the rule aims: every safe
    on-policy algorithm searches it, among 0, 1 and 2, and the model takes it."""
    seen = {_sample(algo, "penalty", seed=seed)["ep_cost_confidence"] for seed in range(30)}
    assert seen == {0.0, 1.0, 2.0}
    params = _sample(algo, "full", n_envs=2, seed=1)
    assert (
        get_algo(algo)("MlpPolicy", "SafeToySpeed-v0", **params, device="cpu").ep_cost_confidence
        == params["ep_cost_confidence"]
    )


def test_rollout_sizes_scale_with_the_number_of_envs():
    """n_steps is chosen among about 2k-16k env steps per rollout in all, rounded to two digits per env."""
    seen = {_sample("ppo_lag", "full", n_envs=20, seed=seed)["n_steps"] for seed in range(40)}
    assert seen == {100, 200, 410, 820}
    seen_one = {_sample("cpo", "full", n_envs=1, seed=seed)["n_steps"] for seed in range(40)}
    assert seen_one == {2000, 4100, 8200, 16000}


def test_unknown_search_space_is_refused():
    trial = optuna.create_study().ask()
    with pytest.raises(ValueError, match="unknown search space 'loops'"):
        SAFE_SAMPLERS["ppo_lag"](trial, 1, 1, {"search_space": "loops"})


def test_converter_turns_net_arch_into_policy_kwargs():
    assert convert_safe_params({"net_arch": "medium", "n_steps": 200}) == {
        "n_steps": 200,
        "policy_kwargs": {"net_arch": [128, 128]},
    }


def test_optimize_flags_are_taken_out_before_the_zoo_parses():
    argv = ["--algo", "ppo_lag", "--objective-cost-coef", "10", "--search-space=penalty", "-optimize"]
    values = pop_our_flags(argv)
    assert argv == ["--algo", "ppo_lag", "-optimize"]
    assert values == {"--objective-cost-coef": "10", "--search-space": "penalty"}

    class Manager:
        objective_cost_coef = 1.0
        search_space = "full"

    configure_optimization(Manager, values)
    assert Manager.objective_cost_coef == 10.0 and Manager.search_space == "penalty"
    with pytest.raises(ValueError, match="--objective-cost-coef must be a number >= 0, got 'x'"):
        configure_optimization(Manager, {"--objective-cost-coef": "x"})
    with pytest.raises(ValueError, match="--search-space must be one of full, penalty"):
        configure_optimization(Manager, {"--search-space": "all"})
    with pytest.raises(ValueError, match="--search-space needs a value"):
        pop_our_flags(["--search-space"])
