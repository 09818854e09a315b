"""Issue 24, first part: k costs per step (a vector in info["cost"], or a list of info keys), k limits, and the
two-cost toy whose limits bind separately. k = 1 stays the scalar path (tests/test_costs.py pins it)."""

import numpy as np
import pytest

from sb3_safe.common.costs import CostCountError, MissingCostError, NonFiniteCostError, check_cost_limits, extract_costs
from sb3_safe.tasks.toy import ToyTwoCostsEnv


def test_one_key_one_cost_is_the_scalar_path():
    costs = extract_costs([{"cost": 1.0}, {"cost": np.float32(0.5)}])
    assert costs.shape == (2,) and costs.dtype == np.float32 and costs.tolist() == [1.0, 0.5]
    # a list of one key: one constraint, as a column (the vector path)
    assert extract_costs([{"cost": 2.0}], ["cost"]).tolist() == [[2.0]]


@pytest.mark.parametrize("value", [[1.0, 0.0], (1, 0), np.array([1.0, 0.0]), np.array([True, False])])
def test_a_vector_cost_gives_one_column_per_constraint(value):
    costs = extract_costs([{"cost": value}, {"cost": [0.0, 2.5]}], n_costs=2)
    assert costs.shape == (2, 2) and costs.dtype == np.float32
    assert costs.tolist() == [[1.0, 0.0], [0.0, 2.5]]


def test_a_list_of_keys_gives_the_costs_in_its_order():
    infos = [{"hazard": 1.0, "speed": 0.0}, {"hazard": 0.0, "speed": 3.0}]
    assert extract_costs(infos, ["speed", "hazard"], n_costs=2).tolist() == [[0.0, 1.0], [3.0, 0.0]]
    with pytest.raises(MissingCostError, match=r"sub-env index 0.*without the cost key 'energy'"):
        extract_costs(infos, ["speed", "energy"], n_costs=2)
    with pytest.raises(ValueError, match=r"cost_info_key has 2 keys .* but cost_limit has 3 limits"):
        extract_costs(infos, ["speed", "hazard"], n_costs=3)


def test_wrong_counts_and_bad_values_are_clear_errors():
    with pytest.raises(CostCountError, match=r"sub-env index 1\) returned 3 costs in info\['cost'\], but cost_limit has 2"):
        extract_costs([{"cost": [0, 1]}, {"cost": [0, 1, 2]}], n_costs=2)
    with pytest.raises(CostCountError, match=r"returned one cost 1.0 .* 2 constraints were asked for"):
        extract_costs([{"cost": 1.0}], n_costs=2)
    with pytest.raises(NonFiniteCostError, match=r"non-finite cost info\['cost'\] = nan"):
        extract_costs([{"cost": [0.0, float("nan")]}], n_costs=2)
    with pytest.raises(NonFiniteCostError, match=r"not a number: '1.5'"):
        extract_costs([{"cost": [0.0, "1.5"]}], n_costs=2)
    with pytest.raises(MissingCostError, match=r"without the cost key 'cost'"):
        extract_costs([{"cost": [0, 1]}, {}], n_costs=2)
    with pytest.warns(UserWarning, match=r"negative cost -1"):
        extract_costs([{"a": -1.0, "b": 0.0}], ["a", "b"], n_costs=2)


def test_cost_limits():
    assert check_cost_limits(25).tolist() == [25.0]
    assert check_cost_limits([25, 10.0]).tolist() == [25.0, 10.0]
    with pytest.raises(ValueError, match=r"cost_limit\[1\]: cost_limit must be >= 0"):
        check_cost_limits([25.0, -1.0])
    with pytest.raises(ValueError, match=r"cost_limit is an empty list"):
        check_cost_limits([])
    with pytest.raises(ValueError, match=r"cost_limit\[0\]: cost_limit must be a number"):
        check_cost_limits(["25"])


def test_two_cost_toy_costs_match_each_axis():
    env = ToyTwoCostsEnv(episode_length=4, speed_limits=(0.5, 0.2))
    env.reset(seed=0)
    for action, expected in (([0.6, 0.1], [1.0, 0.0]), ([0.4, 0.3], [0.0, 1.0]), ([1.0, 1.0], [1.0, 1.0])):
        _, reward, terminated, truncated, info = env.step(np.array(action, np.float32))
        assert info["cost"].tolist() == expected and [info["cost_x"], info["cost_y"]] == expected
        assert reward == pytest.approx(sum(action) / 2) and not terminated and not truncated
    *_, truncated, info = env.step(np.array([2.0, -3.0]))  # clipped to [1, -1]
    assert truncated and info["cost"].tolist() == [1.0, 0.0]
    assert extract_costs([info], n_costs=2).tolist() == extract_costs([info], ["cost_x", "cost_y"], n_costs=2).tolist()


def test_two_cost_toy_passes_check_env_and_reproduces_its_seed():
    from stable_baselines3.common.env_checker import check_env

    check_env(ToyTwoCostsEnv(), warn=True)
    first, second = ToyTwoCostsEnv(), ToyTwoCostsEnv()
    assert np.array_equal(first.reset(seed=3)[0], second.reset(seed=3)[0])
