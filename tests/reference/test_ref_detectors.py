"""Every built-in detector against a reference written separately here.

Each reference computes the detector's documented output by another route: the k-th
neighbour distance by sorting every distance of `scipy.spatial.distance.cdist`, the
isolation forest by scikit-learn's own `IsolationForest` fitted on the raw states, Deep
SVDD by a torch forward pass of its weights, the PyOD adapter by the PyOD class fitted
alone, and each threshold by `numpy.quantile` of the scores of D, as
[ioda.core.base.Detector][] documents. The data has correlated axes, an offset, ties
(states on an integer grid, repeated states), and the queries are fresh draws from D's
distribution as well as far states and states of D.
"""

import numpy as np
import pytest
import torch
from scipy.spatial.distance import cdist
from sklearn.ensemble import IsolationForest

import ioda
from ioda.plugins.detectors.deep_svdd import DeepSVDD
from ioda.plugins.detectors.iforest import IForest
from ioda.plugins.detectors.knn import KNN
from ioda.plugins.detectors.pyod_adapter import PyOD

MIX = np.array([[1.0, 0.8, 0.0], [0.0, 0.6, 0.0], [0.3, 0.0, 2.0]])  # correlated axes
OFFSET = np.array([40.0, -5.0, 0.25])

# The built-in detectors this file checks; a new one must be added here with its reference
# (`window`, `action_spread` and `value_gate` are checked once they are registered).
REFERENCED = {"always", "never", "knn", "iforest", "deep_svdd", "pyod", "window", "action_spread",
              "value_gate"}


def draw(n, seed):
    """States of D's distribution: correlated Gaussian axes around an offset."""
    return np.random.default_rng(seed).normal(size=(n, 3)) @ MIX + OFFSET


@pytest.fixture(scope="module")
def history():
    return draw(400, 0)


@pytest.fixture(scope="module")
def queries(history):
    """Fresh draws, far states, and states of D itself."""
    far = OFFSET + np.array([[12.0, 0, 0], [0, -9.0, 0], [6.0, 6.0, 6.0], [-30.0, 1.0, 2.0]])
    return np.concatenate([draw(120, 1), far, history[::40]])


@pytest.fixture(scope="module")
def grid():
    """A history with ties: integer states, some repeated, so many distances are equal."""
    rng = np.random.default_rng(2)
    states = rng.integers(-3, 4, size=(150, 2)).astype(float)
    return np.concatenate([states, states[:30]])


def test_every_built_in_detector_has_a_reference_here():
    built_in = {name for name, cls in ioda.registry("detector").items()
                if cls.__module__.startswith("ioda.plugins.")}
    assert built_in <= REFERENCED, f"no reference for {sorted(built_in - REFERENCED)}"


def kth_distance(queries, states, k, metric="cityblock", **kwargs):
    """The k-th smallest distance from each query to `states`, by sorting them all."""
    return np.sort(cdist(queries, states, metric, **kwargs), axis=1)[:, k - 1]


def leave_one_out(states, k, metric="cityblock", **kwargs):
    """Each state's k-th distance to the other states of D (itself left out once)."""
    d = cdist(states, states, metric, **kwargs)
    np.fill_diagonal(d, np.inf)
    return np.sort(d, axis=1)[:, k - 1]


# -- never and always ----------------------------------------------------------------------


@pytest.mark.parametrize("name, flagged", [("never", False), ("always", True)])
def test_the_baselines_flag_nothing_or_everything(history, queries, name, flagged):
    det = ioda.registry("detector")[name]().fit(history)
    far = np.full((1, 3), 1e12)
    states = np.concatenate([queries, far, history])
    assert (det.predict(states) == flagged).all()
    np.testing.assert_array_equal(det.score(states), np.zeros(len(states)))


# -- knn -----------------------------------------------------------------------------------


@pytest.mark.parametrize("k", [1, 3, 7])
@pytest.mark.parametrize("metric, scipy_metric", [("l1", "cityblock"), ("l2", "euclidean")])
@pytest.mark.parametrize("search", ["kdtree", "brute", "hulltree"])
def test_knn_scores_are_the_kth_sorted_distance(history, queries, k, metric, scipy_metric, search):
    det = KNN(k=k, metric=metric, search=search, quantile=0.9).fit(history)
    np.testing.assert_allclose(det.score(queries), kth_distance(queries, history, k, scipy_metric),
                               rtol=1e-12)
    loo = leave_one_out(history, k, scipy_metric)
    np.testing.assert_allclose(np.sort(det.decision_scores_), np.sort(loo), rtol=1e-12)
    assert det.threshold_ == pytest.approx(np.quantile(loo, 0.9), rel=1e-12)
    np.testing.assert_array_equal(det.predict(queries),
                                  kth_distance(queries, history, k, scipy_metric) > det.threshold_)


@pytest.mark.parametrize("k", [1, 2, 5])
def test_knn_with_ties_and_repeated_states(grid, k):
    """Repeated states of D are each other's neighbours at distance 0, not themselves."""
    det = KNN(k=k, metric="l1", quantile=0.75).fit(grid)
    probe = np.array([[0.0, 0.0], [0.5, 0.5], [3.0, 3.0], [10.0, -10.0], [-3.0, 0.0]])
    np.testing.assert_allclose(det.score(probe), kth_distance(probe, grid, k), rtol=1e-12)
    loo = leave_one_out(grid, k)
    np.testing.assert_allclose(np.sort(det.decision_scores_), np.sort(loo), rtol=1e-12)
    assert det.threshold_ == pytest.approx(np.quantile(loo, 0.75))


def test_knn_calibration_sample_is_scored_against_the_rest_of_d(history):
    """With calibration_size < |D| the scores are a sample of the leave-one-out scores."""
    det = KNN(k=4, calibration_size=50, seed=3, quantile=0.8).fit(history)
    loo = leave_one_out(history, 4)
    scores = det.decision_scores_
    assert len(scores) == 50
    nearest = np.abs(scores[:, None] - loo[None, :]).min(axis=1)
    np.testing.assert_allclose(nearest, 0.0, atol=1e-12)
    assert det.threshold_ == pytest.approx(np.quantile(scores, 0.8))


@pytest.mark.parametrize("metric", ["l1", "l2", "mahalanobis"])
def test_knn_sharing_the_projection_search_scores_under_the_step_metric(history, queries, metric):
    """Built by ioda.build, knn scores under the step's metric (its own is not used)."""
    D = ioda.History(history)
    step = ioda.build(D, detector="knn", metric=metric, search="brute",
                      detector_params={"k": 3, "quantile": 0.95})
    if metric == "mahalanobis":
        cov = np.cov(history, rowvar=False)
        cov += 1e-3 * np.trace(cov) / 3 * np.eye(3)
        kwargs = {"VI": np.linalg.inv(cov)}
    else:
        kwargs = {}
    scipy_metric = {"l1": "cityblock", "l2": "euclidean", "mahalanobis": "mahalanobis"}[metric]
    _, ood, info = step.imagine(queries)
    np.testing.assert_allclose(info["score"], kth_distance(queries, history, 3, scipy_metric, **kwargs),
                               rtol=1e-9)
    loo = leave_one_out(history, 3, scipy_metric, **kwargs)
    assert step.detector.threshold_ == pytest.approx(np.quantile(loo, 0.95), rel=1e-9)


def test_knn_on_selected_axes(history, queries):
    """metric.axes: the score compares only those axes of the states."""
    step = ioda.build(ioda.History(history), detector="knn", metric="l1", search="kdtree",
                      metric_params={"axes": [0, 2]}, detector_params={"k": 2})
    _, _, info = step.imagine(queries)
    np.testing.assert_allclose(info["score"], kth_distance(queries[:, [0, 2]], history[:, [0, 2]], 2),
                               rtol=1e-12)


# -- iforest -------------------------------------------------------------------------------


@pytest.mark.parametrize("n_estimators, max_samples, seed", [(100, 256, 0), (20, 64, 7), (30, 5000, 1)])
def test_iforest_equals_sklearn_fitted_on_the_raw_states(history, queries, n_estimators, max_samples,
                                                         seed):
    """Isolation is invariant to the per-axis scaling ioda applies: the same trees, the same scores."""
    det = IForest(n_estimators=n_estimators, max_samples=max_samples, seed=seed, quantile=0.9)
    det.fit(history)
    ref = IsolationForest(n_estimators=n_estimators, max_samples=min(max_samples, len(history)),
                          random_state=seed).fit(history)
    np.testing.assert_allclose(det.score(queries), -ref.score_samples(queries), atol=1e-12)
    np.testing.assert_allclose(det.decision_scores_, -ref.score_samples(history), atol=1e-12)
    assert det.threshold_ == pytest.approx(np.quantile(-ref.score_samples(history), 0.9))


def test_iforest_on_a_history_with_ties(grid):
    det = IForest(n_estimators=40, seed=2).fit(grid)
    ref = IsolationForest(n_estimators=40, max_samples=min(256, len(grid)), random_state=2).fit(grid)
    probe = np.concatenate([grid[:20], [[0.5, 0.5], [9.0, 0.0]]])
    np.testing.assert_allclose(det.score(probe), -ref.score_samples(probe), atol=1e-12)


# -- deep_svdd -----------------------------------------------------------------------------


def torch_svdd_scores(det, X):
    """||phi((x - mean) / scale) - c||^2 with phi rebuilt in torch from the fitted weights."""
    layers = []
    for i, W in enumerate(det.weights_):
        linear = torch.nn.Linear(W.shape[0], W.shape[1], bias=False).double()
        linear.weight.data = torch.as_tensor(W.T.copy())
        layers.append(linear)
        if i < len(det.weights_) - 1:
            layers.append(torch.nn.LeakyReLU(0.1))
    net = torch.nn.Sequential(*layers)
    Z = torch.as_tensor((X - det.mean_) / det.scale_)
    with torch.no_grad():
        return ((net(Z) - torch.as_tensor(det.center_)) ** 2).sum(1).numpy()


@pytest.mark.parametrize("hidden_dims", [(16,), (32, 8), (8, 8, 4)])
def test_deep_svdd_scores_are_a_torch_forward_pass_of_its_weights(history, queries, hidden_dims):
    det = DeepSVDD(hidden_dims=hidden_dims, epochs=3, quantile=0.9, seed=1).fit(history)
    assert [W.shape[1] for W in det.weights_] == list(hidden_dims)
    assert (np.abs(det.center_) >= 0.1).all()  # near-zero coordinates of c pushed to +-eps
    np.testing.assert_allclose(det.mean_, history.mean(0), rtol=1e-12)
    np.testing.assert_allclose(det.scale_, history.std(0) + 1e-8, rtol=1e-12)
    ref = torch_svdd_scores(det, queries)
    np.testing.assert_allclose(det.score(queries), ref, rtol=1e-9)  # a batch: the numpy pass
    np.testing.assert_allclose([det.score(q)[0] for q in queries[:8]], ref[:8], rtol=1e-9)  # compiled
    on_d = torch_svdd_scores(det, history)
    np.testing.assert_allclose(det.decision_scores_, on_d, rtol=1e-9)
    assert det.threshold_ == pytest.approx(np.quantile(on_d, 0.9), rel=1e-9)


def test_deep_svdd_saved_and_loaded_scores_as_its_torch_forward_pass(history, queries, tmp_path):
    det = DeepSVDD(hidden_dims=(8, 4), epochs=2, batch_size=64, lr=3e-3, seed=4).fit(history)
    assert len(det.losses_) == 2
    loaded = DeepSVDD.load(det.save(tmp_path / "svdd.npz"))
    np.testing.assert_allclose(loaded.score(queries), torch_svdd_scores(det, queries), rtol=1e-9)
    assert loaded.threshold_ == det.threshold_
    again = DeepSVDD(hidden_dims=(8, 4), epochs=2, batch_size=64, lr=3e-3, seed=4).fit(history)
    np.testing.assert_array_equal(again.score(queries), det.score(queries))  # seeded


def test_deep_svdd_center_is_the_mean_embedding_of_d_with_near_zero_coordinates_pushed(history):
    """c: the mean embedding of D under the initial weights (an lr of 1e-12 keeps them), each
    coordinate within eps = 0.1 of 0 moved to +-0.1 by its sign, every other one as it is."""
    det = DeepSVDD(hidden_dims=(32, 8), epochs=1, lr=1e-12, seed=1).fit(history)
    layers = []
    for i, W in enumerate(det.weights_):
        linear = torch.nn.Linear(*W.shape, bias=False).double()
        linear.weight.data = torch.as_tensor(W.T.copy())
        layers += [linear, torch.nn.LeakyReLU(0.1)] if i < len(det.weights_) - 1 else [linear]
    with torch.no_grad():
        mean = torch.nn.Sequential(*layers)(torch.as_tensor((history - det.mean_) / det.scale_)).mean(0)
    expected = [m if abs(m) >= 0.1 else (0.1 if m >= 0 else -0.1) for m in mean.numpy()]
    assert any(abs(m) >= 0.1 for m in mean.numpy())  # the data exercises both cases
    np.testing.assert_allclose(det.center_, expected, rtol=1e-5, atol=1e-6)


def test_deep_svdd_training_pulls_d_toward_the_center(history):
    """The objective falls, and D scores lower than far states under the trained weights."""
    det = DeepSVDD(hidden_dims=(16, 8), epochs=8, seed=0).fit(history)
    assert det.losses_[-1] < det.losses_[0]
    far = OFFSET + 15 * np.eye(3)
    assert torch_svdd_scores(det, far).min() > np.median(torch_svdd_scores(det, history))


# -- pyod ------------------------------------------------------------------------------------


@pytest.mark.parametrize("method", ["largest", "mean", "median"])
@pytest.mark.parametrize("p, scipy_metric", [(1, "cityblock"), (2, "euclidean")])
def test_pyod_knn_is_the_sorted_neighbour_distances(history, queries, method, p, scipy_metric):
    """PyOD's KNN: the k-th (largest), mean or median of the k nearest distances to D."""
    k = 4
    det = PyOD(model="KNN", params={"n_neighbors": k, "method": method, "p": p}, quantile=0.85)
    det.fit(history)
    near = np.sort(cdist(queries, history, scipy_metric), axis=1)[:, :k]
    reduce = {"largest": lambda d: d[:, -1], "mean": lambda d: d.mean(1),
              "median": lambda d: np.median(d, axis=1)}[method]
    np.testing.assert_allclose(det.score(queries), reduce(near), rtol=1e-9)  # a batch: PyOD's
    np.testing.assert_allclose(det.score(queries[:60]), reduce(near)[:60], rtol=1e-9)  # compiled
    d = cdist(history, history, scipy_metric)
    np.fill_diagonal(d, np.inf)
    loo = reduce(np.sort(d, axis=1)[:, :k])
    np.testing.assert_allclose(det.decision_scores_, loo, rtol=1e-9)
    assert det.threshold_ == pytest.approx(np.quantile(loo, 0.85), rel=1e-9)


@pytest.mark.parametrize("model, params", [("PCA", {}), ("GMM", {"n_components": 3}),
                                           ("LOF", {"n_neighbors": 9}), ("KDE", {}),
                                           ("IForest", {"n_estimators": 30})])
def test_pyod_models_equal_the_pyod_class_fitted_alone(history, queries, model, params):
    import importlib

    module = {"PCA": "pca", "GMM": "gmm", "LOF": "lof", "KDE": "kde", "IForest": "iforest"}[model]
    cls = getattr(importlib.import_module(f"pyod.models.{module}"), model)
    extra = {"random_state": 5} if model in ("PCA", "IForest", "GMM") else {}
    ref = cls(**params, **extra).fit(history)
    det = PyOD(model=model, params=params, seed=5, quantile=0.9).fit(history)
    np.testing.assert_allclose(det.score(queries), ref.decision_function(queries), rtol=1e-9)
    np.testing.assert_allclose(det.decision_scores_, ref.decision_scores_, rtol=1e-9)
    assert det.threshold_ == pytest.approx(np.quantile(ref.decision_scores_, 0.9), rel=1e-9)


@pytest.mark.parametrize("model", ["ECOD", "COPOD"])
def test_pyod_batch_models_score_each_state_against_d_alone(history, queries, model):
    """Issue 24: ECOD and COPOD served per state, equal to PyOD's score of that one state.

    PyOD's own `decision_function` of one state refits the empirical CDFs on D and that
    state; a batch must give each state that same score (not one against the batch).
    """
    import importlib

    cls = getattr(importlib.import_module(f"pyod.models.{model.lower()}"), model)
    ref = cls().fit(history)
    probe = queries[::9]
    alone = np.array([ref.decision_function(x[None])[0] for x in probe])
    try:
        det = PyOD(model=model, quantile=0.9).fit(history)
    except ioda.IODAError as exc:
        pytest.xfail(f"the adapter refuses {model} today ({str(exc)[:60]}...)")
    np.testing.assert_allclose(det.score(probe), alone, rtol=1e-9)
    np.testing.assert_allclose([det.score(x)[0] for x in probe[:3]], alone[:3], rtol=1e-9)


# -- window ----------------------------------------------------------------------------------


def window_reference(inner_scores, w, aggregate, center, scale, drift):
    """The documented aggregate at each step t of an episode, over steps t-w+1..t, in loops."""
    out = []
    for t in range(len(inner_scores)):
        window = list(inner_scores[max(0, t - w + 1): t + 1])
        if aggregate == "max":
            out.append(max(window))
        elif aggregate == "mean":
            out.append(sum(window) / len(window))
        else:  # one-sided CUSUM restarted w steps back: the largest sum of the latest steps
            z = [(s - center) / scale - drift for s in window]
            out.append(max(0.0, max(sum(z[j:]) for j in range(len(z)))))
    return np.array(out)


@pytest.fixture(scope="module")
def window_cls():
    cls = ioda.registry("detector").get("window")
    if cls is None:
        pytest.skip("the window detector is not registered (issue 23 adds it)")
    return cls


@pytest.mark.parametrize("w, aggregate", [(1, "max"), (4, "max"), (3, "mean"), (5, "cusum"), (1, "cusum")])
def test_window_aggregates_the_last_w_inner_scores(history, window_cls, w, aggregate):
    episodes = np.repeat(np.arange(8), 50)
    D = ioda.History(history, episodes)
    det = window_cls(inner="knn", inner_params={"k": 2}, w=w, aggregate=aggregate, drift=0.3,
                     quantile=0.9).fit_history(D)
    inner = KNN(k=2).fit(history)
    base = inner.decision_scores_  # knn's own leave-self-out scores of D, in D's order
    center = float(np.median(base))
    scale = float(np.median(np.abs(base - center))) or float(np.std(base)) or 1.0
    on_d = np.concatenate([window_reference(base[episodes == e], w, aggregate, center, scale, 0.3)
                           for e in range(8)])
    np.testing.assert_allclose(det.decision_scores_, on_d, rtol=1e-9, atol=1e-12)
    assert det.threshold_ == pytest.approx(np.quantile(on_d, 0.9), rel=1e-9)
    walk = np.concatenate([draw(6, 3), OFFSET + 10.0 * np.ones((4, 3)), draw(5, 4)])
    det.reset()
    expected = window_reference(kth_distance(walk, history, 2), w, aggregate, center, scale, 0.3)
    got = np.concatenate([det.score_next(walk[:7]), det.score_next(walk[7:])])  # one episode
    np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-12)
    det.reset()  # a new episode: the window starts empty
    fresh = window_reference(kth_distance(walk[7:], history, 2), w, aggregate, center, scale, 0.3)
    np.testing.assert_allclose(det.score_next(walk[7:]), fresh, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("c, b", [(1e-200, 0.0), (1e200, 0.0), (1.0, 1e8), (1e-3, -1e6)])
def test_iforest_is_invariant_to_scaling_and_shifting_the_states(history, queries, c, b):
    """As the class docstring says: scikit-learn's float32 trees could not tell 1e8 + 1 from
    1e8 nor hold 1e200; ioda's scores are those of the unscaled states."""
    ref = IsolationForest(n_estimators=30, max_samples=256, random_state=0).fit(history)
    det = IForest(n_estimators=30, seed=0).fit(history * c + b)
    inside = np.abs(queries - OFFSET).max(1) < 8  # beyond D's range a clipped split changes nothing
    np.testing.assert_allclose(det.score(queries[inside] * c + b), -ref.score_samples(queries[inside]),
                               atol=1e-9)


@pytest.mark.parametrize("c", [1e-150, 1e150])
def test_knn_scales_with_the_states(history, queries, c):
    """An L1 distance is homogeneous: states scaled by c score c times as far."""
    det = KNN(k=3).fit(history * c)
    np.testing.assert_allclose(det.score(queries * c), c * kth_distance(queries, history, 3), rtol=1e-9)


@pytest.mark.parametrize("params, scipy_metric", [({"metric": "manhattan"}, "cityblock"),
                                                  ({"metric": "l2"}, "euclidean"),
                                                  ({"metric": "cityblock"}, "cityblock"),
                                                  ({"metric": "chebyshev"}, "chebyshev"),
                                                  ({"p": 3}, "minkowski")])
def test_pyod_knn_under_each_named_metric(history, queries, params, scipy_metric):
    """The compiled scorer serves L1 and L2 by any of their names; other norms go to PyOD."""
    det = PyOD(model="KNN", params={"n_neighbors": 3, **params}).fit(history)
    kwargs = {"p": 3} if scipy_metric == "minkowski" else {}
    expected = kth_distance(queries, history, 3, scipy_metric, **kwargs)
    np.testing.assert_allclose(det.score(queries[:50]), expected[:50], rtol=1e-9)
    np.testing.assert_allclose(det.score(queries), expected, rtol=1e-9)


# -- action_spread -------------------------------------------------------------------------


def bent_policy(states):
    """A policy with two action axes, steep where the first state axis passes 43."""
    states = np.asarray(states, dtype=np.float64)
    return np.column_stack([np.tanh(3.0 * (states[:, 0] - 43.0)), 0.1 * states[:, 1] * states[:, 2]])


def spread_reference(policy, states, history, n_samples, noise, axes, seed):
    """Per state, in loops: the population standard deviation of each chosen action axis over
    n_samples copies of the state moved by seeded N(0, (noise * std of D's axis)^2) draws,
    then their mean. A constant axis of D moves by `noise` itself."""
    import statistics

    spread = [statistics.pstdev(column) or 1.0 for column in history.T]
    draws = np.random.default_rng(seed).standard_normal((n_samples, history.shape[1]))
    out = []
    for s in states:
        copies = [[s[a] + draws[j, a] * noise * spread[a] for a in range(len(s))]
                  for j in range(n_samples)]
        actions = policy(np.array(copies))
        chosen = range(actions.shape[1]) if axes is None else axes
        out.append(sum(statistics.pstdev(actions[:, a]) for a in chosen) / len(chosen))
    return np.array(out)


@pytest.fixture(scope="module")
def action_spread_cls():
    cls = ioda.registry("detector").get("action_spread")
    if cls is None:
        pytest.skip("the action_spread detector is not registered")
    return cls


@pytest.mark.parametrize("n_samples, noise, axes, quantile, seed",
                         [(8, 0.05, None, 0.99, 0), (3, 0.5, (1,), 0.7, 4), (16, 0.2, (1, 0), 0.5, 9)])
def test_action_spread_is_the_spread_of_perturbed_actions(history, queries, action_spread_cls,
                                                          n_samples, noise, axes, quantile, seed):
    D = np.column_stack([history[:, :2], np.full(len(history), 0.25)])  # a constant axis
    Q = np.column_stack([queries[:, :2], queries[:, 2]])
    det = action_spread_cls(n_samples=n_samples, noise=noise, axes=axes, quantile=quantile,
                            seed=seed).fit_history(ioda.History(D), bent_policy)
    on_d = spread_reference(bent_policy, D, D, n_samples, noise, axes, seed)
    np.testing.assert_allclose(det.decision_scores_, on_d, rtol=1e-9, atol=1e-15)
    assert det.threshold_ == pytest.approx(np.quantile(on_d, quantile), rel=1e-9)
    expected = spread_reference(bent_policy, Q, D, n_samples, noise, axes, seed)
    np.testing.assert_allclose(det.score(Q), expected, rtol=1e-9, atol=1e-15)
    np.testing.assert_array_equal(det.predict(Q), expected > det.threshold_)


def test_action_spread_through_build_uses_the_policy_handed_over(history, action_spread_cls):
    step = ioda.build(ioda.History(history), "action_spread", "l1", "brute", policy=bent_policy,
                      detector_params={"n_samples": 4, "seed": 2})
    probe = history[:5] + [[3.0, 0.0, 0.0]]
    np.testing.assert_allclose(step.detector.score(probe),
                               spread_reference(bent_policy, probe, history, 4, 0.05, None, 2),
                               rtol=1e-9, atol=1e-15)


# -- value_gate ----------------------------------------------------------------------------


def gate_critic(states, actions):
    """Q(s, a): actions near (tanh of the first axis' offset, 0) are worth more, by state."""
    target = np.column_stack([np.tanh(states[:, 0] - 40.0), np.zeros(len(states))])
    return -np.square(actions - target).sum(axis=1) * (1.0 + np.abs(states[:, 1]))


def gate_reference(Q, history, k, metric, margin, quantile):
    """The inner kNN's score, kept where the critic's gain from the nearest state of D exceeds
    `margin`, else lowered to the threshold; the threshold is knn's on D (leave-one-out)."""
    inner = kth_distance(Q, history, k, metric)
    threshold = float(np.quantile(leave_one_out(history, k, metric), quantile))
    nearest = history[np.argmin(cdist(Q, history, metric), axis=1)]
    gain = gate_critic(Q, bent_policy(nearest)) - gate_critic(Q, bent_policy(Q))
    scores = [s if g > margin else min(s, threshold) for s, g in zip(inner, gain, strict=True)]
    return np.array(scores), threshold, gain


@pytest.fixture(scope="module")
def value_gate_cls():
    cls = ioda.registry("detector").get("value_gate")
    if cls is None:
        pytest.skip("the value_gate detector is not registered")
    return cls


@pytest.mark.parametrize("k, metric, scipy_metric, margin, quantile",
                         [(1, "l1", "cityblock", 0.0, 0.9), (3, "l2", "euclidean", 0.05, 0.6),
                          (2, "l1", "cityblock", -5.0, 0.99)])
def test_value_gate_keeps_the_inner_flag_only_where_the_critic_gains(history, queries, value_gate_cls,
                                                                     k, metric, scipy_metric,
                                                                     margin, quantile):
    det = value_gate_cls(inner="knn", inner_params={"k": k, "metric": metric}, critic=gate_critic,
                         margin=margin, metric=metric, quantile=quantile,
                         policy=bent_policy).fit(history)
    expected, threshold, gain = gate_reference(queries, history, k, scipy_metric, margin, quantile)
    assert det.threshold_ == pytest.approx(threshold, rel=1e-12)
    np.testing.assert_allclose(det.gain(queries), gain, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(det.score(queries), expected, rtol=1e-9, atol=1e-12)
    flagged = det.predict(queries)
    np.testing.assert_array_equal(flagged, expected > threshold)
    inner_flags = kth_distance(queries, history, k, scipy_metric) > threshold
    assert (inner_flags & (gain > margin)).any() and (inner_flags & ~(gain > margin)).any(), \
        "the data must have flagged states the gate keeps and ones it declines"
    np.testing.assert_array_equal(flagged, inner_flags & (gain > margin))
