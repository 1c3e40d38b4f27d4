"""The IODA step (Algorithm 1): unchanged in distribution, nearest state of D outside it.

How `ioda.build` pairs a metric with a search, and its fallback, is in tests/test_build.py.
"""

import re

import numpy as np
import pytest

import ioda
from ioda.core.synthetic import far_states, trajectories


@pytest.fixture(scope="module")
def history():
    return trajectories(2000, 4, steps=50, seed=1)


# -- Algorithm 1: which rows are projected, and with what info -----------------------------


@pytest.mark.parametrize("detector", ["knn", "iforest"])
@pytest.mark.parametrize("search", ["brute", "kdtree", "faiss"])
def test_ood_states_become_their_nearest_state_of_d(history, detector, search):
    step = ioda.build(history, detector=detector, metric="l1", search=search)
    far = far_states(history, 10, seed=2)
    imagined, ood, info = step.imagine(far)
    assert ood.all()
    truth = np.abs(far[:, None, :] - history.states[None]).sum(-1)
    np.testing.assert_allclose(info["distance"], truth.min(1), rtol=1e-5)
    np.testing.assert_array_equal(imagined, history.states[info["index"]])


def test_in_distribution_states_pass_through_unchanged(history):
    step = ioda.build(history, detector="knn", metric="l2", search="kdtree")
    X = history.states[::97]
    imagined, ood, info = step.imagine(X)
    keep = ~ood
    assert keep.mean() > 0.9
    np.testing.assert_array_equal(imagined[keep], X[keep])
    assert np.isnan(info["distance"][keep]).all() and (info["index"][keep] == -1).all()


def test_knn_detector_shares_the_projection_index(history):
    step = ioda.build(history, detector="knn", metric="l1", search="kdtree")
    assert step.detector.search_ is step.search
    assert step.provenance["detector_shares_search"] is True
    far = far_states(history, 5, seed=3)
    _, _, info = step.imagine(far)
    np.testing.assert_allclose(info["score"], step.detector.score(far))


def test_provenance_records_what_runs(history):
    step = ioda.build(history, detector="iforest", metric="l2", search="faiss")
    assert step.provenance == {
        "detector": "iforest", "metric": "l2", "search": "faiss", "search_fallback": None,
        "detector_shares_search": False, "cache_hits": [], "calibration": {"method": "quantile"},
    }


def test_only_the_ood_rows_are_projected():
    """Mutation: project every row. In-distribution rows that are not states of D expose it."""
    history = trajectories(1500, 3, seed=4)
    step = ioda.build(history, detector="knn", metric="l1", search="kdtree")
    rng = np.random.default_rng(0)
    near = history.states[rng.choice(len(history), 20)] + rng.normal(scale=1e-3, size=(20, 3))
    batch = np.concatenate([near, far_states(history, 5, seed=1)])
    imagined, ood, info = step.imagine(batch)
    assert ood[-5:].all() and not ood[:20].any()
    np.testing.assert_array_equal(imagined[:20], near)  # unchanged, though not states of D
    assert not np.isin(near, history.states).all(axis=1).any()
    np.testing.assert_array_equal(imagined[20:], history.states[info["index"][20:]])


@pytest.fixture(scope="module")
def forest_step():
    history = trajectories(1500, 3, seed=4)
    return ioda.build(history, detector="iforest", metric="l1", search="kdtree")


def test_a_state_scoring_exactly_the_threshold_is_familiar():
    """Mutation: `~(score <= threshold)` as `~(score < threshold)` (`score > t` is the rule)."""
    history = trajectories(400, 3, seed=6)
    step = ioda.build(history, detector="iforest", metric="l1", search="kdtree",
                      detector_params={"quantile": 1.0})
    top = history.states[np.argmax(step.detector.decision_scores_)]
    _, ood, info = step.imagine(top)
    assert info["score"][0] == step.detector.threshold_ and not ood[0]


def test_a_familiar_batch_comes_back_as_it_is_with_its_scores(forest_step):
    """Mutations of the early return: its info keys, and projecting when nothing is OOD."""
    X = np.ascontiguousarray(forest_step.history.states[::151] + 1e-4)
    out, ood, info = forest_step.imagine(X)
    assert not ood.any() and out is X  # nothing projected, nothing copied
    np.testing.assert_array_equal(info["score"], forest_step.detector.score(X))
    assert np.isnan(info["distance"]).all() and info["distance"].dtype == np.float64
    assert (info["index"] == -1).all() and info["index"].dtype == np.int64


def test_a_mixed_batch_projects_only_its_ood_rows_through_a_detector_of_its_own(forest_step):
    """Mutations: querying all rows, or none, when the detector does not share the search."""
    history = forest_step.history
    rng = np.random.default_rng(1)
    near = history.states[rng.choice(len(history), 6)] + rng.normal(scale=1e-3, size=(6, 3))
    far = far_states(history, 3, seed=8)
    batch = np.concatenate([near[:3], far[:1], near[3:], far[1:]])
    out, ood, info = forest_step.imagine(batch)
    expected_ood = np.array([False] * 3 + [True] + [False] * 3 + [True, True])
    np.testing.assert_array_equal(ood, expected_ood)
    np.testing.assert_array_equal(out[~ood], batch[~ood])
    truth = np.abs(batch[ood][:, None, :] - history.states[None]).sum(-1)
    np.testing.assert_array_equal(info["index"][ood], truth.argmin(1))
    np.testing.assert_allclose(info["distance"][ood], truth.min(1), rtol=1e-12)
    np.testing.assert_array_equal(out[ood], history.states[info["index"][ood]])
    assert (info["index"][~ood] == -1).all() and np.isnan(info["distance"][~ood]).all()


def test_the_too_far_error_names_the_row(forest_step):
    import warnings

    batch = np.array([[0.0, 0.0, 0.0], [1.7e308, -1.7e308, 1.7e308]])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        with pytest.raises(ioda.IODAError, match=r"^state 1 is too far .* under the kdtree search"):
            forest_step.imagine(batch)


# -- an IODA step from fitted parts, and what it refuses -----------------------------------


@pytest.fixture(scope="module")
def parts(history):
    metric = ioda.create("metric", "l1").fit(history.states)
    return {
        "detector": ioda.create("detector", "iforest").fit(history.states),
        "metric": metric,
        "search": ioda.create("search", "kdtree").fit(history.states, metric),
    }


def test_ioda_takes_fitted_parts_and_their_provenance(history, parts):
    step = ioda.IODA(parts["detector"], parts["search"], history, metric=parts["metric"],
                     search_fallback="faiss->kdtree", cache_hits=["search"])
    assert step.provenance["search_fallback"] == "faiss->kdtree"
    assert step.provenance["cache_hits"] == ["search"] and step.metric is parts["metric"]
    _, ood, _ = step.imagine(far_states(history, 2))
    assert ood.all()


@pytest.mark.parametrize(
    ("part", "message"),
    [
        ("detector", r"the detector iforest is not fitted \(it has no threshold_\)"),
        ("search", "the search kdtree is not fitted"),
        ("metric", "the metric l1 is not fitted"),
    ],
)
def test_ioda_refuses_an_unfitted_part(history, parts, part, message):
    given = dict(parts)
    given[part] = ioda.create(part, given[part].name)
    with pytest.raises(ioda.IODAError, match=message):
        ioda.IODA(given["detector"], given["search"], history, metric=given["metric"])


def test_ioda_refuses_parts_fitted_on_another_dimension(history, parts):
    narrow = ioda.create("detector", "iforest").fit(history.states[:, :3])
    with pytest.raises(ioda.IODAError, match="detector iforest cannot handle states of the "
                                             "history's dimension 4.*expected 3"):
        ioda.IODA(narrow, parts["search"], history)
    metric = ioda.create("metric", "l1").fit(history.states[:, :3])
    search = ioda.create("search", "brute").fit(history.states[:, :3], metric)
    with pytest.raises(ioda.IODAError, match="search brute cannot handle states"):
        ioda.IODA(parts["detector"], search, history)


def test_only_a_declared_ability_shares_the_search(history, parts):
    with pytest.raises(ioda.IODAError, match="iforest does not declare shares_search"):
        ioda.IODA(parts["detector"], parts["search"], history, detector_shares_search=True)
    knn = ioda.create("detector", "knn").fit_with_search(history.states, parts["search"])
    step = ioda.IODA(knn, parts["search"], history, detector_shares_search=True)
    far = far_states(history, 4, seed=8)
    _, _, info = step.imagine(far)
    np.testing.assert_allclose(info["score"], knn.score(far))


def test_the_step_skips_revalidation_only_for_template_methods(parts):
    from ioda_public_plugins import MeanDistance

    from ioda.core.base import takes_check_input

    assert takes_check_input(parts["detector"].score)
    assert takes_check_input(parts["search"].query) and takes_check_input(parts["metric"].embed)
    assert not takes_check_input(MeanDistance().score)


class _Nameless(ioda.Detector):
    """A detector written without a `name`: messages and provenance use its class name."""

    def _fit(self, X):
        self.center_ = X.mean(axis=0)

    def _score(self, X):
        return np.abs(X - self.center_).sum(1)


def test_a_part_without_a_name_is_labelled_by_its_class():
    history = trajectories(300, 2, seed=0)
    metric = ioda.create("metric", "l1").fit(history.states)
    search = ioda.create("search", "kdtree").fit(history.states, metric)
    step = ioda.IODA(_Nameless().fit(history.states), search, history, metric=metric)
    assert step.provenance["detector"] == "_Nameless"
    with pytest.raises(ioda.IODAError, match="the detector _Nameless is not fitted"):
        ioda.IODA(_Nameless(), search, history)


@pytest.fixture(scope="module")
def small_parts():
    """Fitted parts over a 300-state history: (history, metric, brute search, knn)."""
    history = trajectories(300, 2, seed=9)
    metric = ioda.create("metric", "l1").fit(history.states)
    search = ioda.create("search", "brute").fit(history.states, metric)
    knn = ioda.create("detector", "knn").fit_with_search(history.states, search)
    return history, metric, search, knn


def test_an_unfitted_part_is_refused_by_role_and_name(small_parts):
    history, metric, search, knn = small_parts
    with pytest.raises(ioda.IODAError, match=r"^the detector knn is not fitted \(it has no threshold_\); "
                                              r"IODA takes fitted parts \(ioda.build fits them\)$"):
        ioda.IODA(ioda.create("detector", "knn"), search, history)
    with pytest.raises(ioda.IODAError, match=r"^the search kdtree is not fitted; IODA takes fitted "
                                              r"parts \(ioda.build fits them\)$"):
        ioda.IODA(knn, ioda.create("search", "kdtree"), history)
    with pytest.raises(ioda.IODAError, match=r"^the metric l2 is not fitted; IODA"):
        ioda.IODA(knn, search, history, metric=ioda.create("metric", "l2"))


def test_a_detector_whose_fit_failed_midway_is_not_fitted(small_parts):
    """Mutation: the detector judged by scikit-learn's rule (any `_` attribute) instead of
    by `threshold_`: a fit that failed after setting `dim_` leaves such a detector."""
    history, _, search, _ = small_parts
    det = ioda.create("detector", "iforest", n_estimators=0)
    with pytest.raises(ioda.IODAError, match="n_estimators"):
        det.fit(history.states)
    assert hasattr(det, "dim_") and not hasattr(det, "threshold_")
    with pytest.raises(ioda.IODAError, match=r"the detector iforest is not fitted \(it has no threshold_\)"):
        ioda.IODA(det, search, history)


def test_sharing_the_search_needs_a_detector_that_declares_it(small_parts):
    history, _, search, _ = small_parts
    forest = ioda.create("detector", "iforest").fit(history.states)
    with pytest.raises(ioda.IODAError, match=r"^detector iforest does not declare shares_search, so it "
                                              r"cannot score through the projection's search$"):
        ioda.IODA(forest, search, history, detector_shares_search=True)


@pytest.mark.parametrize("k", [1, 300])
def test_k_from_1_to_the_history_size_is_accepted(small_parts, k):
    history, _, search, knn = small_parts
    det = ioda.create("detector", "knn").fit_with_search(history.states, search)
    det.k = k  # the bounds of what the step accepts
    step = ioda.IODA(det, search, history, detector_shares_search=True)
    assert step._k == k


@pytest.mark.parametrize("k", [0, 301, 2.0, np.float64(1.0)])
def test_k_outside_or_not_an_integer_is_refused(small_parts, k):
    history, _, search, _ = small_parts
    det = ioda.create("detector", "knn").fit_with_search(history.states, search)
    det.k = k
    with pytest.raises(ioda.IODAError, match=r"^knn: k \(neighbours among the history's 300 states\) must be "
                                              rf"an integer in \[1, 300\], got {re.escape(repr(k))} \("):
        ioda.IODA(det, search, history, detector_shares_search=True)


class _TwoScores(ioda.Detector):
    """A broken plugin: two scores for one state."""

    name = "two_scores"

    def _fit(self, X):
        pass

    def _score(self, X):
        return np.zeros(2 * len(X))


def test_a_detector_scoring_one_state_as_two_is_refused(small_parts):
    history, _, search, _ = small_parts
    det = _TwoScores(quantile=0.5)
    det.dim_, det.threshold_ = 2, 0.0
    with pytest.raises(ioda.IODAError, match=r"^the detector two_scores scored one state as shape \(2,\), "
                                              r"expected \(1,\)$"):
        ioda.IODA(det, search, history)


def test_a_part_for_another_dimension_is_refused_naming_the_failure(small_parts):
    history, _, search, _ = small_parts
    other = ioda.create("detector", "iforest").fit(trajectories(100, 3, seed=0).states)
    with pytest.raises(ioda.IODAError, match=r"^the detector iforest cannot handle states of the history's "
                                              r"dimension 2: IODAError: states have dimension 2"):
        ioda.IODA(other, search, history)


def test_a_search_for_another_dimension_is_refused_naming_it(small_parts):
    history, _, _, knn = small_parts
    other = trajectories(100, 3, seed=0).states
    search = ioda.create("search", "kdtree").fit(other, ioda.create("metric", "l1").fit(other))
    with pytest.raises(ioda.IODAError, match=r"^the search kdtree cannot handle states of the history's "
                                              r"dimension 2: IODAError: states have dimension 2"):
        ioda.IODA(knn, search, history)


def test_a_search_over_another_history_is_refused(small_parts):
    """Mutations of `0 <= index < len(history)`: the probe's nearest state is index n here."""
    history, metric, _, knn = small_parts
    n = len(history)
    bigger = np.concatenate([history.states[:-1], [[50.0, 50.0]], history.states[-1:]])
    search = ioda.create("search", "brute").fit(bigger, metric)
    assert search.query(history.states[-1:], 1)[1][0, 0] == n
    with pytest.raises(ioda.IODAError, match=rf"^the search brute does not index this history of {n} "
                                              rf"states \(query gave indices \[\[{n}\]\]\)$"):
        ioda.IODA(knn, search, history)


def test_a_probe_whose_nearest_state_is_the_first_is_accepted():
    """Mutation: `0 <= index` as `0 < index` (or `1 <=`)."""
    states = np.array([[0.0, 0.0], [1.0, 2.0], [3.0, 1.0], [0.0, 0.0]])
    history = ioda.History(states)
    metric = ioda.create("metric", "l1").fit(states)
    search = ioda.create("search", "brute").fit(states, metric)
    assert search.query(states[-1:], 1)[1][0, 0] == 0  # a tie, broken toward the first
    det = ioda.create("detector", "iforest").fit(states)
    assert ioda.IODA(det, search, history).search is search


def test_the_step_needs_a_history_of_two_states_or_more():
    """Mutations: `< 2` as `<= 2` or `< 3`; the message's type name."""
    two = ioda.History(np.array([[0.0, 0.0], [1.0, 1.0]]))
    metric = ioda.create("metric", "l1").fit(two.states)
    search = ioda.create("search", "brute").fit(two.states, metric)
    det = ioda.create("detector", "iforest").fit(two.states)
    assert len(ioda.IODA(det, search, two).history) == 2
    with pytest.raises(ioda.IODAError, match="^the history must hold at least 2 states, got 1$"):
        ioda.IODA(det, search, ioda.History(np.zeros((1, 2))))
    with pytest.raises(ioda.IODAError, match="^history must be an ioda.History, got ndarray$"):
        ioda.IODA(det, search, two.states)


# -- the states it takes -------------------------------------------------------------------


def test_single_state_is_a_batch_of_one(history):
    step = ioda.build(history, detector="knn", metric="l1", search="brute")
    imagined, ood, _ = step.imagine(far_states(history, 1)[0])
    assert imagined.shape == (1, 4) and ood.shape == (1,)


@pytest.mark.parametrize(
    ("state", "message"),
    [
        (np.array([0.0, np.nan, 0.0, 0.0]), r"must be finite; row 0 column 1 is nan \(NaN and inf"),
        (np.array([0.0, np.inf, 0.0, 0.0]), "must be finite"),
        (np.zeros(3), "dimension 3, expected 4"),
    ],
)
def test_bad_states_are_refused(history, state, message):
    step = ioda.build(history, detector="knn", metric="l1", search="brute")
    with pytest.raises(ioda.IODAError, match=message):
        step.imagine(state)


def test_a_one_row_history_is_refused():
    with pytest.raises(ioda.IODAError, match="at least 2"):
        ioda.build(ioda.History(np.zeros((1, 2))), detector="iforest", search="brute")


def test_an_unfitted_detector_is_refused():
    det = ioda.create("detector", "iforest")
    with pytest.raises(ioda.NotFittedError, match="IForest is not fitted"):
        det.predict(np.zeros((1, 2)))
