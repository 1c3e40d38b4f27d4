"""Every built-in metric against a reference written separately here.

L1 and L2 against `scipy.spatial.distance.cdist` on the selected axes; Mahalanobis
against `scipy.spatial.distance.mahalanobis` with the inverse of the regularised
covariance (and against the quadratic form summed in explicit loops); the learned metric
against a torch forward pass of its weights on the standardised states, the way it was
trained. Each is checked through `distance`, `pairwise` and the norm of `embed`, on
correlated axes, a constant axis, fresh draws and far states.
"""

import numpy as np
import pytest
import torch
from scipy.spatial.distance import cdist, mahalanobis

import ioda
from ioda.plugins.metrics.learned import Learned
from ioda.plugins.metrics.lp import L1, L2
from ioda.plugins.metrics.mahalanobis import Mahalanobis

MIX = np.array([[1.0, 0.9, 0.0, 0.0], [0.0, 0.3, 0.0, 0.5], [0.2, 0.0, 3.0, 0.0], [0.0, 0.0, 0.0, 0.1]])
REFERENCED = {"l1", "l2", "mahalanobis", "learned"}


def draw(n, seed):
    return np.random.default_rng(seed).normal(size=(n, 4)) @ MIX + [3.0, -1.0, 0.0, 10.0]


@pytest.fixture(scope="module")
def history():
    return draw(300, 0)


@pytest.fixture(scope="module")
def pairs(history):
    """Fresh draws, states of D, and far states, to pair against one another."""
    far = np.array([[50.0, 0, 0, 0], [0, -40.0, 5.0, 10.0], [3.0, -1.0, 0.0, 1e3]])
    X = np.concatenate([draw(40, 1), history[:10], far])
    Y = np.concatenate([draw(40, 2), history[10:20], far[::-1]])
    return X, Y


def test_every_built_in_metric_has_a_reference_here():
    built_in = {name for name, cls in ioda.registry("metric").items()
                if cls.__module__.startswith("ioda.plugins.")}
    assert built_in <= REFERENCED, f"no reference for {sorted(built_in - REFERENCED)}"


def check_metric(metric, X, Y, reference):
    """`distance`, `pairwise` and the embedding's norm all equal `reference(X, Y)` (n, m)."""
    full = reference(X, Y)
    np.testing.assert_allclose(metric.pairwise(X, Y), full, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(metric.distance(X, Y), np.diagonal(full), rtol=1e-9, atol=1e-12)
    E, F = metric.embed(X), metric.embed(Y)
    norm = np.abs(E[:, None] - F[None]) ** metric.p
    np.testing.assert_allclose(norm.sum(-1) ** (1 / metric.p), full, rtol=1e-9, atol=1e-12)


# -- l1, l2 ----------------------------------------------------------------------------------


@pytest.mark.parametrize("axes", [None, [2], [0, 3], [3, 1, 0]])
@pytest.mark.parametrize("cls, scipy_metric", [(L1, "cityblock"), (L2, "euclidean")])
def test_lp_equals_cdist_on_the_selected_axes(history, pairs, axes, cls, scipy_metric):
    metric = cls(axes=axes).fit(history)
    cols = slice(None) if axes is None else axes
    check_metric(metric, *pairs, lambda X, Y: cdist(X[:, cols], Y[:, cols], scipy_metric))


def test_lp_counts_ties_and_equal_states_as_zero():
    D = np.array([[0.0, 0.0], [1.0, 1.0], [1.0, 1.0]])
    for cls, scipy_metric in ((L1, "cityblock"), (L2, "euclidean")):
        metric = cls().fit(D)
        check_metric(metric, D, D, lambda X, Y, m=scipy_metric: cdist(X, Y, m))


# -- mahalanobis -----------------------------------------------------------------------------


def inverse_covariance(D, reg):
    """(S + reg * mean variance * I)^-1, S the sample covariance computed in loops."""
    n, d = D.shape
    mean = [sum(D[i, a] for i in range(n)) / n for a in range(d)]
    S = np.array([[sum((D[i, a] - mean[a]) * (D[i, b] - mean[b]) for i in range(n)) / (n - 1)
                   for b in range(d)] for a in range(d)])
    S += reg * np.trace(S) / d * np.eye(d)
    return np.linalg.inv(S)


@pytest.mark.parametrize("reg", [0.0, 1e-3, 0.5])
def test_mahalanobis_equals_scipy(history, pairs, reg):
    VI = inverse_covariance(history, reg)
    metric = Mahalanobis(reg=reg).fit(history)
    check_metric(metric, *pairs, lambda X, Y: np.array([[mahalanobis(x, y, VI) for y in Y] for x in X]))


def test_mahalanobis_quadratic_form_in_loops(history, pairs):
    """sqrt(sum_ab (x-y)_a VI_ab (x-y)_b), written out."""
    VI = inverse_covariance(history, 1e-3)
    metric = Mahalanobis().fit(history)
    X, Y = pairs
    for x, y, got in zip(X, Y, metric.distance(X, Y), strict=True):
        diff = x - y
        q = sum(diff[a] * VI[a, b] * diff[b] for a in range(4) for b in range(4))
        assert got == pytest.approx(np.sqrt(q), rel=1e-9)


def test_mahalanobis_with_a_constant_axis_is_the_ridge_on_that_axis():
    """A fixed goal: its variance is 0, so only the ridge (reg x mean variance) weighs it."""
    rng = np.random.default_rng(4)
    D = np.column_stack([rng.normal(size=200) * 2.0, rng.normal(size=200), np.full(200, 7.0)])
    VI = inverse_covariance(D, 0.01)
    metric = Mahalanobis(reg=0.01).fit(D)
    X = np.array([[0.0, 0.0, 7.0], [1.0, -1.0, 7.5], [3.0, 2.0, 9.0]])
    check_metric(metric, X, X[::-1], lambda A, B: np.array([[mahalanobis(a, b, VI) for b in B] for a in A]))


# -- learned ---------------------------------------------------------------------------------


def torch_embedding(metric, X):
    """phi((x - mean) / scale): the trained network rebuilt in torch, on standardised states."""
    layers = []
    for i, (W, b) in enumerate(zip(metric.weights_, metric.biases_, strict=True)):
        linear = torch.nn.Linear(*W.shape).double()
        linear.weight.data = torch.as_tensor(W.T.copy())
        linear.bias.data = torch.as_tensor(b.copy())
        layers.append(linear)
        if i < len(metric.weights_) - 1:
            layers.append(torch.nn.LeakyReLU(0.1))
    with torch.no_grad():
        return torch.nn.Sequential(*layers)(torch.as_tensor((X - metric.mean_) / metric.scale_)).numpy()


@pytest.fixture(scope="module")
def constant_axis_history(history):
    return np.column_stack([history, np.full(len(history), 2.5)])


@pytest.mark.parametrize("hidden_dims, embed_dim", [((), 3), ((16,), 8), ((8, 8), 5)])
def test_learned_metric_is_l2_in_a_torch_forward_pass(constant_axis_history, hidden_dims, embed_dim):
    D = constant_axis_history
    metric = Learned(hidden_dims=hidden_dims, embed_dim=embed_dim, epochs=2, batch_size=32,
                     seed=3).fit(D)
    np.testing.assert_allclose(metric.mean_, D.mean(0), rtol=1e-12)
    np.testing.assert_allclose(metric.scale_, np.r_[D[:, :4].std(0), 1.0], rtol=1e-12)  # constant: 1
    X = np.column_stack([draw(30, 5), np.full(30, 2.5)])
    X[-3:] += [40.0, 0, 0, 0, 1.0]
    Y = D[:30]
    def reference(A, B):
        return cdist(torch_embedding(metric, A), torch_embedding(metric, B))
    check_metric(metric, X, Y, reference)
    assert metric.embed(X).shape == (30, embed_dim)


def test_learned_metric_with_actions_and_episodes_is_still_its_network(history, tmp_path):
    """fit_history (episodes, actions) trains other weights; the distance is still phi's L2."""
    ids = np.repeat(np.arange(6), 50)
    actions = np.random.default_rng(6).normal(size=(len(history), 2))
    D = ioda.History(history, ids, actions=actions)
    metric = Learned(hidden_dims=(8,), embed_dim=4, epochs=2, batch_size=32, window=2).fit_history(D)
    plain = Learned(hidden_dims=(8,), embed_dim=4, epochs=2, batch_size=32, window=2).fit(history)
    assert not np.allclose(metric.embed(history), plain.embed(history))
    X, Y = draw(20, 7), draw(20, 8)
    check_metric(metric, X, Y, lambda A, B: cdist(torch_embedding(metric, A), torch_embedding(metric, B)))
    loaded = Learned(weights=str(metric.save(tmp_path / "phi.npz"))).fit(history)
    check_metric(loaded, X, Y, lambda A, B: cdist(torch_embedding(metric, A), torch_embedding(metric, B)))


@pytest.mark.parametrize("c", [2.0**600, 1e200, 1e-5, 1e-7, 1e-200, 3e-300])
def test_mahalanobis_is_invariant_to_scaling_the_states(history, pairs, c):
    """States of 1e200 (whose squares overflow) or small ones: the distances of the unscaled ones.

    Mahalanobis distance does not change when the states are scaled, and neither does a
    ridge relative to the mean variance. (The ridge used to be floored at 1e-12 in the
    states' units: distances 40% too small at a scale of 1e-7, 100% at 1e-200.)"""
    VI = inverse_covariance(history, 1e-3)
    X, Y = pairs
    metric = Mahalanobis().fit(history * c)
    expected = [mahalanobis(x, y, VI) for x, y in zip(X, Y, strict=True)]
    np.testing.assert_allclose(metric.distance(X * c, Y * c), expected, rtol=1e-9)
