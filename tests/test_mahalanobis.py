"""The Mahalanobis metric: what it needs to fit."""

import numpy as np
import pytest

import ioda


def test_mahalanobis_needs_two_states_and_says_so():
    """Mutations: `as_states(X, name="history", min_rows=2)` without the name or the minimum."""
    from ioda.plugins.metrics.mahalanobis import Mahalanobis

    with pytest.raises(ioda.IODAError, match=r"^history must hold at least 2 row\(s\), got 1$"):
        Mahalanobis().fit(np.zeros((1, 3)))
