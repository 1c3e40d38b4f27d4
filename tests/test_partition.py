"""Partition: disjoint axes and action composition."""

import numpy as np
import pytest

import ioda
from ioda import IODAError, Partition

# -- the axes ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"user_axes": [0, 1], "robot_axes": [1, 2], "action_dim": 3}, r"overlap on axes \[1\]"),
        ({"user_axes": [4], "action_dim": 3}, r"user_axes \[4\] out of range; valid axes are 0..2"),
        ({"user_axes": [0, 0], "action_dim": 3}, "repeats an axis"),
        ({"user_axes": [], "action_dim": 3}, "user_axes is empty"),
        ({"user_axes": [0], "action_dim": 0}, r"action_dim must be an integer >= 1, got 0 \(int\)"),
        ({"user_axes": [0], "action_dim": True}, r"action_dim must be an integer >= 1, got True"),
        ({"user_axes": [0.0], "action_dim": 2}, r"user_axes must be a list of integers, got \[0.0\]"),
        ({"user_axes": [0], "robot_axes": [np.True_], "action_dim": 2}, "robot_axes must be a list"),
    ],
)
def test_bad_partitions_are_refused(kwargs, message):
    with pytest.raises(IODAError, match=message):
        Partition(**kwargs)


@pytest.mark.parametrize("axes", [[0.9], ["01"], "01", [True], [np.float64(1.0)]])
def test_partition_axes_must_be_integers(axes):
    with pytest.raises(ioda.IODAError, match="user_axes must"):
        ioda.Partition(user_axes=axes, action_dim=3)


# -- composing an action -------------------------------------------------------------------


def test_compose_takes_user_axes_from_user_and_the_rest_from_policy():
    p = Partition(user_axes=[3], action_dim=4)
    assert p.robot_axes == (0, 1, 2)
    np.testing.assert_array_equal(p.compose([9.0], [1, 2, 3, 4]), [1, 2, 3, 9])


def test_axes_in_neither_side_are_zero():
    p = Partition(user_axes=[0], robot_axes=[2], action_dim=3)
    np.testing.assert_array_equal(p.compose([5.0], [1, 2, 3]), [5, 0, 3])


def test_wrong_action_shapes_are_refused():
    p = Partition(user_axes=[0], action_dim=2)
    with pytest.raises(IODAError, match="user_action must have 1 value"):
        p.compose([1.0, 2.0], [0.0, 0.0])
    with pytest.raises(IODAError, match="robot_action must be a full action of length 2"):
        p.compose([1.0], [0.0])


@pytest.mark.parametrize(
    ("user", "robot", "who"),
    [
        (None, [0.0, 0.0], "user_action .the user's command. is None"),
        ([np.nan], [0.0, 0.0], "user_action .the user's command. is not finite"),
        ([0.5], [0.0, np.inf], "robot_action .the policy's output. is not finite"),
        (["a"], [0.0, 0.0], "user_action .the user's command. must be numeric"),
    ],
)
def test_compose_refuses_missing_and_non_finite_actions_naming_who(user, robot, who):
    with pytest.raises(ioda.IODAError, match=who):
        ioda.Partition([0], 2).compose(user, robot)
