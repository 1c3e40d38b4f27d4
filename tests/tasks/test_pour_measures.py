"""The pour study's measures: the pour error (`ioda.tasks.pour.beads.pour_error`)."""

import numpy as np
import pytest


def test_the_pour_error_is_the_total_deficit_below_the_target():
    """Mutations: `max` as `min`, the 0 floor, the sign, the default target (68 g)."""
    from ioda.tasks.pour.beads import pour_error
    from ioda.tasks.pour.model import BIN_TARGET_G

    assert BIN_TARGET_G == 68.0
    assert pour_error([70, 68, 60, 0, 67.5]) == pytest.approx(8 + 68 + 0.5)
    assert pour_error([70, 68, 60, 0, 67.5], target_g=10.0) == pytest.approx(10.0)
    assert pour_error([100, 200]) == 0.0  # spilling over is not a deficit
    assert pour_error(np.array([67, 66], dtype=np.int64)) == 3.0  # integer grams
    # Unsigned grams from a scale: without the float cast 68 - 70 would wrap to 254.
    assert pour_error(np.array([70, 60], dtype=np.uint8), target_g=68) == 8.0
    assert isinstance(pour_error([1, 2]), float)
