"""faiss search: exact flat or approximate HNSW, for L1 and L2 norms of an embedding."""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path
from typing import ClassVar

import faiss
import numpy as np

from ioda.core.base import Metric, Search
from ioda.core.errors import IODAError
from ioda.core.files import atomic_write, read_npz
from ioda.core.hookspecs import hookimpl
from ioda.core.numerics import check_span
from ioda.core.validation import check_fitted, check_int, check_seed, check_str

_INDEXES = ("flat", "hnsw")
_FORMAT = "ioda.faiss.v2"  # v2: the index holds the centred, scaled embedding
_C_INT = 2**31 - 1  # faiss takes these parameters as C ints
_PROBES = 8  # states whose embedding a saved index records, to refuse another metric at load
_OFFSET = 8.0  # centre the embedding when its offset exceeds this many half-extents
_RANGE = 20  # rescale it when its half-extent is beyond 2**20 or below 2**-20


def _distinct_rows(A: np.ndarray) -> int:
    rows = np.ascontiguousarray(A + A.dtype.type(0))  # + 0: -0.0 and 0.0 are one value
    return len(np.unique(rows.view(np.dtype((np.void, rows.dtype.itemsize * rows.shape[1])))))


class Faiss(Search):
    """A faiss index over the embedded history.

    ``index="flat"`` is exact; ``index="hnsw"`` is approximate, with recall set by
    ``ef_search``. After ``fit``, ``recall_`` holds recall@1 of the HNSW index against
    the exact answer on ``recall_queries`` perturbed states of D (1.0 for flat).

    It declares `inserts`: `grown` adds the new states to a copy of the index
    (`faiss.clone_index`, then `add`: faiss cannot add to an index while it is searched),
    in the frame (centre, scale) of the first fit; ``recall_`` stays the fit's estimate.

    faiss computes in float32. So that float32 keeps what float64 resolves, the index
    holds the embedding centred on the middle of D's range where D's offset dwarfs its
    extent (states near 1e8), and scaled by a power of two where its extent is beyond
    float32's comfortable range (1e39, 1e-30); both are exact, distances are scaled
    back exactly, and ordinary states skip both. A history in which float32 still merges
    distinct states is refused at fit, and a query too far from D for float32 is refused
    rather than answered with index -1.

    Args:
        index: ``flat`` or ``hnsw``.
        m: HNSW graph degree.
        ef_construction: HNSW build-time beam width.
        ef_search: HNSW query-time beam width (higher: better recall, slower).
        threads: OpenMP threads for batched queries; a single query always uses one,
            which is fastest.
        recall_queries: how many queries estimate ``recall_`` at fit (0 to skip).
        seed: seed of the recall estimate's queries.
    """

    name: ClassVar[str] = "faiss"
    supported_p: ClassVar[tuple[float, ...]] = (1, 2)
    cacheable: ClassVar[bool] = True
    inserts: ClassVar[bool] = True

    def __init__(self, index: str = "flat", m: int = 32, ef_construction: int = 80,
                 ef_search: int = 64, threads: int = 1, recall_queries: int = 200, seed: int = 0):
        self.index = index
        self.m = m
        self.ef_construction = ef_construction
        self.ef_search = ef_search
        self.threads = threads
        self.recall_queries = recall_queries
        self.seed = seed

    @property
    def exact(self) -> bool:  # type: ignore[override]
        return self.index == "flat"

    def _check_params(self) -> None:
        """Types and ranges, before any faiss call: faiss aborts the process on m < 2."""
        check_str("index", self.index, choices=_INDEXES, owner=self)
        check_int("m", self.m, low=2, high=4096, owner=self)
        check_int("ef_construction", self.ef_construction, low=1, high=_C_INT, owner=self)
        check_int("ef_search", self.ef_search, low=1, high=_C_INT, owner=self)
        check_int("threads", self.threads, low=1, high=4096, owner=self)
        check_int("recall_queries", self.recall_queries, low=0, high=_C_INT, owner=self)
        check_seed(self.seed, owner=self)

    def _build(self, states: np.ndarray) -> None:
        self._check_params()
        embedded = self.metric_.embed(states)
        check_span(embedded, self.metric_.p, owner=self)
        low, high = embedded.min(axis=0), embedded.max(axis=0)
        middle = low / 2 + high / 2  # (low + high) / 2 overflows near 1e308
        top = float(np.max(high / 2 - low / 2)) if embedded.size else 0.0
        # Centre only where the offset dwarfs the extent (states near 1e8: float32's
        # resolution is relative to the largest value); rescale only out of float32's
        # comfortable range. Either is exact, and ordinary states skip both per query.
        offset = float(np.max(np.abs(middle))) if embedded.size else 0.0
        self.center_ = middle if offset > _OFFSET * top else np.zeros_like(middle)
        outside = top > 2.0**_RANGE or 0 < top < 2.0**-_RANGE
        self.scale_ = float(np.ldexp(1.0, np.frexp(top)[1])) if outside else 1.0
        scaled = (embedded - self.center_) / self.scale_
        E = scaled.astype(np.float32)
        self._frame()
        merged = _distinct_rows(scaled) - _distinct_rows(E)
        if merged:
            raise IODAError(
                f"faiss: the index holds states in float32, in which {merged} distinct states "
                f"of the history become equal to others (they differ by less than float32 "
                f"resolves over the history's extent of {2 * top:.3g}); it cannot answer "
                "exactly: use search=kdtree or search=brute"
            )
        self.probes_ = states[np.unique(np.linspace(0, len(states) - 1, _PROBES).astype(np.intp))]
        self.probe_embedding_ = self.metric_.embed(self.probes_)
        kind = faiss.METRIC_L1 if self.metric_.p == 1 else faiss.METRIC_L2
        if self.index == "flat":
            index = faiss.IndexFlat(E.shape[1], kind)
        else:
            index = faiss.IndexHNSWFlat(E.shape[1], self.m, kind)
            index.hnsw.efConstruction = self.ef_construction
            index.hnsw.efSearch = self.ef_search
        faiss.omp_set_num_threads(self.threads)
        index.add(E)
        self.index_ = index
        self.recall_ = 1.0 if self.index == "flat" else self._estimate_recall(E)

    def grown(self, states, metric: Metric, n_old: int) -> Faiss:
        """A copy of this index with the states `n_old:` added (this one is left as it is)."""
        check_fitted(self, "index_")
        if metric is not self.metric_ or n_old != self.n_:
            return super().grown(states, metric, n_old)
        states = np.asarray(states, dtype=np.float64)
        embedded = metric.embed(states[n_old:])
        check_span(np.concatenate([embedded, self.probe_embedding_]), metric.p, owner=self)
        scaled = (embedded - self.center_) / self.scale_
        with np.errstate(over="ignore"):
            E = np.ascontiguousarray(scaled, dtype=np.float32)
        if not np.isfinite(E).all():
            raise IODAError(f"faiss: {int((~np.isfinite(E)).any(axis=1).sum())} new states are "
                            "beyond float32 in the index's frame; use search=kdtree or search=brute")
        new = copy.copy(self)
        new.index_ = faiss.clone_index(self.index_)
        if self.index == "hnsw":
            new.index_.hnsw.efSearch = self.ef_search
        new.index_.add(E)
        new._attach(metric, n_old + len(E), self.dim_)
        return new

    def _estimate_recall(self, E: np.ndarray) -> float:
        if self.recall_queries <= 0:
            return float("nan")
        rng = np.random.default_rng(self.seed)
        rows = rng.choice(len(E), size=min(self.recall_queries, len(E)), replace=False)
        noise = rng.normal(scale=0.05 * (E.std(axis=0) + 1e-12), size=(len(rows), E.shape[1]))
        Q = (E[rows] + noise).astype(np.float32)
        kind = faiss.METRIC_L1 if self.metric_.p == 1 else faiss.METRIC_L2
        exact = faiss.IndexFlat(E.shape[1], kind)
        exact.add(E)
        d_true, _ = exact.search(Q, 1)
        d_found, _ = self.index_.search(Q, 1)
        return float(np.mean(np.isclose(d_found[:, 0], d_true[:, 0], rtol=1e-5, atol=1e-7)))

    def save(self, path) -> Path:
        """Write the fitted index to `.npz` (faiss's own binary format inside), whole.

        The file also records the metric it serves: its name, norm and the embedding of a
        few states of D, which `load` compares with the metric it is given.
        """
        check_fitted(self, "index_")
        arrays = {"format": np.array(_FORMAT), "index": faiss.serialize_index(self.index_),
                  "params": np.array(json.dumps(self.get_params(deep=False))),
                  "recall": np.array(self.recall_), "n": np.array(self.n_),
                  "dim": np.array(self.dim_), "center": self.center_, "scale": np.array(self.scale_),
                  "metric": np.array(self.metric_.name), "p": np.array(float(self.metric_.p)),
                  "probes": self.probes_, "probe_embedding": self.probe_embedding_}
        return atomic_write(path, lambda f: np.savez(f, **arrays))

    @classmethod
    def load(cls, path, metric: Metric) -> Faiss:
        """Read an index written by `save`, to serve the already fitted `metric`."""
        name = Path(path).name
        data = read_npz(path, "faiss index")
        needed = ("index", "params", "recall", "n", "dim", "center", "scale", "metric", "p",
                  "probes", "probe_embedding")
        if str(data.get("format")) != _FORMAT or any(key not in data for key in needed):
            raise IODAError(f"{name} is not an ioda faiss index file ({_FORMAT}; older "
                            "versions are refitted)")
        try:
            params = json.loads(str(data["params"]))
            search = cls(**params)
        except (ValueError, TypeError) as exc:
            raise IODAError(f"{name} holds unreadable faiss parameters: {exc}") from exc
        search._check_params()
        check_fitted(metric)
        if str(data["metric"]) != metric.name or float(data["p"]) != metric.p:
            raise IODAError(f"{name} indexes the metric {str(data['metric'])!r} (p={float(data['p']):g}); "
                            f"it cannot serve {metric.name!r} (p={metric.p})")
        try:
            search.index_ = faiss.deserialize_index(data["index"])
        except RuntimeError as exc:
            raise IODAError(f"{name} holds a corrupt faiss index: {exc}") from exc
        kind = faiss.METRIC_L1 if metric.p == 1 else faiss.METRIC_L2
        hnsw = isinstance(search.index_, faiss.IndexHNSW)
        if search.index_.metric_type != kind or hnsw != (search.index == "hnsw"):
            raise IODAError(f"{name} holds a faiss {type(search.index_).__name__} of metric type "
                            f"{search.index_.metric_type}, not the {search.index} index under p={metric.p} "
                            "its parameters say")
        dim = int(data["dim"])
        search._attach(metric, int(data["n"]), dim)
        search.recall_ = float(data["recall"])
        search.center_, search.scale_ = data["center"], float(data["scale"])
        search.probes_, search.probe_embedding_ = data["probes"], data["probe_embedding"]
        search._frame()
        width = search.index_.d
        ok = (search.index_.ntotal == search.n_ and search.center_.shape == (width,)
              and np.isfinite(search.center_).all() and math.isfinite(search.scale_)
              and search.scale_ > 0 and search.probes_.ndim == 2 and search.probes_.shape[1] == dim
              and np.isfinite(search.probes_).all())
        if not ok:
            raise IODAError(f"{name} is an inconsistent faiss index file (its {search.index_.ntotal} "
                            f"points, centre, scale or probes disagree with n={search.n_}, dim={dim})")
        embedding = metric.embed(search.probes_)
        if embedding.shape != search.probe_embedding_.shape or not np.allclose(
                embedding, search.probe_embedding_, rtol=1e-6, atol=1e-9 * search.scale_):
            raise IODAError(f"{name} was built under another {metric.name} metric than the one given "
                            "(it embeds the index's recorded states differently): it cannot serve it")
        return search

    def _frame(self) -> None:
        """Which of the centring and scaling the queries need (ordinary states: neither)."""
        self._shift = bool(np.any(self.center_))
        self._rescale = self.scale_ != 1.0

    def _query(self, X: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        Z = self._embed_queries(X)
        if self._shift:
            Z = Z - self.center_
        if self._rescale:
            Z = Z / self.scale_
        Q = np.ascontiguousarray(Z, dtype=np.float32)
        n = len(Q)
        faiss.omp_set_num_threads(1 if n == 1 else max(1, self.threads))
        # What ``index.search`` does, minus its Python-side checks (the input is validated
        # already): about 1 us of a single-state query.
        dist = np.empty((n, k), dtype=np.float32)
        idx = np.empty((n, k), dtype=np.int64)
        self.index_.search_c(n, faiss.swig_ptr(Q), k, faiss.swig_ptr(dist), faiss.swig_ptr(idx))
        # A distance beyond float32 (or an HNSW graph that found too few) leaves -1 at the end.
        if (idx[0, -1] if n == 1 else idx[:, -1].min()) < 0:
            raise IODAError(
                f"faiss cannot answer this query: {int((idx < 0).any(axis=1).sum())} of {n} states "
                f"are too far from the history for float32 (the largest coordinate the index "
                f"compares is {float(np.max(np.abs(Z))):.3g}); use search=kdtree or search=brute"
            )
        dist = dist.astype(np.float64)
        if self.metric_.p == 2:
            dist = np.sqrt(np.maximum(dist, 0.0))
        if self._rescale:
            dist *= self.scale_
        return dist, idx


@hookimpl
def register_searches():
    return [Faiss]
