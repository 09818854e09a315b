"""The limit schedules as pure state machines."""

import math

import pytest

from sb3_safe.marathon.limit_schedules import (
    DYNAMIC_TRPO_STATES,
    LimitSchedule,
    StaticSchedule,
    paper_code_threshold,
    two_thirds_min_count,
)


def test_reference_table_and_thresholds():
    schedule = LimitSchedule()
    assert schedule.states == [(160, 125), (80, 250), (40, 500), (20, 1000), (10, 2000), (5, 4000)]
    assert list(DYNAMIC_TRPO_STATES) == schedule.states
    assert all(n * limit == 20000 for n, limit in schedule.states)
    assert schedule.constant_budget()
    # K = round(2N/3) reproduces the reference constants; min counts are K + 1 (paper's Table 2 schedule)
    assert [paper_code_threshold(n) for n, _ in schedule.states[:-1]] == [107, 53, 27, 13, 7]
    mins = []
    for index in range(5):
        schedule.index = index
        mins.append(schedule.min_count())
    assert mins == [108, 54, 28, 14, 8]
    # paper-text reading "at least 2/3": ceil(2N/3)
    assert [two_thirds_min_count(n) for n, _ in schedule.states[:-1]] == [107, 54, 27, 14, 7]
    text = LimitSchedule(threshold="two_thirds")
    text_mins = []
    for index in range(5):
        text.index = index
        text_mins.append(text.min_count())
    assert text_mins == [107, 54, 27, 14, 7]


def test_paper_code_vs_two_thirds_at_107_of_160():
    flags = [True] * 107 + [False] * 53
    code, text = LimitSchedule(threshold="paper_code"), LimitSchedule(threshold="two_thirds")
    assert code.decide(flags) is False and code.index == 0
    assert text.decide(flags) is True and text.index == 1
    # 108 of 160 advances under both
    assert LimitSchedule().decide([True] * 108 + [False] * 52) is True


def test_at_most_one_advance_monotone_and_absorbing():
    schedule = LimitSchedule()
    indices = [schedule.index]
    for _ in range(10):
        schedule.decide([True] * schedule.n_episodes)  # everything reached: advance by exactly one
        indices.append(schedule.index)
    assert indices == [0, 1, 2, 3, 4, 5, 5, 5, 5, 5, 5]
    assert schedule.is_final and schedule.state == (5, 4000)
    # a failing batch never moves it back
    assert schedule.decide([False] * 5) is False and schedule.index == 5


def test_decide_needs_exactly_n_flags():
    schedule = LimitSchedule([(4, 10), (2, 20)])
    with pytest.raises(ValueError, match="exactly N=4"):
        schedule.decide([True] * 5)
    with pytest.raises(ValueError, match="exactly N=4"):
        schedule.decide([True] * 3)
    assert schedule.decide_fraction([True] * 7 + [False]) is True  # any length for rollout_fraction


@pytest.mark.parametrize(
    "states",
    [[], [(0, 10)], [(3, -1)], [(2.5, 10)], [(1, 2, 3)], [(True, 10)]],
)
def test_bad_states_are_rejected(states):
    with pytest.raises(ValueError):
        LimitSchedule(states)


def test_bad_threshold_is_rejected():
    with pytest.raises(ValueError, match="threshold"):
        LimitSchedule(threshold="half")


def test_callable_threshold():
    schedule = LimitSchedule([(4, 10), (2, 20)], threshold=lambda count, n: count == n)
    assert schedule.min_count() == 4
    assert schedule.decide([True, True, True, False]) is False
    assert schedule.decide([True] * 4) is True


def test_state_dict_round_trip():
    schedule = LimitSchedule(threshold="two_thirds")
    schedule.decide([True] * 160)
    schedule.decide([False] * 80)
    restored = LimitSchedule(threshold="two_thirds")
    restored.load_state_dict(schedule.state_dict())
    assert restored.state == (80, 250) and restored.n_decisions == 2
    with pytest.raises(ValueError, match="states differ"):
        LimitSchedule([(2, 5), (1, 10)]).load_state_dict(schedule.state_dict())


def test_static_schedule_switches_once():
    schedule = StaticSchedule()
    assert schedule.state == (20, 1000) and not schedule.switched
    assert schedule.switch() is True and schedule.state == (10, 2000)
    assert schedule.switch() is False and schedule.state == (10, 2000)
    assert math.prod(schedule.states[0]) == math.prod(schedule.states[1]) == 20000
