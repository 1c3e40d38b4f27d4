"""Property tests (Hypothesis): composing the user's and the policy's axes of an action.

For any action dimension and any disjoint user and robot axes
([ioda.core.partition.Partition][]), `compose` puts the user's values on the user axes in
their order, keeps the policy's values on the robot axes, and zero elsewhere; splitting
a full action into its user part and composing it back gives the action (with the axes
of neither side zeroed).
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ioda import IODAError, Partition

SETTINGS = settings(max_examples=60, derandomize=True, database=None, deadline=None)
values = st.floats(-1e6, 1e6, allow_nan=False, width=64)


@st.composite
def partitions(draw):
    """(Partition, listed robot axes or None): user axes in any order, robot axes of the rest."""
    dim = draw(st.integers(1, 8))
    order = draw(st.permutations(range(dim)))
    n_user = draw(st.integers(1, dim))
    user = list(order[:n_user])
    rest = list(order[n_user:])
    robot = draw(st.none() | st.lists(st.sampled_from(rest), unique=True) if rest else st.none())
    return Partition(user_axes=user, action_dim=dim, robot_axes=robot), robot


@SETTINGS
@given(partitions(), st.data())
def test_compose_places_each_side_on_its_axes(case, data):
    p, robot_listed = case
    dim = p.action_dim
    assert set(p.user_axes).isdisjoint(p.robot_axes)
    if robot_listed is None:  # the robot drives every axis the user does not
        assert sorted((*p.user_axes, *p.robot_axes)) == list(range(dim))
    user = np.array(data.draw(st.lists(values, min_size=len(p.user_axes), max_size=len(p.user_axes))))
    robot = np.array(data.draw(st.lists(values, min_size=dim, max_size=dim)))
    action = p.compose(user, robot)
    assert action.shape == (dim,)
    for i, axis in enumerate(p.user_axes):
        assert action[axis] == user[i]
    for axis in range(dim):
        if axis in p.robot_axes:
            assert action[axis] == robot[axis]
        elif axis not in p.user_axes:
            assert action[axis] == 0.0


@SETTINGS
@given(partitions(), st.data())
def test_split_then_compose_round_trips(case, data):
    p, _ = case
    action = np.array(data.draw(st.lists(values, min_size=p.action_dim, max_size=p.action_dim)))
    neither = [a for a in range(p.action_dim) if a not in p.user_axes and a not in p.robot_axes]
    action[neither] = 0.0
    user_part = action[list(p.user_axes)]
    np.testing.assert_array_equal(p.compose(user_part, action), action)
    # and the user's part of a composed action is what the user gave
    np.testing.assert_array_equal(p.compose(user_part, np.zeros(p.action_dim))[list(p.user_axes)],
                                  user_part)


@SETTINGS
@given(partitions(), st.data(), st.sampled_from([np.nan, np.inf, -np.inf]))
def test_a_non_finite_value_never_reaches_the_action(case, data, bad):
    p, _ = case
    user = np.zeros(len(p.user_axes))
    robot = np.zeros(p.action_dim)
    if data.draw(st.booleans()):
        user[data.draw(st.integers(0, len(user) - 1))] = bad
        who = "user_action"
    else:
        if not p.robot_axes:
            return
        robot[data.draw(st.sampled_from(list(p.robot_axes)))] = bad
        who = "robot_action"
    with pytest.raises(IODAError, match=f"{who} .* is not finite"):
        p.compose(user, robot)


@SETTINGS
@given(st.integers(1, 8), st.data())
def test_overlapping_axes_are_refused(dim, data):
    user = data.draw(st.lists(st.integers(0, dim - 1), min_size=1, unique=True))
    shared = data.draw(st.sampled_from(user))
    with pytest.raises(IODAError, match=rf"overlap on axes \[.*{shared}.*\]"):
        Partition(user_axes=user, action_dim=dim, robot_axes=[shared])
