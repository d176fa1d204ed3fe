"""Which bound a check is judged by (``validate.results.tolerances.Tolerance.bound``), worked
out by hand: the general bound for a user's model, margin × measured (rounded up to two digits)
for the shipped ones, a scenario's own measured error where it has one, and never more than the
general bound. A wrong choice here would pass a model the README says is held tighter."""

from __future__ import annotations

import pytest

from validate.results.tolerances import TOLERANCES, Tolerance, round_up

#: A row whose largest measured error is the "largest" case's; the "tight" case has its own.
TOL = Tolerance(
    1e-6,
    "a test row",
    "round-off",
    2.013e-9,
    margin=100.0,
    per_case={"tight": 3e-12, "largest": 2.013e-9},
)
#: A row whose margin × measured (5e-10) exceeds its general bound.
CAPPED = Tolerance(1e-10, "a test row", "round-off", 5e-12, per_case={"a": 5e-12})


def test_round_up_keeps_two_digits_upwards():
    assert round_up(2.013e-7) == 2.1e-7
    assert round_up(1.14) == 1.2
    assert round_up(1e-7) == 1e-7
    assert round_up(0.0) == 0.0


def test_the_bound_by_hand():
    # a user's model: the general bound
    assert TOL.bound(False) == 1e-6
    assert TOL.bound(False, "tight") == 1e-6
    # the shipped models: 100 × 2.013e-9 = 2.013e-7, rounded up to 2.1e-7
    assert TOL.shipped == 2.1e-7
    assert TOL.bound(True) == 2.1e-7
    assert TOL.bound(True, "a case without its own") == 2.1e-7
    assert TOL.bound(True, "largest") == 2.1e-7
    # a case with its own measured error: 100 × 3e-12 = 3e-10, not the row's 2.1e-7
    assert TOL.bound(True, "tight") == 3e-10
    # never above the general bound (100 × 5e-12 = 5e-10 > 1e-10)
    assert CAPPED.shipped == CAPPED.bound(True) == CAPPED.bound(True, "a") == 1e-10


@pytest.mark.parametrize("key", sorted(TOLERANCES))
def test_every_shipped_bound_is_at_most_the_general_one(key):
    """Each row of the table: shipped bounds (and each case's) between its measured error and
    its general bound."""
    t = TOLERANCES[key]
    assert t.measured <= t.bound(True) <= t.bound(False) == t.value
    for case, measured in t.per_case.items():
        assert measured <= t.bound(True, case) <= t.value, case
