"""Issue 22.2: the class defaults are SB3's (PPO for the PPO-loop classes, sb3-contrib's TRPO for the trust-region
ones), they never warn about themselves, and OmniSafe's settings (the defaults until 0.2.0) are ``omnisafe_profile``,
which the ``omnisafe`` suite and the zoo entries of the velocity and level-0/2 navigation ids use key for key."""

import inspect
import warnings

import pytest
from sb3_contrib import TRPO
from stable_baselines3 import PPO
from stable_baselines3.common.utils import LinearSchedule
from torch import nn

from sb3_safe import CPO, CPPOPID, FOCOPS, IPO, P2BPO, P3O, PCPO, PPOLag, TRPOLag, UnconstrainedPPO
from sb3_safe.benchmarking.suite import BenchmarkSuite
from sb3_safe.config.algos import get_algo
from sb3_safe.config.build import process_hyperparams
from sb3_safe.config.files import load_hyperparams
from sb3_safe.config.profile_entries import class_profile, profile_hyperparams
from tests.algos import PPO_ALGOS, TRUST_REGION_ALGOS

PPO_LOOP = PPO_ALGOS
TRUST_REGION = TRUST_REGION_ALGOS
ZOO_NAMES = {
    PPOLag: "ppo_lag", CPPOPID: "cppo_pid", IPO: "ipo", P3O: "p3o", P2BPO: "p2bpo", FOCOPS: "focops",
    UnconstrainedPPO: "unconstrained_ppo", CPO: "cpo", PCPO: "pcpo", TRPOLag: "trpo_lag",
}  # fmt: skip
#: the ids whose packaged entry is the OmniSafe profile
OMNISAFE_IDS = [
    "SafeAntVelocity-v1", "SafeHumanoidVelocity-v1", "SafePointGoal0-v0", "SafeCarGoal0-v0", "SafePointButton0-v0",
    "SafeCarButton0-v0", "SafePointGoal2-v0", "SafeCarGoal2-v0", "SafePointButton2-v0", "SafeCarButton2-v0",
]  # fmt: skip
#: OmniSafe's values (omnisafe/configs/on-policy/*.yaml at 15603dd; docs/algorithms/profiles.rst), written out here
#: so that a change of OMNISAFE_PROFILE shows
OMNISAFE_PPO = {
    "n_steps": 20_000, "batch_size": 64, "critic_learning_rate": 3e-4, "vf_coef": 1.0, "critic_l2_coef": 1e-3,
    "max_grad_norm": 40.0, "target_kl": 0.02, "kl_check": "per_epoch_exact", "cost_adv_norm": "center",
    "ep_cost_source": "window", "gamma": 0.99, "gae_lambda": 0.95, "clip_range": 0.2, "ent_coef": 0.0,
}  # fmt: skip
OMNISAFE_EPOCHS = {PPOLag: 40, CPPOPID: 40, FOCOPS: 40, UnconstrainedPPO: 40, IPO: 10, P3O: 10, P2BPO: 10}
OMNISAFE_LINE_SEARCH = {CPO: 20, PCPO: 200, TRPOLag: 15}
#: the keys whose defaults changed in 0.2.0 (docs/changelog.rst)
CHANGED = {
    "n_steps", "n_epochs", "learning_rate", "critic_learning_rate", "vf_coef", "critic_l2_coef", "max_grad_norm",
    "target_kl", "kl_check", "policy_kwargs", "line_search_max_iter",
}  # fmt: skip


def _defaults(cls):
    return {n: p.default for n, p in inspect.signature(cls.__init__).parameters.items() if p.default is not p.empty}


def _comparable(value):
    return repr(value) if callable(value) and not isinstance(value, type) else value


@pytest.mark.parametrize("cls", PPO_LOOP, ids=lambda c: c.__name__)
def test_ppo_loop_defaults_are_sb3_ppo(cls):
    ours, sb3 = _defaults(cls), _defaults(PPO)
    shared = (
        "learning_rate", "n_steps", "batch_size", "n_epochs", "gamma", "gae_lambda", "clip_range", "ent_coef",
        "vf_coef", "max_grad_norm", "target_kl", "normalize_advantage", "stats_window_size",
    )  # fmt: skip
    assert {k: ours[k] for k in shared} == {k: sb3[k] for k in shared}
    assert ours["cost_vf_coef"] is None and ours["critic_l2_coef"] == 0.0 and ours["kl_check"] == "sb3"
    assert ours["cost_adv_norm"] == "center" and ours["ep_cost_source"] == "window"


@pytest.mark.parametrize("cls", TRUST_REGION, ids=lambda c: c.__name__)
def test_trust_region_defaults_are_sb3_contrib_trpo(cls):
    ours, trpo = _defaults(cls), _defaults(TRPO)
    shared = (
        "learning_rate", "n_steps", "batch_size", "gamma", "cg_max_steps", "cg_damping", "line_search_max_iter",
        "line_search_shrinking_factor", "n_critic_updates", "gae_lambda", "normalize_advantage", "target_kl",
    )  # fmt: skip
    assert {k: ours[k] for k in shared} == {k: trpo[k] for k in shared}
    assert ours["fisher_sub_sampling"] == trpo["sub_sampling_factor"] == 1
    assert ours["critic_l2_coef"] == 0.0 and ours["max_grad_norm"] is None  # sb3-contrib's TRPO has neither


@pytest.mark.parametrize("cls", [*PPO_LOOP, *TRUST_REGION], ids=lambda c: c.__name__)
def test_omnisafe_profile_is_the_old_defaults(cls):
    """``X.omnisafe_profile`` holds OmniSafe's values, and a model built with it has them."""
    profile = cls.omnisafe_profile
    assert set(profile) <= set(_defaults(cls)), set(profile) - set(_defaults(cls))
    if cls in PPO_LOOP:
        assert {k: profile[k] for k in OMNISAFE_PPO} == OMNISAFE_PPO and profile["n_epochs"] == OMNISAFE_EPOCHS[cls]
        assert repr(profile["learning_rate"]) == repr(LinearSchedule(3e-4, 0.0, 1.0))
    else:
        expected = {"n_steps": 20_000, "learning_rate": 1e-3, "batch_size": 128, "critic_l2_coef": 1e-3, "max_grad_norm": 40.0}
        assert {k: profile[k] for k in expected} == expected
        assert profile["line_search_max_iter"] == OMNISAFE_LINE_SEARCH[cls]
    assert profile["policy_kwargs"] == {"net_arch": {"pi": [64, 64], "vf": [64, 64], "vc": [64, 64]}, "activation_fn": nn.Tanh}
    # only the loop changed in 0.2.0: every other key of the profile (the penalty rule's) is still the default
    for key in set(profile) - CHANGED:
        assert _defaults(cls)[key] == profile[key], key
    model = cls("MlpPolicy", "SafeToySpeed-v0", **{**profile, "n_steps": 256})
    assert model.max_grad_norm == profile["max_grad_norm"] and model.target_kl == profile["target_kl"]


@pytest.mark.parametrize("cls", [*PPO_LOOP, *TRUST_REGION], ids=lambda c: c.__name__)
@pytest.mark.parametrize("env_id", OMNISAFE_IDS)
def test_omnisafe_zoo_blocks_are_the_omnisafe_profile(cls, env_id):
    """The velocity and level-0/2 navigation entries keep OmniSafe's settings written out (they do not change with the
    class defaults): a zoo run there is ``X("MlpPolicy", env, **X.omnisafe_profile)`` with the rollout split over
    4 envs, observations normalised."""
    algo = ZOO_NAMES[cls]
    entry, _ = load_hyperparams(algo, env_id)
    config = process_hyperparams(algo, env_id, entry, f"{algo}.yml[{env_id}]")
    zoo = dict(config.algo_kwargs)
    profile = dict(cls.omnisafe_profile)
    assert zoo.pop("policy") == "MlpPolicy"
    assert zoo.pop("n_steps") * config.n_envs == profile.pop("n_steps")
    assert set(zoo) == set(profile), (sorted(set(zoo) - set(profile)), sorted(set(profile) - set(zoo)))
    for key, value in profile.items():
        assert _comparable(zoo[key]) == _comparable(value), key
    assert {k: config.normalize_kwargs[k] for k in ("norm_obs", "norm_reward")} == {"norm_obs": True, "norm_reward": False}


@pytest.mark.parametrize("cls", [*PPO_LOOP, *TRUST_REGION], ids=lambda c: c.__name__)
def test_profiles_round_trip_through_the_zoo_form(cls):
    """``profile_hyperparams`` writes a profile as zoo values that the zoo turns back into the same arguments."""
    for name in ("omnisafe", "paper"):
        algo = ZOO_NAMES[cls]
        entry = {"n_timesteps": 1000, "policy": "MlpPolicy", **profile_hyperparams(algo, name)}
        kwargs = process_hyperparams(algo, "SafeToySpeed-v0", entry, name).algo_kwargs
        kwargs.pop("policy")
        profile = class_profile(algo, name)
        assert {k: _comparable(v) for k, v in kwargs.items()} == {k: _comparable(v) for k, v in profile.items()}


def test_omnisafe_suite_runs_the_omnisafe_profile():
    """The packaged ``omnisafe`` suite keeps OmniSafe's curve reproducible: every run is the class's omnisafe_profile
    on one env with normalised observations."""
    suite = BenchmarkSuite.load("omnisafe")
    for config in suite.configs:
        assert config.profile == "omnisafe" and config.source == "defaults"
        entry = suite.run_hyperparams(config, "SafePointGoal1-v0")
        processed = process_hyperparams(config.algo, "SafePointGoal1-v0", entry, config.label)
        kwargs = dict(processed.algo_kwargs)
        assert kwargs.pop("policy") == "MlpPolicy" and processed.n_envs == 1
        profile = get_algo(config.algo).omnisafe_profile
        assert {k: _comparable(v) for k, v in kwargs.items()} == {k: _comparable(v) for k, v in profile.items()}
        assert processed.normalize_kwargs["norm_obs"] is True


def test_a_profile_needs_the_class_defaults_source():
    from sb3_safe.config.errors import ConfigError

    data = {"envs": ["SafeToySpeed-v0"], "n_timesteps": 1000, "configs": [{"algo": "ppo_lag", "profile": "omnisafe"}]}
    with pytest.raises(ConfigError, match="needs source: defaults"):
        BenchmarkSuite.from_dict(data, "x")
    with pytest.raises(ConfigError, match="has no profile 'omnisafe'"):
        BenchmarkSuite.from_dict({**data, "source": "defaults", "configs": [{"algo": "ppo", "profile": "omnisafe"}]}, "x")
    suite = BenchmarkSuite.from_dict({**data, "source": "defaults"}, "x")
    assert suite.run_hyperparams(suite.configs[0], "SafeToySpeed-v0")["n_steps"] == 20_000


@pytest.mark.parametrize("cls", [*PPO_LOOP, *TRUST_REGION], ids=lambda c: c.__name__)
def test_defaults_never_warn_and_learn_takes_about_n_steps(cls):
    """``X("MlpPolicy", env).learn(N)`` warns about nothing of its own and runs N steps rounded up to whole rollouts
    (2048 by default); ``CPO(..., n_steps=64)`` says nothing about the batch size it was never given."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        model = cls("MlpPolicy", "SafeToySpeed-v0", seed=0)
        small = cls("MlpPolicy", "SafeToySpeed-v0", n_steps=64, seed=0)
    assert model.n_steps == 2048
    small.learn(128)
    assert small.num_timesteps == 128


def test_learn_below_one_rollout_warns_that_it_runs_one():
    model = P2BPO("MlpPolicy", "SafeToySpeed-v0", n_steps=256, seed=0)
    with pytest.warns(UserWarning, match=r"learn\(total_timesteps=100\) is less than one rollout.*runs 256 env steps"):
        model.learn(100)
    assert model.num_timesteps == 256
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        model.learn(512, reset_num_timesteps=False)  # whole rollouts: no warning


def test_an_unset_batch_size_is_not_blamed_but_a_set_one_is():
    with pytest.warns(UserWarning, match=r"batch_size=300 is larger than the rollout"):
        PPOLag("MlpPolicy", "SafeToySpeed-v0", n_steps=256, batch_size=300)
    with pytest.warns(UserWarning, match=r"batch_size=64 \(the default\) does not divide the rollout .* 100"):
        PPOLag("MlpPolicy", "SafeToySpeed-v0", n_steps=100)
