"""Compiled detector scores equal the libraries' own, to 1e-9 (speed lives in benchmarks/)."""

import numpy as np
import pytest

import ioda
from ioda.core.synthetic import far_states, trajectories


@pytest.fixture(scope="module")
def history():
    return trajectories(4000, 6, steps=80, seed=3)


def queries(history):
    rng = np.random.default_rng(0)
    near = history.states[::13] + rng.normal(scale=0.02, size=(len(history.states[::13]), 6))
    return np.concatenate([near, far_states(history, 40, seed=1), history.states[:50]])


@pytest.mark.parametrize("params", [{}, {"n_estimators": 7, "max_samples": 64}])
def test_iforest_scores_equal_scikit_learns(history, params):
    det = ioda.create("detector", "iforest", **params).fit(history.states)
    Q = queries(history)
    want = -det.forest_.score_samples(det._scaled(Q))
    np.testing.assert_allclose(det.score(Q), want, rtol=0, atol=1e-9)
    np.testing.assert_allclose([det.score(q)[0] for q in Q[:20]], want[:20], rtol=0, atol=1e-9)


def test_forest_kernel_follows_feature_subsets(history):
    from sklearn.ensemble import IsolationForest

    from ioda.plugins.detectors import kernels

    X = history.states
    forest = IsolationForest(n_estimators=20, max_features=0.5, random_state=1).fit(X)
    Q = queries(history)
    got = kernels.forest_scores(Q, np.zeros(6), np.ones(6), 1e6, *kernels.flatten_forest(forest))
    np.testing.assert_allclose(got, -forest.score_samples(Q), rtol=0, atol=1e-9)


@pytest.mark.parametrize("params", [{}, {"n_neighbors": 3, "method": "mean"},
                                    {"method": "median", "metric": "manhattan"}])
def test_pyod_knn_scores_equal_pyods(history, params):
    det = ioda.create("detector", "pyod", params=params or None).fit(history.states)
    assert det.accelerator_ is not None
    Q = queries(history)
    want = det.model_.decision_function(Q)
    np.testing.assert_allclose([det.score(q)[0] for q in Q], want, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(det.score(Q[:60]), want[:60], rtol=1e-9, atol=1e-12)


def test_pyod_models_without_a_compiled_scorer_use_pyod(history):
    det = ioda.create("detector", "pyod", model="PCA").fit(history.states)
    assert det.accelerator_ is None


def test_deep_svdd_one_state_scores_as_in_a_batch(history):
    det = ioda.create("detector", "deep_svdd", epochs=2).fit(history.states)
    Q = queries(history)
    batch = det.score(Q)  # more than 16 rows: the numpy forward pass
    alone = np.array([det.score(q)[0] for q in Q])  # one row: the compiled loop
    np.testing.assert_allclose(alone, batch, rtol=1e-12, atol=1e-12)
