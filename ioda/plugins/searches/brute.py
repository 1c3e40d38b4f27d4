"""Exact brute-force search in numpy: the reference semantics every other search must match."""

from __future__ import annotations

import copy
from typing import ClassVar

import numpy as np

from ioda.core.base import Search
from ioda.core.hookspecs import hookimpl
from ioda.core.numerics import check_span
from ioda.core.validation import as_states, check_int


class BruteForce(Search):
    """Compare each query with every state of D, in chunks that bound memory.

    Serves every metric: embedding metrics through their embedding and norm, any other
    through ``metric.pairwise``.

    It declares `inserts`: `grown` embeds only the new states and appends them to a
    store with room to spare (a copy only when the store is full, or when this search
    is not the store's latest), so the old search keeps answering over its rows.

    Args:
        chunk_elements: how many floats one chunk of differences may hold.
    """

    name: ClassVar[str] = "brute"
    supported_p: ClassVar[None] = None
    exact: ClassVar[bool] = True
    inserts: ClassVar[bool] = True

    def __init__(self, chunk_elements: int = 4_000_000):
        self.chunk_elements = chunk_elements

    def _build(self, states: np.ndarray) -> None:
        check_int("chunk_elements", self.chunk_elements, low=1, owner=self)
        self.states_ = states
        self.embedded_ = self.metric_.embed(states) if self.metric_.p is not None else None
        if self.embedded_ is not None:
            check_span(self.embedded_, self.metric_.p, owner=self)

    def grown(self, states, metric, n_old: int) -> BruteForce:
        """A search over `states` that shares this one's embedding of the first `n_old`."""
        states = as_states(states, self.dim_, name="history")
        if metric is not self.metric_ or n_old != self.n_:
            return super().grown(states, metric, n_old)
        new = copy.copy(self)
        new.states_ = states
        if self.embedded_ is not None:
            new._store, new.embedded_ = _Store.append(self, metric.embed(states[n_old:]))
            check_span(new.embedded_, metric.p, owner=self)
        new._attach(metric, len(states), self.dim_)
        return new

    def _distances(self, X: np.ndarray) -> np.ndarray:
        if self.embedded_ is None:
            return self.metric_.pairwise(X, self.states_)
        E, Q = self.embedded_, self._embed_queries(X)
        diff = np.abs(Q[:, None, :] - E[None, :, :])
        p = self.metric_.p
        if p == 1:
            return diff.sum(-1)
        if p == 2:
            return np.sqrt(np.einsum("qnd,qnd->qn", diff, diff))
        return (diff**p).sum(-1) ** (1.0 / p)

    def _query(self, X: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        width = self.embedded_.shape[1] if self.embedded_ is not None else self.dim_
        rows = max(1, self.chunk_elements // max(1, self.n_ * width))
        dists, idxs = [], []
        for start in range(0, len(X), rows):
            d = self._distances(X[start : start + rows])
            if k < d.shape[1]:
                part = np.argpartition(d, k - 1, axis=1)[:, :k]
            else:
                part = np.broadcast_to(np.arange(d.shape[1]), d.shape).copy()
            pd = np.take_along_axis(d, part, axis=1)
            order = np.argsort(pd, axis=1, kind="stable")
            idxs.append(np.take_along_axis(part, order, axis=1))
            dists.append(np.take_along_axis(pd, order, axis=1))
        return np.concatenate(dists), np.concatenate(idxs).astype(np.int64)


class _Store:
    """Rows with room to grow, shared by the searches that each read a prefix of them.

    Appending writes past every prefix in use, so a search over the first rows never
    sees a change; only the search over all the rows written so far appends in place.
    """

    def __init__(self, rows: np.ndarray, capacity: int):
        self.data = np.empty((max(capacity, len(rows)), rows.shape[1]), dtype=rows.dtype)
        self.data[: len(rows)] = rows
        self.used = len(rows)

    @staticmethod
    def append(search: BruteForce, rows: np.ndarray) -> tuple[_Store, np.ndarray]:
        """The store holding `search`'s embedding then `rows`, and that prefix (read-only)."""
        n, b = len(search.embedded_), len(rows)
        store = getattr(search, "_store", None)
        if store is None or store.used != n or n + b > len(store.data):
            store = _Store(search.embedded_, 2 * (n + b))
        store.data[n : n + b] = rows
        store.used = n + b
        view = store.data[: n + b]
        view.flags.writeable = False
        return store, view


@hookimpl
def register_searches():
    return [BruteForce]
