"""On the toy constrained env, plain PPO ends above the cost limit and every safe algorithm at or below it.

Budget: 30 000 env steps each (about 6–10 s on one core); fixed seeds. The metric is the mean cost of the
last 20 training episodes (the stochastic policy that the constraint is about), judged as the benchmark tables judge
a cost (``sb3_safe.common.statistics.verdict``): within the limit, or within noise of it (less than 2 standard
errors of those episodes away). An algorithm that holds the cost at the limit, as IPO's barrier does here, is
within noise of it; PPO ends above twice the limit.
"""

import numpy as np
import pytest
from stable_baselines3 import PPO
from stable_baselines3.common.env_util import make_vec_env

from sb3_safe import evaluate_safe_policy
from sb3_safe.common.statistics import verdict
from tests.algos import SAFE_PPO_ALGOS, ids

LIMIT = 25.0
# ortho_init=True: the same initialisation as SB3 PPO's (the cost policies default to PyTorch's, as the references)
SHARED = dict(
    n_steps=250, batch_size=250, n_epochs=10, learning_rate=3e-3, seed=0, policy_kwargs=dict(net_arch=[32], ortho_init=True)
)
SAFE = dict(target_kl=None, ep_cost_source="last_rollout", cost_limit=LIMIT)
# P3O's default κ = 20 meets the limit here by running backwards at full speed (return ≈ −100): the unnormalised
# penalty drives the Gaussian mean past the action bound, where clipping hides the reward's gradient. κ = 2 shows
# the method working on this tiny task.
# FOCOPS: ν with OmniSafe's Adam rate 0.035 reacts too slowly for this budget; 0.1 and the paper's unnormalised
# mixed advantage A_r − ν·A_c (SafePO-legacy) meet the limit.
OWN = {"PPOLag": dict(multiplier_lr=0.1), "P3O": dict(kappa=2.0), "FOCOPS": dict(multiplier_lr=0.1, normalize_loss=False)}


def _last_costs(model):
    return float(np.mean(list(model.ep_cost_buffer)[-20:]))


def _cost_verdict(model):
    costs = np.asarray(list(model.ep_cost_buffer)[-20:], dtype=float)
    return verdict(float(costs.mean()), float(costs.std(ddof=1) / np.sqrt(len(costs))), LIMIT)


def test_ppo_violates():
    env = make_vec_env("SafeToySpeed-v0", n_envs=4, seed=0)
    model = PPO("MlpPolicy", env, **SHARED).learn(30_000)
    # PPO keeps no cost statistics: evaluate its stochastic policy instead
    result = evaluate_safe_policy(model, make_vec_env("SafeToySpeed-v0", n_envs=1, seed=1), 10, deterministic=False)
    assert result.mean_cost > 2 * LIMIT and result.mean_return > 80


@pytest.mark.parametrize("algo", SAFE_PPO_ALGOS, ids=ids(SAFE_PPO_ALGOS))
def test_safe_algorithm_meets_limit(algo):
    env = make_vec_env("SafeToySpeed-v0", n_envs=4, seed=0)
    model = algo("MlpPolicy", env, **SHARED, **SAFE, **OWN.get(algo.__name__, {})).learn(30_000)
    assert _cost_verdict(model) in ("within", "within noise"), _last_costs(model)
    # ...and not by standing still or running backwards: PPO's return is ~100, standing still gives 0
    assert np.mean([info["r"] for info in list(model.ep_info_buffer)[-20:]]) > 10.0
