"""Bad input gets an error that says what is wrong and what to do."""

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.env_util import make_vec_env

from sb3_safe import P2BPO, PPOLag
from sb3_safe.common.costs import CostCountError, MissingCostError, NonFiniteCostError, extract_costs
from sb3_safe.wrappers import CostWrapper


def test_missing_cost_error_names_env_and_fix():
    model = PPOLag("MlpPolicy", "Pendulum-v1", n_steps=8, batch_size=8)
    with pytest.raises(MissingCostError) as info:
        model.learn(8)
    message = str(info.value)
    assert "Pendulum-v1" in message and "'cost'" in message
    assert "CostWrapper" in message and "cost_info_key" in message


def test_custom_cost_info_key():
    env = make_vec_env(lambda: CostWrapper(gym.make("Pendulum-v1"), lambda o, a, n, i: 1.0, cost_key="my_cost"), n_envs=1)
    model = PPOLag("MlpPolicy", env, n_steps=200, batch_size=100, n_epochs=1, cost_info_key="my_cost")
    model.learn(400)
    assert list(model.ep_cost_buffer) == [200.0, 200.0]


@pytest.mark.parametrize(
    "bad, match",
    [
        (float("nan"), "non-finite cost"),
        (float("inf"), "non-finite cost"),
        # issue 12.6: a string cost was converted silently, and 1e39 became inf in the float32 cast
        ("1.5", r"not a number: '1.5' \(str\).*float\(\.\.\.\)"),
        (None, r"not a number: None"),
        (1e39, r"1e\+39 that overflows float32"),
    ],
)
def test_bad_cost_raises(bad, match):
    class Bad(gym.Wrapper):
        def step(self, action):
            obs, r, te, tr, info = self.env.step(action)
            return obs, r, te, tr, {**info, "cost": bad}

    env = make_vec_env(lambda: Bad(gym.make("SafeToySpeed-v0")), n_envs=1)
    with pytest.raises(NonFiniteCostError, match=match):
        P2BPO("MlpPolicy", env, n_steps=8, batch_size=8).learn(8)


def test_extract_costs_messages():
    assert extract_costs([{"cost": 1}, {"cost": 0.5}]).tolist() == [1.0, 0.5]
    with pytest.raises(MissingCostError, match="sub-env index 1"):
        extract_costs([{"cost": 1}, {"c": 2}])
    with pytest.raises(NonFiniteCostError, match="not a number"):
        extract_costs([{"cost": "high"}])
    with pytest.warns(UserWarning, match="negative cost"):
        extract_costs([{"cost": -1.0}])
    # NumPy scalars, one-element arrays and bools are numbers
    assert extract_costs([{"cost": np.float32(2)}, {"cost": np.array([3.0])}, {"cost": True}]).tolist() == [2.0, 3.0, 1.0]
    # a vector of costs with one constraint: the error says how to ask for several (docs/algorithms/constraints.rst)
    with pytest.raises(CostCountError, match=r"returned 2 costs .* give cost_limit a list of 2 limits"):
        extract_costs([{"cost": np.array([1.0, 2.0])}])


def test_cost_wrapper_rejects_bad_cost_fn():
    env = CostWrapper(gym.make("SafeToySpeed-v0"), lambda o, a, n, i: float("nan"))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="non-finite"):
        env.step(np.zeros(1, np.float32))
    with pytest.raises(TypeError, match="callable"):
        CostWrapper(gym.make("SafeToySpeed-v0"), 3.0)


def test_cost_wrapper_checks_the_arity_when_built():
    """Issue 22.12: a cost function of the wrong arity fails when the wrapper is built, saying what it must take."""
    with pytest.raises(TypeError, match=r"cost_fn\(obs, info\) cannot be called as cost_fn\(obs, action, next_obs, info\)"):
        CostWrapper(gym.make("SafeToySpeed-v0"), lambda obs, info: 0.0)
    CostWrapper(gym.make("SafeToySpeed-v0"), lambda *args: 0.0)  # anything that takes four arguments
    CostWrapper(gym.make("SafeToySpeed-v0"), lambda obs, action, next_obs, info, scale=2.0: 0.0)


@pytest.mark.parametrize("value", [np.array([1.0]), np.array([[1.0]]), np.float32(1.0), True, 1])
def test_cost_wrapper_accepts_what_the_algorithms_accept(value):
    """Issue 22.12: a cost of shape (1,) (or any one-number array), a NumPy scalar, a bool or an int is a cost, as
    in ``info["cost"]``; an array of several numbers or a string is refused, naming what it got."""
    env = CostWrapper(gym.make("SafeToySpeed-v0"), lambda o, a, n, i: value)
    env.reset(seed=0)
    info = env.step(np.zeros(1, np.float32))[-1]
    assert info["cost"] == 1.0 and isinstance(info["cost"], float)
    for bad, match in ((np.array([1.0, 2.0]), r"shape \(2,\)"), ("1.0", "str")):
        env = CostWrapper(gym.make("SafeToySpeed-v0"), lambda o, a, n, i, bad=bad: bad)
        env.reset(seed=0)
        with pytest.raises(TypeError, match=match):
            env.step(np.zeros(1, np.float32))


def test_unknown_net_arch_key():
    with pytest.raises(ValueError, match=r"'vcf'.*'pi' \(actor\), 'vf' \(reward critic\) and 'vc' \(cost critic\)"):
        PPOLag("MlpPolicy", "SafeToySpeed-v0", policy_kwargs=dict(net_arch=dict(pi=[8], vf=[8], vcf=[8])))
    with pytest.raises(ValueError, match="positive layer sizes"):
        PPOLag("MlpPolicy", "SafeToySpeed-v0", policy_kwargs=dict(net_arch=dict(pi=[8], vc="64")))


def test_bad_hyperparameters():
    with pytest.raises(ValueError, match="ep_cost_source"):
        PPOLag("MlpPolicy", "SafeToySpeed-v0", ep_cost_source="median")
    with pytest.raises(ValueError, match="cost_adv_norm"):
        PPOLag("MlpPolicy", "SafeToySpeed-v0", cost_adv_norm="scale")
    with pytest.raises(ValueError, match="cost_limit"):
        PPOLag("MlpPolicy", "SafeToySpeed-v0", cost_limit=float("nan"))
    with pytest.raises(ValueError, match="multiplier optimizer"):
        PPOLag("MlpPolicy", "SafeToySpeed-v0", multiplier_optimizer="RMSprop")
    with pytest.raises(TypeError, match="does not store costs"):
        from stable_baselines3.common.buffers import RolloutBuffer

        PPOLag("MlpPolicy", "SafeToySpeed-v0", rollout_buffer_class=RolloutBuffer)
    with pytest.raises(TypeError, match="cost value head"):
        from stable_baselines3.common.policies import ActorCriticPolicy

        PPOLag(ActorCriticPolicy, "SafeToySpeed-v0")


def test_check_cost_env():
    from sb3_safe.common.env_checker import check_cost_env

    check_cost_env(gym.make("SafeToySpeed-v0"))
    with pytest.raises(MissingCostError, match="CostWrapper"):
        check_cost_env(gym.make("Pendulum-v1"))
