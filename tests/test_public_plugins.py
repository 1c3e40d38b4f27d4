"""Plugins that override only public methods, in a package of their own, work everywhere.

`ioda_public_plugins` (next to this file) is written the way scikit-learn and PyOD
users write estimators: public `fit` and `score` / `embed` / `query`, none of the
base classes' template methods. Registered with the plugin manager like an installed
package, its plugins pass the conformance checks, build and drive an IODA step, mixed
with the built-ins too.
"""

import ioda_public_plugins
import numpy as np
import pytest
from ioda_public_plugins import LinearScan, MeanDistance, ScaledL1

import ioda
from ioda.core.plugins import get_plugin_manager
from ioda.core.synthetic import far_states, trajectories
from ioda.testing import parametrize_with_checks

PUBLIC = [MeanDistance, ScaledL1, LinearScan]


def test_the_package_overrides_no_template_method():
    for cls in PUBLIC:
        own = {k for k in vars(cls) if k.startswith("_") and not k.startswith("__")}
        assert not own, f"{cls.__name__} defines {own}"


@pytest.fixture
def registered():
    pm = get_plugin_manager()
    pm.register(ioda_public_plugins, name="ioda_public_plugins")
    yield
    pm.unregister(ioda_public_plugins)


@pytest.fixture(scope="module")
def history():
    return trajectories(1500, 4, steps=50, seed=3)


@parametrize_with_checks(PUBLIC, sklearn=True)
def test_public_plugin(check, registered):
    check()


@pytest.mark.parametrize(
    ("detector", "metric", "search"),
    [
        ("mean_distance", "scaled_l1", "linear_scan"),  # every part public-only
        ("mean_distance", "l1", "kdtree"),  # public detector, built-in metric and search
        ("knn", "scaled_l1", "kdtree"),  # built-in knn sharing a kdtree over a public metric
        ("knn", "l2", "linear_scan"),  # built-in knn sharing a public search
        ("deep_svdd", "scaled_l1", "faiss"),
    ],
)
def test_public_plugins_run_through_build_and_imagine(registered, history, detector, metric, search):
    params = {"epochs": 2} if detector == "deep_svdd" else None
    step = ioda.build(history, detector, metric, search, detector_params=params)
    far = far_states(history, 6, seed=5)
    X = np.concatenate([history.states[::300], far])
    imagined, ood, info = step.imagine(X)
    assert ood[-len(far):].all()
    np.testing.assert_array_equal(imagined[ood], history.states[info["index"][ood]])
    np.testing.assert_array_equal(imagined[~ood], X[~ood])
    truth = step.metric.pairwise(far, history.states).min(1)
    np.testing.assert_allclose(info["distance"][-len(far):], truth, rtol=1e-6)
    single, flag, _ = step.imagine(far[0])
    assert flag.tolist() == [True] and single.shape == (1, 4)
    assert step.provenance == {
        "detector": detector, "metric": metric, "search": search, "search_fallback": None,
        "detector_shares_search": detector == "knn", "cache_hits": [],
        "calibration": {"method": "quantile"},
    }


def test_a_public_detector_drives_the_step_built_by_hand(history):
    detector = MeanDistance().fit(history.states)
    metric = ScaledL1().fit(history.states)
    search = LinearScan().fit(history.states, metric)
    step = ioda.IODA(detector, search, history, metric=metric)
    _, ood, info = step.imagine(far_states(history, 3, seed=1))
    assert ood.all() and (info["index"] >= 0).all()
    with pytest.raises(ioda.IODAError, match="must be finite"):
        step.imagine(np.full(4, np.nan))
