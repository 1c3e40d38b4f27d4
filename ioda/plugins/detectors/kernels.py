"""Compiled scoring kernels of the built-in detectors, for one control state in microseconds.

Each reproduces the scores of the library it stands in for (scikit-learn's isolation
forest, the numpy forward pass of Deep SVDD) to rounding; the tests compare them.
Imported on first use, so registering the plugins loads no numba.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from numba.core.errors import NumbaError  # noqa: F401 - callers fall back to numpy on it


def average_path_length(n: np.ndarray) -> np.ndarray:
    """scikit-learn's `_average_path_length`: the mean depth of an unsuccessful BST search."""
    n = np.asarray(n, dtype=np.float64)
    out = np.zeros_like(n)
    out[n == 2] = 1.0
    big = n > 2
    out[big] = 2.0 * (np.log(n[big] - 1.0) + np.euler_gamma) - 2.0 * (n[big] - 1.0) / n[big]
    return out


def flatten_forest(forest) -> tuple[np.ndarray, ...]:
    """A fitted `sklearn.ensemble.IsolationForest` as flat arrays for `forest_scores`.

    Returns `(roots, feature, threshold, left, right, value, denominator)`: per node the
    column of the state it compares (mapped through the tree's feature subset), its
    threshold and children (indices into the flat arrays, -1 at a leaf), and at a
    leaf the path length scikit-learn adds up (depth + average path length of the
    leaf's samples - 1).
    """
    n_features = forest.n_features_in_
    roots, features, thresholds, lefts, rights, values = [], [], [], [], [], []
    offset = 0
    for tree, cols in zip(forest.estimators_, forest.estimators_features_, strict=True):
        t = tree.tree_
        # scikit-learn indexes the columns only when a tree saw fewer than all of them.
        cols = np.asarray(cols) if len(cols) < n_features else np.arange(n_features)
        leaf = t.children_left == -1
        feature = np.where(leaf, 0, cols[np.maximum(t.feature, 0)])
        roots.append(offset)
        features.append(feature)
        thresholds.append(t.threshold)
        lefts.append(np.where(leaf, -1, t.children_left + offset))
        rights.append(np.where(leaf, -1, t.children_right + offset))
        values.append(t.compute_node_depths() + average_path_length(t.n_node_samples) - 1.0)
        offset += t.node_count
    denominator = len(forest.estimators_) * float(average_path_length([forest.max_samples_])[0])
    return (np.array(roots, dtype=np.int64), np.concatenate(features).astype(np.int64),
            np.concatenate(thresholds).astype(np.float64),
            np.concatenate(lefts).astype(np.int64), np.concatenate(rights).astype(np.int64),
            np.concatenate(values).astype(np.float64), np.array(denominator))


@nb.njit(cache=True, nogil=True)
def forest_scores(X, center, scale, clip, roots, feature, threshold, left, right, value,
                  denominator):
    """`-IsolationForest.score_samples` of `clip((X - center) / scale)`.

    That is `2 ** (-mean path length / c(max_samples))`, with the states rounded to
    float32 as scikit-learn's trees compare them.
    """
    n, d = X.shape
    out = np.empty(n)
    denom = denominator[()]
    z = np.empty(d)
    for i in range(n):
        for j in range(d):
            x = (X[i, j] - center[j]) / scale[j]
            x = min(max(x, -clip), clip)
            z[j] = np.float64(np.float32(x))
        depth = 0.0
        for t in range(roots.shape[0]):
            v = roots[t]
            while left[v] >= 0:
                if z[feature[v]] <= threshold[v]:
                    v = left[v]
                else:
                    v = right[v]
            depth += value[v]
        out[i] = 2.0 ** (-depth / denom) if denom != 0.0 else 2.0 ** -1.0
    return out


@nb.njit(cache=True, nogil=True)
def svdd_scores(X, mean, scale, weights, center):
    """Deep SVDD's squared distance to `center` of a bias-free leaky-ReLU MLP, row by row."""
    n = X.shape[0]
    out = np.empty(n)
    width = mean.shape[0]
    for W in weights:
        width = max(width, W.shape[1])
    h = np.empty(width)
    g = np.empty(width)
    last = len(weights) - 1
    for i in range(n):
        m = mean.shape[0]
        for j in range(m):
            h[j] = (X[i, j] - mean[j]) / scale[j]
        layer = 0
        for W in weights:
            cols = W.shape[1]
            for c in range(cols):
                g[c] = 0.0
            for r in range(m):
                hr = h[r]
                for c in range(cols):
                    g[c] += hr * W[r, c]
            for c in range(cols):
                x = g[c]
                h[c] = x if (layer == last or x > 0.1 * x) else 0.1 * x
            m = cols
            layer += 1
        s = 0.0
        for c in range(m):
            diff = h[c] - center[c]
            s += diff * diff
        out[i] = s
    return out
