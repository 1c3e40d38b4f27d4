"""Deep SVDD: training, the numpy forward pass, and safe model files."""

import numpy as np
import pytest
import torch

import ioda
from ioda.core.synthetic import trajectories
from ioda.plugins.detectors.deep_svdd import DeepSVDD


@pytest.fixture(scope="module")
def fitted():
    return DeepSVDD(epochs=10).fit(trajectories(800, 4, seed=0).states)


def test_training_reduces_the_one_class_loss(fitted):
    assert fitted.losses_[-1] < 0.5 * fitted.losses_[0]


def test_numpy_scores_equal_a_torch_forward_pass(fitted):
    X = trajectories(50, 4, seed=5).states
    h = torch.as_tensor((X - fitted.mean_) / fitted.scale_)
    for i, W in enumerate(fitted.weights_):
        h = h @ torch.as_tensor(W)
        if i < len(fitted.weights_) - 1:
            h = torch.nn.functional.leaky_relu(h, 0.1)
    expected = ((h - torch.as_tensor(fitted.center_)) ** 2).sum(1).numpy()
    np.testing.assert_allclose(fitted.score(X), expected, rtol=1e-10)


def test_save_then_load_scores_identically(fitted, tmp_path):
    loaded = DeepSVDD.load(fitted.save(tmp_path / "svdd.npz"))
    X = trajectories(50, 4, seed=6).states
    np.testing.assert_array_equal(loaded.score(X), fitted.score(X))
    assert loaded.threshold_ == fitted.threshold_


def test_a_saved_deep_svdd_loads_with_its_parameters(tmp_path, random_states):
    """Mutation: `save` without the `params` array (the loaded detector gets the defaults
    but its hidden widths)."""
    from ioda.plugins.detectors.deep_svdd import DeepSVDD

    det = DeepSVDD(hidden_dims=(8, 4), epochs=2, quantile=0.9, seed=3).fit(random_states())
    loaded = DeepSVDD.load(det.save(tmp_path / "svdd.npz"))
    assert loaded.get_params() == det.get_params()


def test_truncated_or_foreign_files_are_refused(fitted, tmp_path):
    path = fitted.save(tmp_path / "svdd.npz")
    path.write_bytes(path.read_bytes()[:100])
    with pytest.raises(ioda.IODAError, match="not a readable Deep SVDD file"):
        DeepSVDD.load(path)
    other = tmp_path / "other.npz"
    np.savez(other, weights=np.zeros(2))
    with pytest.raises(ioda.IODAError, match="not an ioda Deep SVDD file"):
        DeepSVDD.load(other)
    evil = tmp_path / "evil.npz"
    np.savez(evil, format=np.array([object()], dtype=object))
    with pytest.raises(ioda.IODAError, match="not a readable Deep SVDD file"):
        DeepSVDD.load(evil)


def test_the_same_seed_gives_the_same_detector():
    X = trajectories(300, 3, seed=2).states
    a, b = DeepSVDD(epochs=3, seed=4).fit(X), DeepSVDD(epochs=3, seed=4).fit(X)
    np.testing.assert_array_equal(a.score(X), b.score(X))
    c = DeepSVDD(epochs=3, seed=5).fit(X)
    assert not np.allclose(a.score(X), c.score(X))


def test_the_fit_shows_its_progress_when_asked_and_by_default_only_at_a_terminal(capsys):
    states = np.random.default_rng(0).normal(size=(64, 3))
    assert DeepSVDD().progress is None
    DeepSVDD(epochs=2).fit(states)             # captured stderr is no terminal: no bar
    assert "deep_svdd" not in capsys.readouterr().err
    DeepSVDD(epochs=2, progress=True).fit(states)
    assert "deep_svdd" in capsys.readouterr().err
