"""History.extended: a new history with the other's episodes under fresh ids."""

import numpy as np
import pytest

from ioda.core.errors import IODAError
from ioda.core.history import History


def _h(n=4, d=2, ids=None, seed=0, **fields):
    return History(np.random.default_rng(seed).normal(size=(n, d)), ids, **fields)


def test_episodes_renumbered_after_the_largest_id_keeping_grouping_and_order():
    D = _h(3, ids=np.array([5, 5, 2]))
    other = _h(4, ids=np.array([9, 1, 9, 1]), seed=1)
    grown = D.extended(other)
    assert grown.episode_ids.tolist() == [5, 5, 2, 7, 6, 7, 6]
    np.testing.assert_array_equal(grown.states, np.concatenate([D.states, other.states]))
    assert grown.n_episodes == D.n_episodes + other.n_episodes


def test_an_array_is_one_new_episode():
    grown = _h(3).extended(np.ones((2, 2)))
    assert grown.episode_ids.tolist() == [0, 0, 0, 1, 1]


def test_both_stay_unchanged_and_frozen():
    D, other = _h(), _h(seed=1)
    before = D.states.copy()
    grown = D.extended(other)
    np.testing.assert_array_equal(D.states, before)
    assert len(D) == 4 and len(grown) == 8
    with pytest.raises(ValueError):
        grown.states[0, 0] = 1.0


def test_recorded_fields_follow():
    D = _h(3, next_states=np.zeros((3, 2)), actions=np.ones((3, 1)))
    other = _h(2, next_states=np.ones((2, 2)), actions=np.zeros((2, 1)), seed=1)
    grown = D.extended(other)
    assert grown.next_states.shape == (5, 2) and grown.actions[3:].tolist() == [[0.0], [0.0]]


@pytest.mark.parametrize("bad, match", [
    (np.ones((2, 3)), "dimension 3.*have 2"),
    (np.array([[1.0, np.nan]]), "NaN|finite"),
    (np.empty((0, 2)), "at least 1|empty|rows"),
])
def test_bad_states_refused_naming_them(bad, match):
    with pytest.raises(IODAError, match=match):
        _h().extended(bad)


def test_fields_must_match():
    with pytest.raises(IODAError, match="records next_states but the new episodes do not"):
        _h(next_states=np.zeros((4, 2))).extended(np.ones((2, 2)))
    with pytest.raises(IODAError, match="does not record actions but the new episodes do"):
        _h().extended(_h(2, actions=np.ones((2, 1))))
    with pytest.raises(IODAError, match="2 columns.*1"):
        _h(actions=np.ones((4, 1))).extended(_h(2, actions=np.ones((2, 2))))
