"""The checks that test cells call: they convert before comparing and explain failures."""
import numpy as np
import pytest

from rlcourse.checks import (CheckFailed, StepBudget, as_array, check_between, check_close, check_equal,
                             check_fraction, check_in, check_policy_on, check_share)


class LiesAboutEquality:
    """An object that claims to equal anything."""

    def __eq__(self, other):
        return True

    def __array__(self, dtype=None, copy=None):
        return np.array([99.0])


def test_a_returned_object_does_not_decide_its_own_equality():
    with pytest.raises(CheckFailed, match="expected"):
        check_close(LiesAboutEquality(), [1.0], "f()")


def test_failure_says_what_was_tried_expected_and_got():
    with pytest.raises(CheckFailed) as failure:
        check_close([1.0, 2.5], [1.0, 2.0], "f([1, 2])")
    message = str(failure.value)
    assert "f([1, 2])" in message and "2.5" in message and "2." in message


def test_shape_and_type_problems_are_explained():
    with pytest.raises(CheckFailed, match="shape"):
        check_close([1.0, 2.0, 3.0], [1.0, 2.0], "f()")
    with pytest.raises(CheckFailed, match="numbers"):
        check_close("abc", [1.0], "f()")
    with pytest.raises(CheckFailed, match="whole numbers"):
        check_equal([1.5], [1], "g()")
    with pytest.raises(CheckFailed, match="overflow"):
        check_close([np.nan], [1.0], "h()")


def test_passing_checks_are_silent():
    check_close(np.float32(0.1), 0.1, "x", atol=1e-7)
    check_equal(np.int8(3), 3, "y")
    check_in(2, [1, 2], "z")
    check_between(0.5, 0.0, 1.0, "w")
    assert as_array([1, 2], "v", dtype=int).dtype == np.int64


def test_fraction_tolerance_is_binomial():
    check_fraction(5000 + 150, 10000, 0.5, "coin")        # 3 standard deviations: accepted
    with pytest.raises(CheckFailed, match="fraction"):
        check_fraction(5000 + 300, 10000, 0.5, "coin")    # 6 standard deviations: refused


def test_step_budget_stops_a_runaway_loop():
    class Endless:
        def reset(self, *, seed=None, options=None):
            return 0, {}

        def step(self, action):
            return 0, 0.0, False, False, {}
    env = StepBudget(Endless(), limit=3, message="looped")
    env.reset(seed=1)
    for _ in range(3):
        env.step(0)
    with pytest.raises(CheckFailed, match="looped"):
        env.step(0)
    assert env.reset_seeds == [1]


def test_check_share_counts_outside_and_fails_on_no_picks():
    check_share([1, 0, 1, 1], 1, 0.75, "share")
    with pytest.raises(CheckFailed, match="expected a fraction of 0.2500"):
        check_share([1] * 400, 0, 0.25, "share")
    with pytest.raises(CheckFailed, match="no picks came back"):
        check_share([], 0, 0.5, "share")


def test_check_policy_on_allows_any_split_among_allowed_actions():
    allowed = np.array([[True, True, False], [False, False, True]])
    check_policy_on([[0.3, 0.7, 0.0], [0.0, 0.0, 1.0]], allowed, "pi")
    check_policy_on([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]], allowed, "pi", deterministic=True)
    with pytest.raises(CheckFailed, match="sum to 1"):
        check_policy_on([[1.0, 1.0, 0.0], [0.0, 0.0, 1.0]], allowed, "pi")  # every tie taken
    with pytest.raises(CheckFailed, match=r"not allowed \(not greedy\) in states \[1\]"):
        check_policy_on([[0.5, 0.5, 0.0], [0.5, 0.0, 0.5]], allowed, "pi")
    with pytest.raises(CheckFailed, match=r"splits it in states \[0\]"):
        check_policy_on([[0.5, 0.5, 0.0], [0.0, 0.0, 1.0]], allowed, "pi", deterministic=True)
    with pytest.raises(CheckFailed, match="shape"):
        check_policy_on([[1.0, 0.0, 0.0]], allowed, "pi")
