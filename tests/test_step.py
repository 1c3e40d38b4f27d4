"""The IODA step (Algorithm 1): unchanged in distribution, nearest state of D outside it."""

import numpy as np
import pytest

import ioda
from ioda.core.synthetic import far_states, trajectories


@pytest.fixture(scope="module")
def history():
    return trajectories(2000, 4, steps=50, seed=1)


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
        "detector_shares_search": False, "cache_hits": [],
    }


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


def test_search_that_cannot_serve_a_metric_says_so(history):
    metric = _PairwiseOnly().fit(history.states)
    with pytest.raises(ioda.IODAError, match="'kdtree' cannot serve metric 'chebyshev_pairwise'"):
        ioda.create("search", "kdtree").fit(history.states, metric)
    brute = ioda.create("search", "brute").fit(history.states, metric)
    d, _ = brute.query(history.states[:3] + 0.01)
    assert d.shape == (3, 1)


class _PairwiseOnly(ioda.Metric):
    """Chebyshev distance with no embedding: only brute force can serve it."""

    name = "chebyshev_pairwise"

    def pairwise(self, X, Y):
        return np.abs(np.asarray(X)[:, None] - np.asarray(Y)[None]).max(-1)


@pytest.fixture
def pairwise_metric():
    import types

    from ioda.core.plugins import get_plugin_manager

    module = types.SimpleNamespace(register_metrics=ioda.hookimpl(lambda: [_PairwiseOnly]))
    get_plugin_manager().register(module, name="pairwise_only")
    yield
    get_plugin_manager().unregister(module)


def test_build_falls_back_to_brute_force_visibly(history, pairwise_metric, caplog):
    step = ioda.build(history, detector="knn", metric="chebyshev_pairwise", search="faiss")
    assert step.search_fallback == "faiss->brute"
    assert step.search.name == "brute"
    assert "cannot serve metric 'chebyshev_pairwise'" in caplog.text
    far = far_states(history, 3, seed=4)
    _, ood, info = step.imagine(far)
    truth = np.abs(far[:, None, :] - history.states[None]).max(-1).min(1)
    np.testing.assert_allclose(info["distance"], truth)


def test_build_can_refuse_an_incompatible_pair(history, pairwise_metric):
    with pytest.raises(ioda.IODAError, match="'kdtree' cannot serve metric 'chebyshev_pairwise'"):
        ioda.build(history, detector="iforest", metric="chebyshev_pairwise", search="kdtree",
                   on_incompatible="error")


def test_native_pairs_do_not_fall_back(history):
    assert ioda.build(history, detector="iforest", metric="l2", search="kdtree").search_fallback is None


def test_l1_over_chosen_axes_ignores_the_others(history):
    step = ioda.build(history, detector="knn", metric="l1", search="kdtree",
                      metric_params={"axes": [0, 1]})
    far = far_states(history, 5, seed=7)
    _, _, info = step.imagine(far)
    truth = np.abs(far[:, None, :2] - history.states[None, :, :2]).sum(-1).min(1)
    np.testing.assert_allclose(info["distance"], truth, rtol=1e-9)


@pytest.mark.parametrize("axes", [[4], [0, 0], []])
def test_bad_metric_axes_are_refused(history, axes):
    with pytest.raises(ioda.IODAError, match=r"axes must be a list of .*distinct integers in \[0, 3\]"):
        ioda.create("metric", "l1", axes=axes).fit(history.states)
