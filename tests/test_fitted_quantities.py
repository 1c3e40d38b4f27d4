"""Fitted quantities are checked, not only inputs: a threshold, a scale, a whitening or an
index that cannot mean anything is refused at fit (or at load), naming the cause; a state
the parts cannot score or project is never silently passed or projected to a wrong state."""

import warnings

import numpy as np
import pytest

import ioda
from ioda.core.base import Detector
from ioda.core.synthetic import far_states, trajectories
from ioda.plugins.detectors.deep_svdd import DeepSVDD
from ioda.plugins.metrics.mahalanobis import Mahalanobis
from ioda.plugins.searches.faiss_search import Faiss


@pytest.fixture(scope="module")
def unit():
    return trajectories(600, 3, steps=60, seed=0)


def _scaled(history, scale, offset=0.0):
    return ioda.History(history.states * scale + offset, history.episode_ids)


# -- huge and offset states ---------------------------------------------------------------


@pytest.mark.parametrize("scale", [1e154, 1e300])
def test_deep_svdd_still_tells_far_states_at_1e300(unit, scale):
    """The std used to overflow to inf: every state standardised to 0, all scored alike."""
    big = _scaled(unit, scale)
    det = DeepSVDD(epochs=3).fit(big.states)
    assert np.isfinite(det.scale_).all() and np.isfinite(det.threshold_)
    assert det.predict(far_states(big, 20, seed=1)).all()
    assert det.predict(big.states).mean() < 0.05
    small = DeepSVDD(epochs=3).fit(unit.states)  # the same detector, up to rounding
    np.testing.assert_allclose(det.score(big.states[:50]), small.score(unit.states[:50]), rtol=1e-3)


@pytest.mark.parametrize("scale", [1e160, 1e300])
def test_mahalanobis_at_1e300_is_the_distance_at_1(unit, scale):
    """np.cov of such states overflows; whitening is scale-free, so nothing must change."""
    a, b = unit.states[:40], unit.states[40:80]
    big = Mahalanobis().fit(unit.states * scale)
    np.testing.assert_allclose(big.distance(a * scale, b * scale),
                               Mahalanobis().fit(unit.states).distance(a, b), rtol=1e-9)


def test_mahalanobis_is_bit_for_bit_unchanged_on_ordinary_states(unit):
    X = unit.states * 3.7 + 1.0
    cov = np.cov(X, rowvar=False)
    cov = cov + 1e-3 * (np.trace(cov) / 3) * np.eye(3)
    expected = np.linalg.inv(np.linalg.cholesky(cov)).T
    np.testing.assert_array_equal(Mahalanobis().fit(X).whitening_, expected)


@pytest.mark.parametrize("scale", [1e160, 1e300])
def test_l2_refuses_a_history_whose_squared_distances_overflow(unit, scale):
    """knn's threshold used to be NaN (inf - inf), so nothing was ever out of distribution."""
    with pytest.raises(ioda.IODAError, match=r"l2: the history spans up to .* overflow float64"):
        ioda.build(_scaled(unit, scale), "knn", "l2", "kdtree")


def test_l1_at_1e300_still_detects_and_projects(unit):
    big = _scaled(unit, 1e300)
    step = ioda.build(big, "knn", "l1", "kdtree")
    assert np.isfinite(step.detector.threshold_)
    far = far_states(big, 5, seed=2)
    imagined, ood, info = step.imagine(far)
    truth = np.abs(far[:, None, :] - big.states[None]).sum(-1).argmin(1)
    assert ood.all() and (info["index"] == truth).all()


FRAMES = [(1.0, 1e8), (1.0, -3e9), (1e40, 0.0), (1e300, 0.0), (1e-30, 0.0)]


@pytest.mark.parametrize(("metric", "scale", "offset"),
                         [("l1", *f) for f in FRAMES] + [("l2", *f) for f in FRAMES if f[0] < 1e154])
def test_faiss_flat_answers_exactly_where_float32_alone_would_not(unit, scale, offset, metric):
    """faiss casts to float32: at 1e8 its "exact" neighbour was wrong, above 1e39 it was -1."""
    history = _scaled(unit, scale, offset)
    m = ioda.create("metric", metric).fit(history.states)
    rng = np.random.default_rng(3)
    queries = history.states[rng.choice(len(history), 40)] + rng.normal(scale=0.02 * scale, size=(40, 3))
    found = Faiss().fit(history.states, m).query(queries, 3)
    exact = ioda.create("search", "brute").fit(history.states, m).query(queries, 3)
    np.testing.assert_array_equal(found[1], exact[1])
    np.testing.assert_allclose(found[0], exact[0], rtol=1e-5)


def test_faiss_refuses_a_history_float32_cannot_tell_apart():
    states = np.array([[0.0, 0.0], [1e8, 0.0], [1e8 + 1e-3, 0.0], [1e8 + 2e-3, 0.0]])
    m = ioda.create("metric", "l1").fit(states)
    with pytest.raises(ioda.IODAError, match="2 distinct states of the history become equal"):
        Faiss().fit(states, m)
    ioda.create("search", "kdtree").fit(states, m)  # what the message recommends works


def test_a_query_too_far_for_faiss_is_an_error_not_index_minus_1(unit):
    step = ioda.build(unit, "deep_svdd", "l2", "faiss", detector_params={"epochs": 1})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        with pytest.raises(ioda.IODAError, match="too far from the history for float32"):
            step.imagine(np.array([1e30, 0.0, 0.0]))


@pytest.mark.parametrize("search", ["brute", "kdtree"])
def test_a_state_too_far_to_project_is_an_error_not_a_wrong_state(unit, search):
    """kdtree used to return index n (IndexError), brute an arbitrary state of D."""
    step = ioda.build(unit, "knn", "l2", search)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        with pytest.raises(ioda.IODAError, match="too far from the history to project"):
            step.imagine(np.array([[0.0, 0.0, 0.0], [1e200, 0.0, 0.0]]))
    _, ood, _ = step.imagine(np.array([1e100, 0.0, 0.0]))  # far, but representable
    assert ood[0]


def test_a_state_the_detector_cannot_score_is_out_of_distribution(unit):
    """Deep SVDD scores [1.7e308, -1.7e308, 0] NaN; NaN > threshold is False: never flagged."""
    det = DeepSVDD(epochs=1).fit(unit.states)
    q = np.array([1.7e308, -1.7e308, 0.0])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        assert np.isnan(det.score(q)[0])
        assert det.predict(q).tolist() == [True]
        # In the step it used to pass as familiar, unprojected; now it is out of
        # distribution, and too far for any state of D to be nearest under L1.
        step = ioda.build(unit, "deep_svdd", "l1", "kdtree", detector_params={"epochs": 1})
        with pytest.raises(ioda.IODAError, match="too far from the history to project"):
            step.imagine(q)


@pytest.mark.parametrize(("scale", "offset"), [(1.0, 1e8), (1e40, 0.0)])
def test_iforest_works_where_its_float32_trees_could_not(unit, scale, offset):
    """scikit-learn's trees compare in float32: 1e8 + N(0, 1) was a few values, 1e40 was inf."""
    history = _scaled(unit, scale, offset)
    det = ioda.create("detector", "iforest").fit(history.states)
    assert det.predict(far_states(history, 20, seed=4)).mean() > 0.9
    assert det.predict(history.states).mean() < 0.05


class _Overflowing(Detector):
    """A plugin whose scores of some states of D are infinite."""

    name = "overflowing"

    def _fit(self, X):
        pass

    def _score(self, X):
        return np.where(X[:, 0] > 0.5, np.inf, 0.0)


def test_a_threshold_from_non_finite_scores_is_refused(unit):
    with pytest.raises(ioda.IODAError, match=r"overflowing: the scores of the history fitted on the "
                                              r"history is .* it must be finite"):
        _Overflowing().fit(unit.states)


# -- loaded files -------------------------------------------------------------------------


@pytest.fixture(scope="module")
def svdd_file(tmp_path_factory, unit):
    return DeepSVDD(epochs=1).fit(unit.states).save(tmp_path_factory.mktemp("svdd") / "d.npz")


@pytest.mark.parametrize(("field", "value", "match"), [
    ("weight_0", np.nan, "non-float or non-finite"),
    ("center", np.inf, "non-float or non-finite"),
    ("threshold", np.nan, "non-float or non-finite"),
    ("scale", 0.0, "scale of 0 or below"),
    ("scale", -1.0, "scale of 0 or below"),
])
def test_a_deep_svdd_file_with_nan_weights_zero_scale_or_nan_threshold_is_refused(
        svdd_file, tmp_path, field, value, match):
    """Such a file used to load, and the detector then never flagged anything."""
    with np.load(svdd_file) as data:
        arrays = dict(data)
    bad = arrays[field].astype(np.float64).copy()
    bad.flat[0] = value
    arrays[field] = bad
    np.savez(tmp_path / "bad.npz", **arrays)
    DeepSVDD.load(svdd_file)  # the original loads
    with pytest.raises(ioda.IODAError, match=match):
        DeepSVDD.load(tmp_path / "bad.npz")


@pytest.mark.parametrize(("built", "served"), [
    (("l1", {}), ("l2", {})),
    (("l2", {"axes": [0, 1]}), ("l2", {"axes": [1, 2]})),
    (("mahalanobis", {}), ("l2", {})),
    (("learned", {"epochs": 1, "seed": 0}), ("learned", {"epochs": 1, "seed": 1})),
])
def test_a_faiss_index_loaded_under_another_metric_is_refused(unit, tmp_path, built, served):
    metric = ioda.create("metric", built[0], **built[1]).fit(unit.states)
    path = Faiss().fit(unit.states, metric).save(tmp_path / "index.npz")
    Faiss.load(path, metric)  # under its own metric it loads
    other = ioda.create("metric", served[0], **served[1]).fit(unit.states)
    with pytest.raises(ioda.IODAError, match="cannot serve"):
        Faiss.load(path, other)


# -- class 7 and 9: bool states, single states -------------------------------------------


def test_bool_states_are_refused_not_read_as_0_and_1(unit):
    flags = np.array([[True, False, True], [False, False, True]])
    with pytest.raises(ioda.IODAError, match="got booleans"):
        ioda.History(flags)
    step = ioda.build(unit, "knn", "l1", "kdtree")
    with pytest.raises(ioda.IODAError, match="got booleans"):
        step.imagine(flags[0])
    with pytest.raises(ioda.IODAError, match="got booleans"):
        step.detector.score(flags)


@pytest.mark.parametrize("metric", ["l1", "l2", "mahalanobis"])
def test_metric_distance_takes_single_states(unit, metric):
    m = ioda.create("metric", metric).fit(unit.states)
    a, b = unit.states[3], unit.states[70]
    d = m.distance(a, b)
    assert d.shape == (1,)
    assert d[0] == pytest.approx(m.pairwise(a[None], b[None])[0, 0], rel=1e-12) and d[0] > 0
    with pytest.raises(ioda.IODAError, match="same number of rows"):
        m.distance(a, unit.states[70:72])
