"""UserExpectation: W(s), the state the user expects next, and the deviation from it."""

import numpy as np
import pytest

import ioda


def test_the_expectation_finds_the_nearest_state_under_its_own_metric():
    """Mutation: W's nearest state under L2 when the metric is L1 (or the other way round)."""
    states = np.array([[1.0, 1.0], [1.9, 0.0]])  # from the origin: L1 1.9 < 2; L2 1.41 < 1.9
    nexts = states + np.array([[0.5, 0.0], [0.0, -0.7]])
    history = ioda.History(states, next_states=nexts)

    def keep(w, s, u):
        return w

    l1 = ioda.UserExpectation(history, keep, p=1).expected_next_state(np.zeros(2), [0.0])
    l2 = ioda.UserExpectation(history, keep, p=2).expected_next_state(np.zeros(2), [0.0])
    np.testing.assert_allclose(l1, [0.0, -0.7])
    np.testing.assert_allclose(l2, [0.5, 0.0])


def test_the_expectation_deviation_is_the_l1_distance_from_w_to_the_next_state():
    """Mutation: `w - s_next` as `w + s_next`. W(0) = [0.05, 0.1]; s' = [0, 0.3]."""
    history = ioda.History(np.zeros((2, 2)), next_states=np.array([[0.0, 0.1], [0.0, 0.1]]))

    def effect(w, s, u):
        w[0] = s[0] + 0.05 * u[0]
        return w

    expectation = ioda.UserExpectation(history, effect)
    assert expectation.deviation(np.zeros(2), [1.0], [0.0, 0.3]) == pytest.approx(0.25)
