"""Every built-in search against brute-force `argmin`/`sort` of `scipy.spatial.distance.cdist`.

The reference sorts every distance from a query to D, under the metric written out
with scipy (cityblock, euclidean, mahalanobis with the inverse covariance, or the L2 of
an embedding for the learned metric). An exact search must return the k smallest
distances, nearest first, and indices of D that are at those distances (with ties any
of the tied states will do, except for `hulltree`, which promises the lowest index).
Queries are fresh draws, far states, states of D, and points on a grid with ties; k
runs from 1 to |D|.
"""

import numpy as np
import pytest
from scipy.spatial.distance import cdist

import ioda
from ioda.core.base import Metric
from ioda.plugins.metrics.learned import Learned

REFERENCED = {"brute", "kdtree", "hulltree", "faiss"}
EXACT = [("brute", {}), ("brute", {"chunk_elements": 64}), ("kdtree", {}), ("kdtree", {"leafsize": 1}),
         ("hulltree", {}), ("hulltree", {"leaf_size": 3}), ("faiss", {"index": "flat"})]
RTOL = {"faiss": 1e-5}  # faiss compares in float32: relative to the distance,
ATOL = {"faiss": 1e-5}  # and to the coordinates (about 1 to 30 here) near a distance of 0


def draw(n, dim, seed):
    rng = np.random.default_rng(seed)
    mix = np.eye(dim) + 0.7 * np.tri(dim, k=-1)[::-1] / dim  # correlated axes
    return rng.normal(size=(n, dim)) @ mix + np.arange(dim)


@pytest.fixture(scope="module", params=[3, 10], ids=["d3", "d10"])
def data(request):
    """A history and its queries (fresh, far, of D) in 3 and in 10 dimensions (two hull blocks)."""
    dim = request.param
    D = draw(300, dim, 0)
    far = np.arange(dim) + 25.0 * np.eye(dim)[:3]
    Q = np.concatenate([draw(40, dim, 1), far, D[::50], D[::60] + 1e-9])
    return D, Q


def test_every_built_in_search_has_a_reference_here():
    built_in = {name for name, cls in ioda.registry("search").items()
                if cls.__module__.startswith("ioda.plugins.")}
    assert built_in <= REFERENCED, f"no reference for {sorted(built_in - REFERENCED)}"


def reference_distances(name, D, Q, **params):
    """cdist under the metric `name`, fitted as documented on D."""
    if name == "l1":
        axes = params.get("axes")
        cols = slice(None) if axes is None else axes
        return cdist(Q[:, cols], D[:, cols], "cityblock")
    if name == "l2":
        return cdist(Q, D, "euclidean")
    if name == "mahalanobis":
        S = np.cov(D, rowvar=False)
        S += 1e-3 * np.trace(S) / len(S) * np.eye(len(S))
        return cdist(Q, D, "mahalanobis", VI=np.linalg.inv(S))
    raise ValueError(name)


def check_answer(search_name, dist, idx, full, k, lowest_on_ties=False):
    """`(dist, idx)` of a query batch against the full distance matrix `full` (n, |D|)."""
    rtol, atol = RTOL.get(search_name, 1e-9), ATOL.get(search_name, 1e-9)
    assert dist.shape == idx.shape == (len(full), k)
    expected = np.sort(full, axis=1)[:, :k]
    np.testing.assert_allclose(dist, expected, rtol=rtol, atol=atol)
    np.testing.assert_allclose(np.take_along_axis(full, idx, axis=1), expected, rtol=rtol, atol=atol)
    assert all(len(set(row)) == k for row in idx.tolist()), "a state of D returned twice"
    if lowest_on_ties:
        first = np.argmin(full, axis=1)  # argmin: the lowest index among the tied
        np.testing.assert_array_equal(idx[:, 0], first)


@pytest.mark.parametrize("search, params", EXACT, ids=lambda v: str(v) if v else "")
@pytest.mark.parametrize("metric, metric_params", [("l1", {}), ("l2", {}), ("mahalanobis", {}),
                                                   ("l1", {"axes": [0, 2]})])
@pytest.mark.parametrize("k", [1, 4])
def test_exact_searches_return_the_k_smallest_cdist_distances(data, search, params, metric,
                                                              metric_params, k):
    D, Q = data
    m = ioda.create("metric", metric, **metric_params).fit(D)
    s = ioda.create("search", search, **params).fit(D, m)
    assert type(s).exact if search != "faiss" else s.exact
    dist, idx = s.query(Q, k)
    check_answer(search, dist, idx, reference_distances(metric, D, Q, **metric_params), k)
    one_dist, one_idx = s.query(Q[0], k)  # a single state
    np.testing.assert_array_equal(one_idx, idx[:1])


@pytest.mark.parametrize("search, params", EXACT, ids=lambda v: str(v) if v else "")
def test_k_up_to_the_whole_history(search, params):
    D = draw(25, 3, 3)
    Q = draw(6, 3, 4)
    s = ioda.create("search", search, **params).fit(D, ioda.create("metric", "l2").fit(D))
    for k in (2, 24, 25):
        dist, idx = s.query(Q, k)
        check_answer(search, dist, idx, cdist(Q, D), k)
    with pytest.raises(ioda.IODAError, match="k must be between 1 and the history size 25, got 26"):
        s.query(Q, 26)


@pytest.fixture(scope="module")
def grid():
    """A history with ties: integer states, each repeated, queried at grid points and midpoints."""
    rng = np.random.default_rng(5)
    D = rng.integers(-4, 5, size=(120, 2)).astype(float)
    D = np.concatenate([D, D[:40]])
    Q = np.array([[0.0, 0.0], [0.5, 0.5], [4.0, 4.0], [-10.0, 0.0], [2.5, -1.0], [0.5, 0.0]])
    return D, Q


@pytest.mark.parametrize("search, params", EXACT, ids=lambda v: str(v) if v else "")
@pytest.mark.parametrize("metric, scipy_metric", [("l1", "cityblock"), ("l2", "euclidean")])
def test_ties_are_answered_with_tied_states(grid, search, params, metric, scipy_metric):
    D, Q = grid
    s = ioda.create("search", search, **params).fit(D, ioda.create("metric", metric).fit(D))
    for k in (1, 3, 9):
        dist, idx = s.query(Q, k)
        check_answer(search, dist, idx, cdist(Q, D, scipy_metric), k,
                     lowest_on_ties=search == "hulltree")


@pytest.fixture(scope="module")
def learned():
    D = draw(200, 4, 6)
    return D, Learned(hidden_dims=(8,), embed_dim=3, epochs=2, batch_size=32, seed=1).fit(D)


@pytest.mark.parametrize("search, params", EXACT, ids=lambda v: str(v) if v else "")
def test_searches_under_the_learned_metric_index_its_embedding(learned, search, params):
    D, m = learned
    Q = np.concatenate([draw(20, 4, 7), D[:5] + 30.0])
    s = ioda.create("search", search, **params).fit(D, m)
    # The embedding's own reference is in test_ref_metrics.py; here: its L2, by cdist.
    full = cdist(m.embed(Q), m.embed(D))
    check_answer(search, *s.query(Q, 3), full, 3)


def test_the_hulltree_tracker_answers_a_walk_as_cdist_does():
    D = draw(400, 6, 8)
    s = ioda.create("search", "hulltree").fit(D, ioda.create("metric", "l1").fit(D))
    tracker = s.tracker()
    walk = D[17] + np.cumsum(np.random.default_rng(9).normal(scale=0.4, size=(60, 6)), axis=0)
    walk[30:] += 20.0  # a jump out of D mid-walk
    for state in walk:
        dist, idx = tracker.query(state[None], 2)
        check_answer("hulltree", dist, idx, cdist(state[None], D, "cityblock"), 2, lowest_on_ties=True)
    tracker.reset()
    check_answer("hulltree", *tracker.query(walk[:7], 3), cdist(walk[:7], D, "cityblock"), 3)


def test_faiss_hnsw_returns_true_distances_and_its_recall_is_measured():
    """Approximate: each answer is a real state at its real distance, never below the exact one."""
    D = draw(500, 5, 10)
    Q = draw(100, 5, 11)
    m = ioda.create("metric", "l2").fit(D)
    s = ioda.create("search", "faiss", index="hnsw", m=8, ef_search=16).fit(D, m)
    assert not s.exact and 0.0 <= s.recall_ <= 1.0
    dist, idx = s.query(Q, 3)
    full = cdist(Q, D)
    np.testing.assert_allclose(np.take_along_axis(full, idx, axis=1), dist, rtol=1e-5, atol=1e-9)
    assert (dist[:, 0] >= full.min(axis=1) * (1 - 1e-5)).all()
    assert (np.diff(dist, axis=1) >= -1e-6).all()
    found = np.isclose(dist[:, 0], full.min(axis=1), rtol=1e-5)
    assert found.mean() >= 0.9, f"recall@1 {found.mean():.2f} on fresh queries"


class Chebyshev(Metric):
    """A metric with only `pairwise` (no embedding): max_i |x_i - y_i|, written with numpy."""

    name = "chebyshev_test"
    p = None

    def pairwise(self, X, Y):
        X, Y = np.atleast_2d(X), np.atleast_2d(Y)
        return np.abs(X[:, None, :] - Y[None, :, :]).max(-1)


def test_brute_serves_a_pairwise_metric_as_cdist_does(data):
    D, Q = data
    s = ioda.create("search", "brute", chunk_elements=500).fit(D, Chebyshev().fit(D))
    for k in (1, 5):
        check_answer("brute", *s.query(Q, k), cdist(Q, D, "chebyshev"), k)


@pytest.mark.parametrize("search, params", EXACT, ids=lambda v: str(v) if v else "")
@pytest.mark.parametrize("c, b", [(1e-30, 0.0), (1e39, 0.0), (1e150, 0.0), (1.0, 1e8), (2.0**-600, 0.0)])
def test_exact_searches_on_scaled_and_shifted_states(search, params, c, b):
    """States near 1e8, 1e39 or 1e-30 (faiss's docstring): the neighbours of the unscaled ones,
    at c times their distance."""
    D = draw(200, 3, 12)
    Q = np.concatenate([draw(20, 3, 13), D[:3] + 9.0])
    s = ioda.create("search", search, **params).fit(D * c + b, ioda.create("metric", "l1").fit(D * c + b))
    dist, idx = s.query(Q * c + b, 2)
    full = cdist(Q * c + b, D * c + b, "cityblock")  # the shifted states, as float64 holds them
    check_answer(search, dist / c, idx, full / c, 2)


class L3(Metric):
    """The L3 norm of the states themselves: an embedding metric only brute force serves."""

    name = "l3_test"
    p = 3

    def _embed(self, X):
        return X


def test_brute_serves_another_p_norm_as_cdist_does(data):
    D, Q = data
    s = ioda.create("search", "brute").fit(D, L3().fit(D))
    for k in (1, 4):
        check_answer("brute", *s.query(Q, k), cdist(Q, D, "minkowski", p=3), k)
