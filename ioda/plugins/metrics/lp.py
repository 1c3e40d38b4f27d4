"""The L1 and L2 distances: the identity embedding with a p-norm."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from ioda.core.base import Metric
from ioda.core.hookspecs import hookimpl


class L1(Metric):
    """Manhattan distance, sum |s_i - s'_i|: the paper's choice."""

    name: ClassVar[str] = "l1"
    p: ClassVar[float] = 1

    def __init__(self):
        pass

    def _embed(self, X: np.ndarray) -> np.ndarray:
        return X


class L2(Metric):
    """Euclidean distance."""

    name: ClassVar[str] = "l2"
    p: ClassVar[float] = 2

    def __init__(self):
        pass

    def _embed(self, X: np.ndarray) -> np.ndarray:
        return X


@hookimpl
def register_metrics():
    return [L1, L2]
