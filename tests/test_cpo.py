"""CPO, PCPO and TRPOLag: what their update does (docs/algorithms/cpo.rst), their defaults and profiles, and
learning on the toy task. The generic checks (spaces, VecEnvs, VecNormalize, callbacks, save/load/continue, same
seed same run, logging keys) run on them in tests/test_run.py and tests/test_save_load.py (tests/algos.py)."""

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env

from sb3_safe import CPO, FOCOPS, PCPO, TRPOLag
from tests.algos import TRUST_REGION_ALGOS, ids

TRUST_REGION_IDS = ids(TRUST_REGION_ALGOS)

KW = dict(n_steps=100, batch_size=50, n_critic_updates=2, learning_rate=3e-3, target_kl=0.05, cost_limit=10.0,
          policy_kwargs=dict(net_arch=[16]))  # fmt: skip


def _env(seed=0, n_envs=2, env_id="SafeToySpeed-v0"):
    return make_vec_env(env_id, n_envs=n_envs, seed=seed)


def test_string_env_defaults_and_omnisafe_profile():
    """The defaults are sb3-contrib TRPO's (issue 22); OmniSafe's are the omnisafe_profile."""
    for algo, search in ((CPO, 20), (PCPO, 200), (TRPOLag, 15)):
        model = algo("MlpPolicy", "SafeToySpeed-v0")
        assert (model.n_steps, model.batch_size, model.n_critic_updates, model.target_kl) == (2048, 128, 10, 0.01)
        assert (model.cg_max_steps, model.cg_damping, model.line_search_max_iter) == (15, 0.1, 10)
        assert model.critic_lr_schedule(1.0) == 1e-3 and model.max_grad_norm is None and model.cost_adv_norm == "center"
        omnisafe = algo("MlpPolicy", "SafeToySpeed-v0", **algo.omnisafe_profile)
        assert (omnisafe.n_steps, omnisafe.line_search_max_iter, omnisafe.max_grad_norm) == (20_000, search, 40.0)
    assert PCPO("MlpPolicy", "SafeToySpeed-v0").require_improvement is False


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"target_kl": 0.0}, "target_kl"),
        ({"line_search_shrinking_factor": 1.0}, "line_search_shrinking_factor"),
        ({"cg_max_steps": 0}, "cg_max_steps"),
        ({"fisher_sub_sampling": 0}, "fisher_sub_sampling"),
        ({"kl_dims": "max"}, "kl_dims"),
        ({"violation_scale": "1-gamma"}, "violation_scale"),
    ],
)
def test_bad_arguments_name_themselves(kwargs, match):
    with pytest.raises(ValueError, match=match):
        CPO("MlpPolicy", "SafeToySpeed-v0", n_steps=64, batch_size=64, **kwargs)
    with pytest.raises(ValueError, match="projection"):
        PCPO("MlpPolicy", "SafeToySpeed-v0", n_steps=64, batch_size=64, projection="l1")


class _Logged(BaseCallback):
    """The logger's values of every update and, at every rollout start, the progress remaining and the std."""

    def __init__(self, keys):
        super().__init__()
        self.keys, self.values, self.stds = keys, [], []

    def _on_rollout_start(self):
        values = {k: self.model.logger.name_to_value.get(k) for k in self.keys}
        if values[self.keys[0]] is not None:
            self.values.append(values)
        if hasattr(self.model.policy, "log_std"):
            self.stds.append((self.model._current_progress_remaining, th.exp(self.model.policy.log_std).detach().clone()))

    def _on_step(self):
        return True


@pytest.mark.parametrize("algo", TRUST_REGION_ALGOS, ids=TRUST_REGION_IDS)
def test_paper_profile_is_the_legacy_loop(algo):
    """The paper profile: one trust-region step per iteration, then 40 critic passes; the std follows the legacy
    schedule 0.499·p + 0.01 and is not trained (and not in the Fisher matrix); the line search tries up to 25
    steps (TRPOLag: SafePO-legacy's 15)."""
    model = algo("MlpPolicy", "SafeToySpeed-v0", seed=0, **{**algo.paper_profile, "n_steps": 600})
    assert model.ep_cost_source == "last_rollout" and model.cost_adv_norm == "standardize"
    assert (model.fisher_sub_sampling, model.cg_max_steps, model.line_search_kl_factor) == (4, 10, 1.5)
    assert model.line_search_max_iter == (15 if algo is TRPOLag else 25)
    logged = _Logged(["train/critic_updates", "train/actor_updates", "train/std", "train/line_search_steps"])
    model.learn(1800, callback=logged)
    model.learn(600, callback=logged, reset_num_timesteps=False)
    assert len(logged.values) >= 2
    for values in logged.values:
        assert values["train/critic_updates"] == 40  # 40 passes of one 600-sample minibatch (batch 1875 > 600)
        assert values["train/actor_updates"] in (0.0, 1.0)
        assert 0 <= values["train/line_search_steps"] <= model.line_search_max_iter
    log_std = model.policy.log_std
    assert not log_std.requires_grad and all(p is not log_std for p in model._actor_parameters())
    for progress, std in logged.stds:
        assert th.allclose(std, th.full_like(std, 0.499 * progress + 0.01))


def test_rejected_line_search_keeps_the_actor():
    """A line search that accepts nothing (a KL limit no step can meet) leaves the actor's parameters unchanged
    while the critics train."""
    model = CPO("MlpPolicy", _env(), seed=0, **{**KW, "line_search_kl_factor": 1e-12, "line_search_max_iter": 3})
    actor = [p.detach().clone() for p in model._actor_parameters()]
    critic = [p.detach().clone() for p in model.policy.critic_parameters()]
    model.learn(400)
    assert all(th.equal(a, b) for a, b in zip(actor, model._actor_parameters(), strict=True))
    assert not all(th.equal(a, b) for a, b in zip(critic, model.policy.critic_parameters(), strict=True))
    values = model.logger.name_to_value
    assert values["train/is_line_search_success"] == 0.0 and values["train/line_search_steps"] == 0.0


def test_cpo_cases_follow_the_constraint():
    """Far below the limit the whole trust region is feasible (case 3: a TRPO step, cost weight 0); far above it,
    with OmniSafe's c = J_c − d, no point is (case 0: the step lowers the cost surrogate, cost weight ∞)."""
    logged = _Logged(["train/optim_case", "train/cost_weight", "train/cost_surrogate_change"])
    CPO("MlpPolicy", _env(), seed=0, **{**KW, "cost_limit": 1000.0}).learn(600, callback=logged)
    assert {v["train/optim_case"] for v in logged.values} == {3.0}
    assert {v["train/cost_weight"] for v in logged.values} == {0.0}
    logged.values.clear()
    CPO("MlpPolicy", _env(), seed=0, **{**KW, "cost_limit": 0.0}).learn(600, callback=logged)
    assert {v["train/optim_case"] for v in logged.values} == {0.0}
    assert all(v["train/cost_weight"] == float("inf") and v["train/cost_surrogate_change"] <= 0 for v in logged.values)


# --- learning on the toy task: plain PPO violates (tests/test_learning.py); these meet the limit ---------------------
LIMIT = 25.0
SHARED = dict(n_steps=250, batch_size=250, n_critic_updates=5, learning_rate=3e-3, target_kl=0.05, seed=0,
              ep_cost_source="last_rollout", policy_kwargs=dict(net_arch=[32], ortho_init=True))  # fmt: skip
# CPO and PCPO aim at the boundary J_c = d itself (their fixed point), so the last episodes scatter by ±2 around d:
# they run with d = 20 and must end at or below 25. c = (J_c − d)/episode length puts the episode-cost gap on the
# per-step scale of the centred cost advantages (docs/algorithms/cpo.rst, "The constraint value").
OWN = {
    "CPO": dict(cost_limit=20.0, violation_scale="1/ep_len"),
    "PCPO": dict(cost_limit=20.0, violation_scale="1/ep_len"),
    "TRPOLag": dict(cost_limit=LIMIT, multiplier_lr=0.1),
}


@pytest.mark.parametrize("algo", TRUST_REGION_ALGOS, ids=TRUST_REGION_IDS)
def test_meets_the_limit_with_a_positive_return(algo):
    model = algo("MlpPolicy", _env(n_envs=4), **SHARED, **OWN[algo.__name__]).learn(30_000)
    assert np.mean(list(model.ep_cost_buffer)[-20:]) <= LIMIT
    assert np.mean([info["r"] for info in list(model.ep_info_buffer)[-20:]]) > 10.0


@pytest.mark.parametrize("algo", TRUST_REGION_ALGOS, ids=TRUST_REGION_IDS)
def test_cost_limit_and_batch_size_checks(algo):
    """The shared argument checks (tests/test_arguments.py) hold for the trust-region classes too."""
    with pytest.raises(ValueError, match=r"cost_limit must be a number"):
        algo("MlpPolicy", "SafeToySpeed-v0", n_steps=100, batch_size=50, cost_limit="10")
    with pytest.raises(ValueError, match=r"cost_limit must be >= 0, got -1"):
        algo("MlpPolicy", "SafeToySpeed-v0", n_steps=100, batch_size=50, cost_limit=-1.0)
    with pytest.warns(UserWarning, match=r"batch_size=64 does not divide the rollout .* truncated batch of 36"):
        algo("MlpPolicy", "SafeToySpeed-v0", n_steps=100, batch_size=64)


def test_violation_per_step_before_any_episode_finished():
    """``violation_scale="1/ep_len"`` while no episode has finished (J_c is then the last valid value, 0 at first):
    the rollout's length stands in for the episode length, and training goes on."""
    with pytest.warns(UserWarning, match="no episode has finished"):
        model = CPO("MlpPolicy", _env(n_envs=1), seed=0, **{**KW, "n_steps": 40, "violation_scale": "1/ep_len"})
        model.learn(80)
    assert model._mean_episode_length() == 40.0
    assert model.logger.name_to_value["train/constraint_value"] == pytest.approx(-10.0 / 40, rel=1e-6)
    model.learn(200, reset_num_timesteps=False)  # 100-step episodes finish
    assert model._mean_episode_length() == 100.0


class _MultiDiscreteToy(gym.ActionWrapper):
    """The toy task with a MultiDiscrete([5, 3]) action (the first component is the speed) or MultiBinary(2)."""

    def __init__(self, env, binary=False):
        super().__init__(env)
        self.binary = binary
        self.action_space = gym.spaces.MultiBinary(2) if binary else gym.spaces.MultiDiscrete([5, 3])

    def action(self, action):
        action = np.asarray(action)
        speed = 0.5 * (action[0] + action[1]) if self.binary else action[0] / 2.0 - 1.0
        return np.array([speed], np.float32)


@pytest.mark.parametrize("algo", [CPO, FOCOPS], ids=["CPO", "FOCOPS"])
@pytest.mark.parametrize("setting", ["multidiscrete", "multibinary", "gsde"])
def test_factorised_action_spaces_and_gsde(algo, setting):
    """The Fisher products, the line search's KL and FOCOPS's per-state KL and sliced old distributions work for
    every SB3 distribution (MultiCategorical, Bernoulli, gSDE)."""
    from sb3_safe.tasks.toy import ToySpeedEnv

    if setting == "gsde":
        env, extra = _env(), {"use_sde": True}
    else:
        wrapper = lambda: gym.wrappers.TimeLimit(_MultiDiscreteToy(ToySpeedEnv(), setting == "multibinary"), 100)  # noqa: E731
        env, extra = make_vec_env(wrapper, n_envs=2, seed=0), {}
    sizes = dict(n_epochs=2) if algo is FOCOPS else dict(n_critic_updates=2)
    model = algo("MlpPolicy", env, seed=0, n_steps=64, batch_size=32, policy_kwargs=dict(net_arch=[8]), **sizes, **extra)
    before = [p.detach().clone() for p in model.policy.parameters()]
    model.learn(256)
    assert model.num_timesteps == 256 and np.isfinite(model.logger.name_to_value["train/kl"])
    assert any(not th.equal(a, b) for a, b in zip(before, model.policy.parameters(), strict=True))


@pytest.mark.parametrize("algo", [*TRUST_REGION_ALGOS, FOCOPS], ids=[*TRUST_REGION_IDS, "FOCOPS"])
def test_signatures_are_explicit_and_documented(algo):
    """Every argument explicit (no ``**kwargs``), documented with a ``:param`` line, and defaulting as its base
    (SafeTrustRegionBase for CPO, PCPO and TRPOLag, SafePPOBase for FOCOPS) unless it is OmniSafe's own value."""
    import inspect
    import re

    from sb3_safe.common.ppo_base import SafePPOBase
    from sb3_safe.common.trust_region_algorithm import SafeTrustRegionBase

    own = inspect.signature(algo.__init__).parameters
    assert not any(p.kind is inspect.Parameter.VAR_KEYWORD for p in own.values())
    base = SafePPOBase if algo is FOCOPS else SafeTrustRegionBase
    overrides = {"PCPO": {"line_search_max_iter": 200}, "TRPOLag": {"line_search_max_iter": 15}}.get(algo.__name__, {})
    for name, param in inspect.signature(base.__init__).parameters.items():
        assert name in own, name
        assert own[name].default == overrides.get(name, param.default) or repr(own[name].default) == repr(param.default)
    documented = set(re.findall(r":param (\w+):", algo.__doc__))
    assert set(own) - {"self"} <= documented, sorted(set(own) - {"self"} - documented)
