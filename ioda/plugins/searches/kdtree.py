"""Exact search with scipy's cKDTree, for L1 and L2 norms of an embedding."""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from scipy.spatial import cKDTree

from ioda.core.base import Search
from ioda.core.hookspecs import hookimpl
from ioda.core.numerics import check_span
from ioda.core.validation import check_int


class KDTree(Search):
    """A k-d tree over the embedded history; exact, fast in low dimension.

    Trees slow down on high-dimensional, spread-out data; prefer ``faiss`` there.

    Args:
        leafsize: states per leaf of the tree.
    """

    name: ClassVar[str] = "kdtree"
    supported_p: ClassVar[tuple[float, ...]] = (1, 2)
    exact: ClassVar[bool] = True

    def __init__(self, leafsize: int = 16):
        self.leafsize = leafsize

    def _build(self, states: np.ndarray) -> None:
        check_int("leafsize", self.leafsize, low=1, owner=self)
        E = self.metric_.embed(states)
        check_span(E, self.metric_.p, owner=self)
        self.tree_ = cKDTree(E, leafsize=self.leafsize, balanced_tree=False, compact_nodes=False)

    def _query(self, X: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        dist, idx = self.tree_.query(self._embed_queries(X), k=k, p=self.metric_.p)
        # reshape gives views; cKDTree's indices are already intp (int64 here): no copy.
        return dist.reshape(len(X), k), idx.reshape(len(X), k).astype(np.int64, copy=False)


@hookimpl
def register_searches():
    return [KDTree]
