"""Plugins are scikit-learn estimators: clone, set_params and scikit-learn's applicable checks.

Which of scikit-learn's checks apply, and why the others do not, is documented in
`ioda.testing.estimators.sklearn_checks`.
"""

import numpy as np
import pytest
from sklearn.base import clone

import ioda
from ioda.core.cache import key_params
from ioda.core.synthetic import trajectories
from ioda.testing import parametrize_with_checks

KINDS = ("detector", "metric", "search")
PLUGINS = [cls for kind in KINDS for cls in ioda.registry(kind).values()]


@parametrize_with_checks(PLUGINS, sklearn=True)
def test_registered_plugin_with_sklearn_checks(check):
    check()


@pytest.mark.parametrize("name", list(ioda.registry("detector")))
def test_clone_of_a_fitted_detector_is_unfitted_and_refits_alike(name):
    cls = ioda.get_plugin("detector", name)
    X = trajectories(300, 3, seed=0).states
    det = cls(**cls.test_params).fit(X)
    twin = clone(det)
    assert twin.get_params() == det.get_params()
    assert not hasattr(twin, "threshold_")
    np.testing.assert_allclose(twin.fit(X).score(X), det.score(X), rtol=1e-6)


@pytest.mark.parametrize("name", list(ioda.registry("detector")))
def test_fitted_detector_follows_pyod_conventions(name):
    cls = ioda.get_plugin("detector", name)
    X = trajectories(300, 3, seed=0).states
    det = cls(**cls.test_params).fit(X)
    assert isinstance(det.threshold_, float)
    np.testing.assert_array_equal(det.decision_function(X[:20]), det.score(X[:20]))
    assert det.decision_scores_.ndim == 1
    if cls.baseline:  # not calibrated on D: its threshold lies above or below every score
        flagged = det.predict(X)
        assert flagged.all() or not flagged.any()
    else:
        assert det.threshold_ == pytest.approx(np.quantile(det.decision_scores_, det.quantile))


def test_set_params_changes_what_is_fitted():
    det = ioda.create("detector", "iforest").set_params(n_estimators=7)
    assert det.n_estimators == 7
    assert len(det.fit(trajectories(200, 2).states).forest_.estimators_) == 7
    with pytest.raises(ValueError, match="Invalid parameter 'n_trees'"):
        det.set_params(n_trees=3)


@pytest.mark.parametrize("kind", KINDS)
def test_default_params_are_the_init_signature_and_get_params(kind):
    for cls in ioda.registry(kind).values():
        defaults = cls.default_params()
        assert cls().get_params(deep=False) == defaults


def test_a_progress_bar_is_not_part_of_a_cache_key():
    quiet = ioda.create("detector", "deep_svdd", epochs=2)
    loud = ioda.create("detector", "deep_svdd", epochs=2, progress=True)
    assert key_params(quiet) == key_params(loud)
    assert "progress" in ioda.get_plugin("metric", "learned").cosmetic_params
    assert key_params(ioda.create("detector", "deep_svdd", epochs=3)) != key_params(quiet)
