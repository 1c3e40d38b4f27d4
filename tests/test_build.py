"""ioda.build: the metric and search it pairs, and the visible fallback to brute force."""

import numpy as np
import pytest

import ioda
from ioda.core.synthetic import far_states, trajectories


@pytest.fixture(scope="module")
def history():
    return trajectories(2000, 4, steps=50, seed=1)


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
