"""The shoulder user turns the fingertip toward the target; its settings are checked."""

import ioda
import numpy as np
import pytest

from ioda_reacher.users import ShoulderUser, bearing_error


def arm_at(q0, target=(0.0, 0.2), dq0=0.0):
    """An observation of the arm straight out at shoulder angle ``q0``, elbow straight."""
    obs = np.zeros(10)
    obs[[0, 1, 2, 3]] = np.cos(q0), 1.0, np.sin(q0), 0.0
    obs[[4, 5]] = target
    obs[6] = dq0
    obs[[8, 9]] = 0.21 * np.cos(q0) - target[0], 0.21 * np.sin(q0) - target[1]
    return obs


def test_the_command_turns_toward_the_target_and_is_damped():
    user = ShoulderUser(gain=1.0, damping=0.1)
    assert bearing_error(arm_at(0.0)) == pytest.approx(np.pi / 2)
    assert user.act(arm_at(0.0), {})[0] == 1.0  # saturated toward +y
    assert user.act(arm_at(np.pi), {})[0] == -1.0  # the short way round
    assert user.act(arm_at(np.pi / 2, dq0=2.0), {})[0] == pytest.approx(-0.2)


def test_a_lagging_user_acts_on_an_old_observation():
    user = ShoulderUser(gain=0.5, lag_steps=2)
    first = user.act(arm_at(0.0), {})
    assert user.act(arm_at(np.pi / 2), {}) == first
    assert user.act(arm_at(np.pi / 2), {}) == first
    assert user.act(arm_at(np.pi / 2), {})[0] == pytest.approx(0.0)
    user.reset()
    assert user.act(arm_at(np.pi / 2), {})[0] == pytest.approx(0.0)


def test_noise_is_seeded_by_the_generator():
    a = [ShoulderUser(gain=0.1, noise=0.3, rng=np.random.default_rng(4)).act(arm_at(1.0), {})
         for _ in range(2)]
    assert a[0] == a[1] and a[0][0] != pytest.approx(ShoulderUser(gain=0.1).act(arm_at(1.0), {})[0])


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"gain": 0}, "gain must be a finite number > 0, got 0"),
    ({"damping": -1}, "damping must be a finite number >= 0, got -1"),
    ({"noise": -0.1}, "noise must be a finite number >= 0, got -0.1"),
    ({"lag_steps": 1.5}, "lag_steps must be an integer >= 0, got 1.5"),
    ({"lag_steps": True}, "lag_steps must be an integer >= 0, got True"),
])
def test_bad_settings_are_refused_naming_the_value(kwargs, message):
    with pytest.raises(ioda.IODAError, match=message):
        ShoulderUser(**kwargs)
