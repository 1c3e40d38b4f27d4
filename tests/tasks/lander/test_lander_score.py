"""The lander's continuous score and its parts."""

import numpy as np
import pytest

from ioda.tasks.lander.score import score, touchdown_speed


def test_a_soft_quick_landing_on_the_target_scores_near_one_and_a_crash_zero():
    assert score(0.3, 0.3, False, True, 0.0, 0.0, 0.0) == pytest.approx(1.0)
    assert score(0.3, 0.3, True, False, 0.0, 0.0, 0.0) == 0.0


def test_each_part_lowers_the_score():
    best = score(0.3, 0.3, False, True, 0.1, 0.1, 0.3)
    assert score(0.5, 0.3, False, True, 0.1, 0.1, 0.3) < best  # farther from the target
    assert score(0.3, 0.3, False, True, 0.8, 0.1, 0.3) < best  # harder touchdown
    assert score(0.3, 0.3, False, True, 0.1, 0.6, 0.3) < best  # more fuel
    assert score(0.3, 0.3, False, True, 0.1, 0.1, 0.9) < best  # longer
    assert score(0.3, 0.3, False, False, float("nan"), 0.1, 0.3) < best  # still flying
    assert score(0.9, 0.3, False, True, 0.1, 0.1, 0.3) == 0.0  # over half the world away


def test_touchdown_speed_is_the_speed_the_step_before_a_leg_touched():
    obs = np.zeros((4, 8))
    obs[:, 2:4] = [[0.0, -0.5], [0.3, -0.4], [0.0, -0.1], [0.0, 0.0]]
    obs[2:, 6] = 1.0
    assert touchdown_speed(obs) == pytest.approx(0.5)
    assert np.isnan(touchdown_speed(np.zeros((3, 8))))
