"""Property tests (Hypothesis): the IODA step is exact, and leaves familiar states alone.

For any history D and states, with an exact search ([ioda.core.step.IODA][]): a state
the detector flags is replaced by a state of D at the smallest distance to it under the
metric (written here with `scipy.spatial.distance.cdist`), and `info` reports that
index and distance; a state it does not flag passes through bit for bit, with index -1
and distance NaN; and what is flagged is `detector.predict` of the same states.
"""

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from scipy.spatial.distance import cdist

import ioda

SETTINGS = settings(max_examples=30, derandomize=True, database=None, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
SCIPY = {"l1": "cityblock", "l2": "euclidean"}


def coordinates(grid):
    """On a grid (ties, repeated states) or anywhere in a box."""
    if grid:
        return st.integers(-3, 3).map(float)
    return st.floats(-100, 100, allow_nan=False, width=64)


@st.composite
def cases(draw):
    dim = draw(st.integers(1, 4))
    n = draw(st.integers(3, 30))
    grid = draw(st.booleans())
    D = draw(hnp.arrays(np.float64, (n, dim), elements=coordinates(grid)))
    X = draw(hnp.arrays(np.float64, (draw(st.integers(1, 6)), dim), elements=coordinates(grid)))
    metric = draw(st.sampled_from(["l1", "l2"]))
    axes = draw(st.none() | st.lists(st.integers(0, dim - 1), min_size=1, unique=True))
    search = draw(st.sampled_from(["brute", "kdtree", "hulltree"]))
    # knn scores through the projection's search; iforest flags some rows, then only those
    # are projected; always and never flag every row or none.
    detector = draw(st.sampled_from(["knn", "iforest", "always", "never"]))
    quantile = draw(st.sampled_from([0.5, 0.9]))
    params = {"knn": {"k": draw(st.integers(1, min(3, n - 1))), "quantile": quantile},
              "iforest": {"n_estimators": 10, "quantile": quantile}}.get(detector, {})
    return D, X, metric, axes, search, detector, params


@SETTINGS
@given(cases())
def test_flagged_states_go_to_a_nearest_state_of_d_and_the_rest_pass_unchanged(case):
    D, X, metric, axes, search, detector, params = case
    step = ioda.build(ioda.History(D), detector=detector, metric=metric, search=search,
                      detector_params=params, metric_params={"axes": axes})
    out, ood, info = step.imagine(X)
    np.testing.assert_array_equal(ood, step.detector.predict(X))
    cols = slice(None) if axes is None else axes  # the metric compares only these axes
    full = cdist(X[:, cols], D[:, cols], SCIPY[metric])
    for i in range(len(X)):
        if ood[i]:
            j = info["index"][i]
            assert 0 <= j < len(D)
            np.testing.assert_array_equal(out[i], D[j])
            nearest = full[i].min()
            assert full[i, j] == nearest or np.isclose(full[i, j], nearest, rtol=1e-12, atol=1e-12)
            assert np.isclose(info["distance"][i], nearest, rtol=1e-12, atol=1e-12)
        else:
            assert out[i].tobytes() == X[i].tobytes()
            assert info["index"][i] == -1 and np.isnan(info["distance"][i])
    # One state at a time (through the search's tracker, where it has one): the same answer.
    for i in range(len(X)):
        one, one_ood, one_info = step.imagine(X[i])
        assert one_ood[0] == ood[i]
        assert one_info["index"][0] == info["index"][i] or np.isclose(
            full[i, one_info["index"][0]], full[i].min(), rtol=1e-12, atol=1e-12)


@SETTINGS
@given(cases())
def test_under_mahalanobis_the_imagined_state_is_nearest_by_the_inverse_covariance(case):
    D, X, _, _, search, _, _ = case
    step = ioda.build(ioda.History(D), detector="always", metric="mahalanobis", search=search)
    S = np.atleast_2d(np.cov(D, rowvar=False))
    S = S + 1e-3 * max(np.trace(S) / len(S), 1e-12) * np.eye(len(S))
    full = cdist(X, D, "mahalanobis", VI=np.linalg.inv(S))
    out, ood, info = step.imagine(X)
    assert ood.all()
    np.testing.assert_allclose(info["distance"], full.min(axis=1), rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(full[np.arange(len(X)), info["index"]], full.min(axis=1),
                               rtol=1e-7, atol=1e-9)
    np.testing.assert_array_equal(out, D[info["index"]])
