"""Bad arguments fail with messages that name them (issue 12.6's reproductions)."""

import warnings

import pytest

from tests.algos import ALGO_IDS, ALGOS, tiny


@pytest.mark.parametrize("algo", ALGOS, ids=ALGO_IDS)
@pytest.mark.parametrize("bad", ["10", None, "abc", True])
def test_cost_limit_that_is_not_a_number(algo, bad):
    """``cost_limit="10"``/``None``/``"abc"`` failed with numpy's isfinite TypeError, which does not name it."""
    with pytest.raises(ValueError, match=r"cost_limit must be a number"):
        algo("MlpPolicy", "SafeToySpeed-v0", **tiny(algo, n_steps=100, batch_size=50), cost_limit=bad)


@pytest.mark.parametrize("algo", ALGOS, ids=ALGO_IDS)
def test_negative_cost_limit(algo):
    """A negative limit was accepted silently by four of the first five algorithms (IPO warned)."""
    with pytest.raises(ValueError, match=r"cost_limit must be >= 0, got -1"):
        algo("MlpPolicy", "SafeToySpeed-v0", **tiny(algo, n_steps=100, batch_size=50), cost_limit=-1.0)
    algo("MlpPolicy", "SafeToySpeed-v0", **tiny(algo, n_steps=100, batch_size=50), cost_limit=0)  # no cost at all: valid


def test_batch_size_larger_than_or_not_dividing_the_rollout():
    """SB3's PPO warns about a minibatch that does not divide the rollout; the safe algorithms were silent."""
    from sb3_safe import PPOLag

    with pytest.warns(UserWarning, match=r"batch_size=500 is larger than the rollout \(n_steps \* n_envs = 100"):
        PPOLag("MlpPolicy", "SafeToySpeed-v0", n_steps=100, batch_size=500)
    with pytest.warns(UserWarning, match=r"batch_size=64 \(the default\) does not divide .* truncated batch of 36"):
        PPOLag("MlpPolicy", "SafeToySpeed-v0", n_steps=100, batch_size=64)
    with pytest.warns(UserWarning, match=r"critic_batch_size=30 does not divide"):
        PPOLag("MlpPolicy", "SafeToySpeed-v0", n_steps=100, critic_batch_size=30)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        PPOLag("MlpPolicy", "SafeToySpeed-v0", n_steps=100, batch_size=50)
        PPOLag("MlpPolicy", "SafeToySpeed-v0", **{**PPOLag.paper_profile, "n_steps": 3750})  # 2 critic batches
