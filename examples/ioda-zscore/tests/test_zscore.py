"""ioda-zscore meets the Detector contract and is found by name once installed."""

import ioda
import numpy as np
import pytest
from ioda.testing import parametrize_with_checks

from ioda_zscore import ZScore


# One test per conformance check (and per applicable scikit-learn estimator check),
# reported as e.g. test_zscore_meets_the_contract[ZScore-check_far_states_flagged].
@parametrize_with_checks([ZScore], sklearn=True)
def test_zscore_meets_the_contract(check):
    check()


def test_zscore_is_registered_by_its_entry_point():
    assert ioda.registry("detector")["zscore"] is ZScore


def test_zscore_flags_one_unusual_axis():
    D = np.random.default_rng(0).normal(size=(1000, 3))
    det = ZScore().fit(D)
    assert det.predict([[0.0, 0.0, 0.0], [0.0, 0.0, 7.0]]).tolist() == [False, True]


def test_constant_axis_does_not_divide_by_zero():
    D = np.random.default_rng(0).normal(size=(200, 2))
    D[:, 1] = 3.0  # a goal fixed for the whole history
    scores = ZScore().fit(D).score([[0.0, 3.0], [0.0, 3.5]])
    assert np.isfinite(scores).all() and scores[1] > scores[0]


def test_bad_min_std_is_an_error():
    with pytest.raises(ioda.IODAError, match="min_std must be > 0, got 0"):
        ZScore(min_std=0).fit(np.zeros((10, 2)))


def test_zscore_drives_an_ioda_step():
    D = ioda.History(np.random.default_rng(1).normal(size=(500, 2)))
    step = ioda.build(D, detector="zscore", metric="l1", search="kdtree")
    states, ood, info = step.imagine([[0.1, -0.2], [9.0, 0.0]])
    assert ood.tolist() == [False, True]
    assert info["index"][1] >= 0 and np.array_equal(states[1], D.states[info["index"][1]])
