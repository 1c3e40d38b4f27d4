"""W(s): the shoulder follows the user's command as it followed the policy's in D."""

import ioda
import numpy as np
import pytest

from ioda_reacher import HISTORY, arm
from ioda_reacher.expectation import shoulder_response, user_effect
from ioda_reacher.stop import MovingAway


@pytest.fixture(scope="module")
def history():
    return ioda.History.load(HISTORY).first_episodes(60)


def test_the_fitted_shoulder_response_predicts_d(history):
    a, b, c = shoulder_response(history)
    predicted = a * history.states[:, 6] + b * np.clip(history.actions[:, 0], -1, 1) + c
    actual = history.next_states[:, 6]
    assert b > 0  # a positive torque speeds the shoulder up
    assert 1 - np.var(actual - predicted) / np.var(actual) > 0.99


def test_w_is_close_to_what_followed_in_d_and_far_for_the_opposite_command(history):
    W = ioda.UserExpectation(history, user_effect(shoulder_response(history)))
    rows = np.arange(0, len(history), 37)
    own = [W.deviation(history.states[i], history.actions[i, :1], history.next_states[i]) for i in rows]
    flipped = [W.deviation(history.states[i], -history.actions[i, :1], history.next_states[i])
               for i in rows]
    assert np.median(own) < 0.5 * np.median(flipped)


def test_w_is_a_state_the_arm_can_be_in(history):
    W = ioda.UserExpectation(history, user_effect(shoulder_response(history)))
    w = W.expected_next_state(history.states[10], [0.7])
    np.testing.assert_allclose(w[arm.COS] ** 2 + w[arm.SIN] ** 2, 1.0)
    np.testing.assert_allclose(arm.fingertip(arm.angles(w)) - w[arm.TARGET], w[arm.TIP_TO_TARGET])
    np.testing.assert_array_equal(w[arm.TARGET], history.states[10, arm.TARGET])


def test_a_history_without_actions_is_refused():
    with pytest.raises(ioda.IODAError, match="needs next_states and actions"):
        shoulder_response(ioda.History(np.zeros((5, 10)), next_states=np.zeros((5, 10))))


def test_moving_away_fails_only_far_from_the_target_and_receding():
    obs = np.zeros(10)
    obs[[0, 1]] = 1.0
    obs[6] = 1.0  # the fingertip moves toward +y at 0.21 m/s
    for offset_y, far_and_receding in ((0.1, True), (-0.1, False), (0.01, False)):
        obs[[8, 9]] = 0.0, offset_y  # fingertip - target
        assert MovingAway(distance=0.05, speed=0.05)(obs) is far_and_receding
    with pytest.raises(ioda.IODAError, match="task.stop_distance must be >= 0"):
        MovingAway(distance=-1)
