"""The learned metric: contract, training, what it learns, and safe weight files."""

import numpy as np
import pytest
import torch

import ioda
from ioda.core.synthetic import trajectories
from ioda.plugins.metrics.learned import Learned, main
from ioda.testing import check_metric, check_search


def _with_distractors(history, seed, scale=1.0):
    """Append two axes of per-step noise: large, but unrelated to where in a rollout a state is."""
    noise = np.random.default_rng(seed).normal(scale=scale, size=(len(history), 2))
    return ioda.History(np.hstack([history.states, noise]), episode_ids=history.episode_ids)


def _time_auc(embed, history, window=3, seed=1):
    """P(a state is nearer a state <= window steps on than a random state of another moment)."""
    rng = np.random.default_rng(seed)
    E, ids = embed(history.states), history.episode_ids
    i = rng.integers(0, len(E) - window, 4000)
    j = i + rng.integers(1, window + 1, 4000)
    k = rng.integers(0, len(E), 4000)
    ok = (ids[i] == ids[j]) & ((ids[k] != ids[i]) | (np.abs(k - i) > 10))
    i, j, k = i[ok], j[ok], k[ok]
    return np.mean(np.linalg.norm(E[i] - E[j], axis=1) < np.linalg.norm(E[i] - E[k], axis=1))


@pytest.fixture(scope="module")
def train():
    return _with_distractors(trajectories(1500, 4, steps=50, seed=0), seed=0)


@pytest.fixture(scope="module")
def fitted(train):
    return Learned().fit_history(train)


# -- the contract --------------------------------------------------------------------------


def test_metric_contract():
    check_metric(Learned, params={"epochs": 3})


@pytest.mark.parametrize("name", list(ioda.registry("search")))
def test_every_search_serves_the_learned_metric(name):
    check_search(ioda.get_plugin("search", name), metrics=["learned"])


def test_approximate_search_serves_the_learned_metric():
    check_search(ioda.get_plugin("search", "faiss"), params={"index": "hnsw"}, metrics=["learned"])


def test_bad_input_is_refused():
    X = trajectories(100, 3, seed=0).states
    with pytest.raises(ioda.IODAError, match="single state"):
        Learned(epochs=1).fit(X, episode_ids=np.arange(len(X)))
    with pytest.raises(ioda.IODAError, match="window must be an integer >= 1, got 0"):
        Learned(window=0).fit(X)
    with pytest.raises(ioda.IODAError, match=r"action_weight must be a finite number in \[0, 1\]"):
        Learned(action_weight=2.0).fit(X)
    with pytest.raises(ioda.IODAError, match="actions must have 100 rows"):
        Learned(epochs=1).fit(X, actions=np.zeros((99, 1)))
    with pytest.raises(ioda.NotFittedError):
        Learned().embed(X)


# -- training and what it learns -----------------------------------------------------------


def test_training_reduces_the_loss(fitted):
    assert len(fitted.losses_) == fitted.epochs
    assert fitted.losses_[-1] < 0.5 * fitted.losses_[0]


def test_states_close_in_time_are_close_and_distractors_are_ignored(fitted, train):
    # Held-out rollouts: new starts, goals and noise.
    test = _with_distractors(trajectories(1000, 4, steps=50, seed=7), seed=1)
    mean, std = train.states.mean(0), train.states.std(0)
    learned = _time_auc(fitted.embed, test)
    standardised_l2 = _time_auc(lambda X: (X - mean) / std, test)
    assert learned > 0.995
    assert learned > standardised_l2 + 0.05, (learned, standardised_l2)


def test_actions_make_the_axis_the_policy_acts_on_weigh_more():
    base = trajectories(1500, 3, steps=50, seed=0)
    actions = np.tanh(3 * base.states[:, :1])  # the policy looks at axis 0 only
    history = ioda.History(base.states, episode_ids=base.episode_ids, actions=actions)
    X = trajectories(500, 3, steps=50, seed=3).states

    def axis0_over_axis1(metric):
        shifts = [np.eye(3)[k] * 0.2 * base.states[:, k].std() for k in (0, 1)]
        d0, d1 = (metric.distance(X, X + s).mean() for s in shifts)
        return d0 / d1

    time_only = Learned(action_weight=0.0).fit_history(history)
    with_actions = Learned(action_weight=0.5).fit_history(history)
    assert axis0_over_axis1(with_actions) > 1.5 * axis0_over_axis1(time_only)


def test_numpy_embedding_equals_a_torch_forward_pass(fitted, train):
    X = train.states[:50]
    h = torch.as_tensor((X - fitted.mean_) / fitted.scale_)
    for i, (W, b) in enumerate(zip(fitted.weights_, fitted.biases_, strict=True)):
        h = h @ torch.as_tensor(W) + torch.as_tensor(b)
        if i < len(fitted.weights_) - 1:
            h = torch.nn.functional.leaky_relu(h, 0.1)
    np.testing.assert_allclose(fitted.embed(X), h.numpy(), rtol=1e-9, atol=1e-9)
    assert fitted.embed(X[0]).shape == (1, fitted.embed_dim)


def test_the_same_seed_gives_the_same_metric():
    X = trajectories(300, 3, seed=2).states
    a, b = Learned(epochs=2, seed=4).fit(X), Learned(epochs=2, seed=4).fit(X)
    np.testing.assert_array_equal(a.embed(X), b.embed(X))
    c = Learned(epochs=2, seed=5).fit(X)
    assert not np.allclose(a.embed(X), c.embed(X))


def test_the_learned_metric_is_the_same_on_a_shifted_and_scaled_history(random_states):
    """Mutations: the standardisation `(X - mean) / scale` of the training states as
    `X + mean`; the scale guard `np.where(std > eps, std, 1)` as `np.where(None, ...)`
    (no scaling). Trained on 10 X + 100 with the same seed, the metric must measure
    10 Y + 100 as the metric trained on X measures Y."""
    from ioda.plugins.metrics.learned import Learned

    X, Y = random_states(), random_states(6, seed=1)
    a = Learned(hidden_dims=(8,), embed_dim=4, epochs=2, seed=0).fit(X)
    b = Learned(hidden_dims=(8,), embed_dim=4, epochs=2, seed=0).fit(10 * X + 100)
    np.testing.assert_allclose(b.scale_, 10 * a.scale_, rtol=1e-9)
    np.testing.assert_allclose(b.distance(10 * Y[:3] + 100, 10 * Y[3:] + 100),
                               a.distance(Y[:3], Y[3:]), rtol=1e-3)


# -- weight files and the command line -----------------------------------------------------


def test_save_then_load_embeds_identically(fitted, train, tmp_path):
    path = fitted.save(tmp_path / "phi.npz")
    loaded = Learned.load(path)
    np.testing.assert_array_equal(loaded.embed(train.states), fitted.embed(train.states))
    assert loaded.losses_ == fitted.losses_
    assert (loaded.hidden_dims, loaded.embed_dim) == ((64, 64), 16)
    # weights= skips training: fit only loads, and checks the state dimension.
    reused = Learned(weights=str(path)).fit(train.states)
    np.testing.assert_array_equal(reused.embed(train.states), fitted.embed(train.states))
    with pytest.raises(ioda.IODAError, match="for 6-dimensional states, but the history has dimension 5"):
        Learned(weights=str(path)).fit(train.states[:, :5])


def test_a_saved_learned_metric_loads_with_its_window(tmp_path, random_states):
    """Mutation: the loaded metric built with `window=None` instead of the file's window."""
    from ioda.plugins.metrics.learned import Learned

    metric = Learned(hidden_dims=(8,), embed_dim=4, window=5, epochs=1, seed=0).fit(random_states())
    loaded = Learned.load(metric.save(tmp_path / "learned.npz"))
    assert loaded.window == 5
    np.testing.assert_allclose(loaded.embed(random_states(5)), metric.embed(random_states(5)))


def test_corrupt_truncated_or_foreign_files_are_refused(fitted, tmp_path):
    path = fitted.save(tmp_path / "phi.npz")
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(path.read_bytes()[:200])
    with pytest.raises(ioda.IODAError, match="not a readable learned metric file"):
        Learned.load(truncated)
    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(b"not a zip file at all")
    with pytest.raises(ioda.IODAError, match="not a readable learned metric file"):
        Learned.load(garbage)
    foreign = tmp_path / "foreign.npz"
    np.savez(foreign, weights=np.zeros(2))
    with pytest.raises(ioda.IODAError, match="not an ioda learned metric file"):
        Learned.load(foreign)
    evil = tmp_path / "evil.npz"
    np.savez(evil, format=np.array([object()], dtype=object))
    with pytest.raises(ioda.IODAError, match="not a readable learned metric file"):
        Learned.load(evil)
    arrays = dict(np.load(path))
    np.savez(tmp_path / "missing.npz", **{k: v for k, v in arrays.items() if k != "bias_1"})
    with pytest.raises(ioda.IODAError, match=r"incomplete learned metric file: missing \['bias_1'\]"):
        Learned.load(tmp_path / "missing.npz")
    np.savez(tmp_path / "shapes.npz", **{**arrays, "weight_1": np.zeros((3, 64))})
    with pytest.raises(ioda.IODAError, match="inconsistent weight shapes"):
        Learned.load(tmp_path / "shapes.npz")
    np.savez(tmp_path / "nan.npz", **{**arrays, "bias_0": np.full(64, np.nan)})
    with pytest.raises(ioda.IODAError, match="non-finite"):
        Learned.load(tmp_path / "nan.npz")
    with pytest.raises(ioda.IODAError, match="no learned metric file"):
        Learned.load(tmp_path / "absent.npz")


def test_a_learned_metric_file_of_another_format_is_refused(tmp_path, random_states, tampered_npz):
    """Mutation: `shape != () or str(format) != _FORMAT` as `and` (a scalar format string of
    another version would pass)."""
    from ioda.plugins.metrics.learned import Learned

    path = Learned(hidden_dims=(8,), embed_dim=4, epochs=1).fit(random_states()).save(tmp_path / "m.npz")
    with pytest.raises(ioda.IODAError, match="not an ioda learned metric file"):
        Learned.load(tampered_npz(path, format="ioda-learned-metric-0"))


def test_the_command_line_trains_and_writes_weights(tmp_path, capsys):
    history = trajectories(300, 3, seed=0).save(tmp_path / "D.npz")
    out = tmp_path / "phi.npz"
    assert main(["--history", str(history), "--out", str(out), "--epochs", "2", "--seed", "1"]) == 0
    assert "wrote" in capsys.readouterr().out
    assert Learned.load(out).dim_ == 3
    assert main(["--history", str(tmp_path / "absent.npz"), "--out", str(out)]) == 2
    assert "no history file" in capsys.readouterr().err


# -- the command line and `load`, option by option (the survivors of issue 24's mutation run) --


def test_each_command_line_option_reaches_the_metric(tmp_path, capsys):
    """--epochs, --seed, --window and --embed-dim each change what is trained, exactly as the
    same parameters of `Learned` do; the summary line names the history and the losses."""
    states = trajectories(240, 3, seed=2)
    actions = np.random.default_rng(0).normal(size=(len(states), 2))
    history = ioda.History(states.states, states.episode_ids, actions=actions).save(tmp_path / "D.npz")
    out = tmp_path / "phi.npz"
    assert main(["--history", str(history), "--out", str(out), "--epochs", "3", "--seed", "4",
                 "--window", "2", "--embed-dim", "5", "--threads", "1"]) == 0
    printed = capsys.readouterr().out
    got = Learned.load(out)
    direct = Learned(epochs=3, seed=4, window=2, embed_dim=5).fit_history(ioda.History.load(history))
    assert (got.window, got.embed_dim, len(got.losses_)) == (2, 5, 3)
    np.testing.assert_allclose(got.embed(states.states[:20]), direct.embed(states.states[:20]), rtol=1e-6)
    assert printed.startswith(f"trained on 240 states ({states.n_episodes} episodes, actions used): "
                              f"loss {direct.losses_[0]:.4f} -> {direct.losses_[-1]:.4f}; wrote {out}")


def test_the_command_line_defaults_are_the_metrics_defaults(tmp_path, capsys):
    history = trajectories(200, 2, seed=3).save(tmp_path / "D.npz")
    out = tmp_path / "phi.npz"
    assert main(["--history", str(history), "--out", str(out), "--epochs", "1"]) == 0
    assert "actions absent" in capsys.readouterr().out
    defaults = Learned.default_params()
    got = Learned.load(out)
    assert (got.window, got.embed_dim) == (defaults["window"], defaults["embed_dim"])
    direct = Learned(epochs=1).fit_history(ioda.History.load(history))
    np.testing.assert_allclose(got.embed(direct.mean_[None]), direct.embed(direct.mean_[None]), rtol=1e-6)


def test_the_command_line_says_what_it_is_and_refuses_bad_input(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    text = capsys.readouterr().out
    assert text.startswith("usage: python -m ioda.plugins.metrics.learned")
    assert "Train a learned metric on a saved history and write its weights." in text
    assert "history .npz (as written by History.save)" in text and "torch threads" in text
    with pytest.raises(SystemExit):
        main(["--out", str(tmp_path / "x.npz")])  # --history is required
    assert "--history" in capsys.readouterr().err
    history = trajectories(100, 2, seed=0).save(tmp_path / "D.npz")
    assert main(["--history", str(history), "--out", str(tmp_path / "x.npz"), "--epochs", "0"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "epochs" in err and "0" in err
    assert not (tmp_path / "x.npz").exists()


@pytest.mark.parametrize("change, shown", [
    ({"mean": np.zeros(0)}, "mean (0,)"),  # dim 0: `dim > 0`, not `dim >= 0`
    ({"mean": np.zeros((3, 1))}, "mean (3, 1)"),
    ({"scale": np.ones(4)}, "scale (4,)"),
    ({"scale": np.array([1.0, 0.0, 1.0])}, "scale (3,)"),  # a zero scale divides by 0
    ({"window": np.array(0)}, "window ()"),
    ({"window": np.array([2])}, "window (1,)"),
    ({"window": np.array(2.0)}, "window ()"),  # a float window
    ({"bias_0": np.zeros(7)}, "biases [(7,)"),
])
def test_load_refuses_each_inconsistent_shape_naming_the_shapes(tmp_path, tampered_npz, change, shown):
    states = trajectories(120, 2, seed=1).states
    path = Learned(hidden_dims=(8,), embed_dim=4, epochs=1).fit(states).save(tmp_path / "m.npz")
    with pytest.raises(ioda.IODAError, match=r"^m\.npz has inconsistent weight shapes: mean ") as info:
        Learned.load(tampered_npz(path, **change))
    assert shown in str(info.value)
    assert "weights [(2, 8), (8, 4)]" in str(info.value)


def test_load_reads_back_every_attribute(tmp_path):
    states = trajectories(120, 2, seed=1).states
    metric = Learned(hidden_dims=(8, 6), embed_dim=4, epochs=2, window=3).fit(states)
    loaded = Learned.load(metric.save(tmp_path / "m.npz"))
    assert (loaded.hidden_dims, loaded.embed_dim, loaded.window) == ((8, 6), 4, 3)
    assert loaded.weights == str(tmp_path / "m.npz") and loaded.dim_ == states.shape[1]
    assert loaded.losses_ == pytest.approx(metric.losses_)
    for a, b in zip(loaded.weights_ + loaded.biases_, metric.weights_ + metric.biases_, strict=True):
        assert a.dtype == np.float64
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(loaded.mean_, metric.mean_)
    np.testing.assert_array_equal(loaded.scale_, metric.scale_)


def test_bad_parameters_and_inputs_are_named_with_their_value():
    """The messages of the checks (issue 24's fresh mutation sample: owner, name and minimum dropped)."""
    X = trajectories(60, 2, seed=0).states
    with pytest.raises(ioda.IODAError, match=r"^learned: embed_dim must be an integer >= 1, got 0 \(int\)$"):
        Learned(embed_dim=0).fit(X)
    with pytest.raises(ioda.IODAError, match=r"^learned: weights must be a non-empty string, got 5 \(int\)$"):
        Learned(weights=5).fit(X)
    with pytest.raises(ioda.IODAError, match=r"^history must hold at least 2 row\(s\), got 1$"):
        Learned(epochs=1).fit(X[:1])
    bad = np.ones((len(X), 1))
    bad[3, 0] = np.nan
    with pytest.raises(ioda.IODAError, match=r"^actions must be finite; row 3 column 0 is nan"):
        Learned(epochs=1).fit_history(ioda.History(X, actions=bad))
