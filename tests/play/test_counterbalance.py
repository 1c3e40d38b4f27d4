"""Condition orders: every condition in every position equally often; Williams carry-over balance."""

import itertools
from collections import Counter

import pytest

from ioda.core.errors import IODAError
from ioda.play.study import latin_square, order_for, orders


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 6])
def test_latin_square_is_balanced_for_position_and_carry_over(n):
    rows = latin_square(n)
    assert len(rows) == (2 * n if n % 2 else n)
    for row in rows:
        assert sorted(row) == list(range(n))
    for position in range(n):
        counts = Counter(row[position] for row in rows)
        assert set(counts.values()) == {len(rows) // n}
    follows = Counter(pair for row in rows for pair in itertools.pairwise(row))
    if n > 1:
        assert set(follows) == {(a, b) for a in range(n) for b in range(n) if a != b}
        assert len(set(follows.values())) == 1


def test_permutation_gives_every_order_and_participants_cycle_through_them():
    conditions = ["rl", "stop", "ioda"]
    every = orders(conditions, "permutation")
    assert len(every) == 6 and len({tuple(o) for o in every}) == 6
    got = [tuple(order_for(conditions, "permutation", p)) for p in range(18)]
    assert Counter(got) == {tuple(o): 3 for o in every}  # the paper's 18 = 3 x 6 orders


def test_two_conditions_alternate_in_a_latin_square():
    assert order_for(["rl", "ioda"], "latin_square", 0) == ["rl", "ioda"]
    assert order_for(["rl", "ioda"], "latin_square", 1) == ["ioda", "rl"]
    assert order_for(["rl", "ioda"], "latin_square", 2) == ["rl", "ioda"]


def test_an_unknown_design_is_refused_naming_the_designs():
    with pytest.raises(IODAError, match="permutation, latin_square"):
        orders(["rl", "ioda"], "random")
