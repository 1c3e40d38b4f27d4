"""faiss search: exact flat or approximate HNSW, for L1 and L2 norms of an embedding."""

from __future__ import annotations

import json
from pathlib import Path
from typing import ClassVar

import faiss
import numpy as np

from ioda.core.base import Metric, Search
from ioda.core.files import atomic_write, read_npz
from ioda.core.hookspecs import hookimpl
from ioda.core.validation import IODAError, check_fitted

_INDEXES = ("flat", "hnsw")
_FORMAT = "ioda.faiss.v1"


class Faiss(Search):
    """A faiss index over the embedded history.

    ``index="flat"`` is exact; ``index="hnsw"`` is approximate, with recall set by
    ``ef_search``. After ``fit``, ``recall_`` holds recall@1 of the HNSW index against
    the exact answer on ``recall_queries`` perturbed states of D (1.0 for flat).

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

    def _build(self, states: np.ndarray) -> None:
        if self.index not in _INDEXES:
            raise IODAError(f"faiss index must be one of {list(_INDEXES)}, got {self.index!r}")
        E = np.ascontiguousarray(self.metric_.embed(states), dtype=np.float32)
        kind = faiss.METRIC_L1 if self.metric_.p == 1 else faiss.METRIC_L2
        if self.index == "flat":
            index = faiss.IndexFlat(E.shape[1], kind)
        else:
            index = faiss.IndexHNSWFlat(E.shape[1], self.m, kind)
            index.hnsw.efConstruction = self.ef_construction
            index.hnsw.efSearch = self.ef_search
        faiss.omp_set_num_threads(max(1, self.threads))
        index.add(E)
        self.index_ = index
        self.recall_ = 1.0 if self.index == "flat" else self._estimate_recall(E)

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
        """Write the fitted index to `.npz` (faiss's own binary format inside), whole."""
        check_fitted(self, "index_")
        arrays = {"format": np.array(_FORMAT), "index": faiss.serialize_index(self.index_),
                  "params": np.array(json.dumps(self.get_params(deep=False))),
                  "recall": np.array(self.recall_), "n": np.array(self.n_),
                  "dim": np.array(self.dim_)}
        return atomic_write(path, lambda f: np.savez(f, **arrays))

    @classmethod
    def load(cls, path, metric: Metric) -> Faiss:
        """Read an index written by `save`, to serve the already fitted `metric`."""
        data = read_npz(path, "faiss index")
        if str(data.get("format")) != _FORMAT or "index" not in data:
            raise IODAError(f"{Path(path).name} is not an ioda faiss index file ({_FORMAT})")
        search = cls(**json.loads(str(data["params"])))
        try:
            search.index_ = faiss.deserialize_index(data["index"])
        except RuntimeError as exc:
            raise IODAError(f"{Path(path).name} holds a corrupt faiss index: {exc}") from exc
        dim = int(data["dim"]) if "dim" in data else metric.dim_  # older files: no "dim"
        search._attach(metric, int(data["n"]), dim)
        search.recall_ = float(data["recall"])
        width = metric.embed(np.zeros((1, dim))).shape[1]
        if search.index_.ntotal != search.n_ or search.index_.d != width:
            raise IODAError(
                f"{Path(path).name} indexes {search.index_.d}-dimensional points, but the metric "
                f"embeds states in {width} dimensions"
            )
        return search

    def _query(self, X: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        Q = np.ascontiguousarray(self._embed_queries(X), dtype=np.float32)
        n = len(Q)
        faiss.omp_set_num_threads(1 if n == 1 else max(1, self.threads))
        # What ``index.search`` does, minus its Python-side checks (the input is validated
        # already): about 1 us of a single-state query.
        dist = np.empty((n, k), dtype=np.float32)
        idx = np.empty((n, k), dtype=np.int64)
        self.index_.search_c(n, faiss.swig_ptr(Q), k, faiss.swig_ptr(dist), faiss.swig_ptr(idx))
        dist = dist.astype(np.float64)
        if self.metric_.p == 2:
            dist = np.sqrt(np.maximum(dist, 0.0))
        return dist, idx


@hookimpl
def register_searches():
    return [Faiss]
