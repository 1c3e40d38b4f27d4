"""Exact search for far OOD states: a tree whose nodes bound their states by box and support function."""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np

from ioda.core.base import Search, Tracker
from ioda.core.errors import IODAError
from ioda.core.hookspecs import hookimpl
from ioda.core.validation import check_fitted, check_int


class HullTree(Search):
    """A tree over the embedded history, each node bounded by its box and support function; exact.

    A state that Deep SVDD flags lies many nearest-neighbour spacings outside D, where
    a k-d tree's boxes are loose: an exact search must open every leaf whose box comes
    closer than the answer. Here each node also keeps, for every sign vector `s` of each
    block of up to 8 embedded coordinates, the largest `s . x` over its states;
    `s . q - max s . x` bounds the distance from `q` to the node, and for a query outside
    the node it is close to the real distance (see
    [`hull_kernels`][ioda.plugins.searches.hull_kernels]). Measured on walks out of D at
    |D| = 1e6, d = 8: a median of 2-3 leaves (at most 19) have a bound below the answer,
    where box bounds alone leave 20-64 (at most 250). At d = 32 the bounds, summed over
    4 blocks, are looser: on random-walk histories a cold query opens a median of 1125
    of the 65 535 nodes and 9 leaves (p99 7384 nodes and 432 leaves) at |D| = 1e6,
    where at |D| = 2e5 a single leaf holds a state within the answer's distance (see
    the Performance page). Answers
    are exact and do not depend on the order of the search (ties go to the lower index
    of D).

    The search declares `tracks`: [`tracker`][ioda.plugins.searches.hull_tree.HullTree.tracker]
    seeds each query with the previous step's answer, which bounds the search from the
    start; the [`IODA`][ioda.core.step.IODA] step uses it for single states.

    Memory: the embedded history (8 bytes a coordinate) plus, per node (about
    `2 |D| / leaf_size` of them), the box and `2**8` float32 values per block of 8
    coordinates: about 150 MB at |D| = 1e6, d = 8, and 560 MB at d = 32. Fitting takes
    about 15 s at |D| = 1e6, d = 8 (one core), plus numba's compilation the first time.

    Args:
        leaf_size: the most states a leaf holds.
    """

    name: ClassVar[str] = "hulltree"
    supported_p: ClassVar[tuple[float, ...]] = (1, 2)
    exact: ClassVar[bool] = True
    tracks: ClassVar[bool] = True

    def __init__(self, leaf_size: int = 32):
        self.leaf_size = leaf_size

    def _build(self, states: np.ndarray) -> None:
        kernels = _kernels()
        check_int("leaf_size", self.leaf_size, low=1, owner=self)
        E = np.ascontiguousarray(self.metric_.embed(states), dtype=np.float64)
        n, m = E.shape
        leaf = int(self.leaf_size)
        capacity = 2 * (2 * n // leaf + 2) + 1
        perm, starts, stops, kids = _split(E, leaf, capacity)
        P = np.ascontiguousarray(E[perm])
        edges = kernels.blocks(m)
        widths = np.diff(edges)
        lo, hi, H, radius = _node_bounds(P, starts, stops, kids, edges, int(self.metric_.p))
        self.points_ = P
        self.ids_ = perm
        self.kids_, self.starts_, self.stops_ = kids, starts, stops
        self.lo_, self.hi_, self.support_, self.radius_ = lo, hi, H, radius
        self.edges_ = edges
        self.inv_sqrt_ = 1.0 / np.sqrt(widths.astype(np.float64))
        self.scale_ = float(np.abs(P).max(axis=0).sum())
        self.depth_ = int(math.ceil(math.log2(max(n, 2)))) + 2

    def _search(self, E: np.ndarray, k: int, seeds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        dist, rows = _kernels().query(
            E, k, seeds, self.points_, self.ids_, self.kids_, self.starts_, self.stops_,
            self.lo_, self.hi_, self.support_, self.edges_, self.inv_sqrt_, self.radius_,
            int(self.metric_.p),
            self.scale_, self.depth_)
        return dist, rows

    def _query(self, X: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        E = np.ascontiguousarray(self._embed_queries(X), dtype=np.float64)
        dist, rows = self._search(E, k, _NO_SEEDS)
        return dist, self.ids_[rows]

    def tracker(self) -> HullTracker:
        """A [`Tracker`][ioda.core.base.Tracker] that seeds each query with the last answer."""
        check_fitted(self, "points_")
        return HullTracker(self)


class HullTracker(Tracker):
    """Queries in control-loop order: each is seeded with the rows the previous one found.

    The previous answer bounds the new one from the start (the state moved little), so
    the search prunes from its first node; the answer is the same as without the seed.
    """

    def __init__(self, search: HullTree):
        self.search = search
        self._seeds = _NO_SEEDS

    def reset(self) -> None:
        """Forget the last answer (a new episode starts elsewhere)."""
        self._seeds = _NO_SEEDS

    def query(self, X: np.ndarray, k: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """`search.query(X, k)` for validated states `X`; a single state is seeded and remembered."""
        s = self.search
        if not 1 <= k <= s.n_:
            raise IODAError(f"k must be between 1 and the history size {s.n_}, got {k}")
        E = np.ascontiguousarray(s._embed_queries(X), dtype=np.float64)
        if len(E) != 1:
            dist, rows = s._search(E, k, _NO_SEEDS)
            return dist, s.ids_[rows]
        dist, rows = s._search(E, k, self._seeds)
        self._seeds = rows[0]
        return dist, s.ids_[rows]


_NO_SEEDS = np.empty(0, dtype=np.int64)
_KERNELS = None


def _kernels():
    """The compiled kernels, imported on first use: registering the plugin loads no numba."""
    global _KERNELS
    if _KERNELS is None:
        from ioda.plugins.searches import hull_kernels

        _KERNELS = hull_kernels
    return _KERNELS


def _split(E: np.ndarray, leaf: int, capacity: int) -> tuple[np.ndarray, ...]:
    """Median splits along each node's principal direction, breadth first.

    Returns `perm` (the rows of `E` in leaf order) and per node `starts`/`stops` (the
    rows of `perm` it holds) and `kids` (the first of its two adjacent children; -1
    at a leaf). Principal directions make rounder nodes than the widest axis a k-d tree
    splits: their support functions then bound far queries more tightly (measured:
    p50 and p90 of walks at |D| = 1e6 fall by about a quarter).
    """
    n = len(E)
    perm = np.arange(n, dtype=np.int64)
    starts = np.empty(capacity, dtype=np.int64)
    stops = np.empty(capacity, dtype=np.int64)
    kids = np.empty(capacity, dtype=np.int64)
    starts[0], stops[0] = 0, n
    count, v = 1, 0
    while v < count:
        a, b = int(starts[v]), int(stops[v])
        if b - a <= leaf:
            kids[v] = -1
            v += 1
            continue
        X = E[perm[a:b]]
        sample = X[:: max(1, len(X) // 4096)]  # evenly spaced: deterministic
        sample = sample - sample.mean(0)
        direction = np.linalg.svd(sample, full_matrices=False)[2][0]
        half = (b - a) // 2
        perm[a:b] = perm[a:b][np.argpartition(X @ direction, half)]
        kids[v] = count
        starts[count], stops[count] = a, a + half
        starts[count + 1], stops[count + 1] = a + half, b
        count += 2
        v += 1
    return perm, starts[:count].copy(), stops[:count].copy(), kids[:count].copy()


def _node_bounds(P: np.ndarray, starts: np.ndarray, stops: np.ndarray, kids: np.ndarray,
                 edges: np.ndarray, p: int) -> tuple[np.ndarray, ...]:
    """Per node: box `(lo, hi)`, support table `(nodes, blocks, 2**8)` (float32, rounded up),
    and the radius (Lp) of a ball around the box centre that holds the node's states."""
    MAX_BLOCK, sign_vectors = _kernels().MAX_BLOCK, _kernels().sign_vectors
    count, m = len(kids), P.shape[1]
    lo = np.empty((count, m))
    hi = np.empty((count, m))
    width = int(np.diff(edges).max())
    H = np.full((count, len(edges) - 1, 1 << min(width, MAX_BLOCK)), -np.inf, dtype=np.float32)
    leaves = np.flatnonzero(kids < 0)
    leaves = leaves[np.argsort(starts[leaves])]  # leaves tile the rows of P in order
    first = starts[leaves]
    lo[leaves] = np.minimum.reduceat(P, first, axis=0)
    hi[leaves] = np.maximum.reduceat(P, first, axis=0)
    radius = np.zeros(count)
    centre = np.repeat((lo[leaves] + hi[leaves]) / 2, stops[leaves] - first, axis=0)
    radius[leaves] = np.maximum.reduceat(np.linalg.norm(P - centre, ord=p, axis=1), first)
    del centre
    for b in range(len(edges) - 1):
        S = sign_vectors(int(edges[b + 1] - edges[b]))
        chunk = max(1, 4_000_000 // (len(S) * 8))  # leaves per chunk: bound the temporary
        for c in range(0, len(leaves), chunk):
            part = leaves[c : c + chunk]
            a, z = starts[part[0]], stops[part[-1]]
            V = P[a:z, edges[b] : edges[b + 1]] @ S.T
            top = np.maximum.reduceat(V, starts[part] - a, axis=0)
            t32 = top.astype(np.float32)
            low = t32 < top  # round up: a bound from a larger support value stays valid
            t32[low] = np.nextafter(t32[low], np.float32(np.inf))
            H[part, b, : len(S)] = t32
    for v in range(count - 1, -1, -1):  # children come after their parent
        c = kids[v]
        if c >= 0:
            np.minimum(lo[c], lo[c + 1], out=lo[v])
            np.maximum(hi[c], hi[c + 1], out=hi[v])
            np.maximum(H[c], H[c + 1], out=H[v])
            mid = (lo[v] + hi[v]) / 2  # the children's balls, seen from this centre
            radius[v] = max(np.linalg.norm(mid - (lo[c] + hi[c]) / 2, ord=p) + radius[c],
                            np.linalg.norm(mid - (lo[c + 1] + hi[c + 1]) / 2, ord=p) + radius[c + 1])
    return lo, hi, H, radius


@hookimpl
def register_searches():
    return [HullTree]
