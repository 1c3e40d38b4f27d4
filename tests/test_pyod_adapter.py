"""The PyOD adapter: a default without the one-axis blind spot, and no model whose score of a
state depends on the batch it is scored in (a control step scores one state at a time)."""

import numpy as np
import pytest

import ioda
from ioda.plugins.detectors import pyod_adapter
from ioda.plugins.detectors.pyod_adapter import BATCH_DEPENDENT, PER_STATE, PyOD


@pytest.fixture(scope="module")
def gaussian():
    return np.random.default_rng(0).normal(size=(1000, 3))


def test_the_default_flags_a_state_far_out_along_one_axis(gaussian):
    """HBOS (the old default) scores [1e6, 0, 0] like an edge state of D and never flags it."""
    det = PyOD().fit(gaussian)
    assert det.model == "KNN"
    spikes = np.array([[1e6, 0, 0], [0, -1e6, 0], [0, 0, 8.0]])
    assert det.predict(spikes).all()
    assert det.predict(gaussian).mean() < 0.05


def test_the_default_flags_other_states_on_a_constant_history():
    """On a constant history HBOS and isolation forests score every state alike."""
    det = PyOD().fit(np.zeros((200, 3)))
    assert det.predict(np.array([[0.5, 0.0, 0.0], [0.0, 0.0, -3.0]])).all()
    assert not det.predict(np.zeros((1, 3))).any()


@pytest.mark.parametrize("model", ["HBOS", "IForest"])
def test_hbos_and_the_isolation_forest_have_the_documented_blind_spot(gaussian, model):
    """What the docstrings and docs/safety.md say: the blind spot is real, not a figure of speech."""
    det = PyOD(model=model).fit(gaussian)
    assert not det.predict(np.array([[1e6, 0.0, 0.0]])).any()
    assert "far out along" in pyod_adapter.__doc__ and model in pyod_adapter.__doc__


def test_the_threshold_comes_from_pyods_own_scores_of_d(gaussian):
    """PyOD's KNN scores D leaving each state out of its own neighbours; scoring D with
    decision_function would count each state as its own nearest neighbour."""
    det = PyOD(quantile=0.9).fit(gaussian)
    np.testing.assert_array_equal(det.decision_scores_, det.model_.decision_scores_)
    assert det.threshold_ == pytest.approx(np.quantile(det.model_.decision_scores_, 0.9))
    assert det.threshold_ > np.quantile(det.score(gaussian), 0.9)


@pytest.mark.parametrize("model", ["LMDD", "ROD", "SOS"])
def test_a_model_that_scores_a_batch_against_itself_is_refused_by_name(gaussian, model):
    with pytest.raises(ioda.IODAError, match=rf"PyOD {model} cannot serve ioda: it scores a batch "
                                             r"against itself.*one state per control step"):
        PyOD(model=model).fit(gaussian[:200])


@pytest.mark.parametrize("model, listed", [("ECOD", PER_STATE), ("ROD", BATCH_DEPENDENT)])
def test_an_unlisted_batch_dependent_model_is_caught_at_fit(gaussian, monkeypatch, model, listed):
    """The lists are what PyOD ships today; a new class of the kind is refused by measurement."""
    monkeypatch.delitem(listed, model)
    with pytest.raises(ioda.IODAError, match=rf"PyOD {model} scores a state differently alone"):
        PyOD(model=model).fit(gaussian[:200])


def test_refused_and_per_state_models_exist_in_pyod():
    """Every name in the lists is a PyOD class (a typo would refuse nothing)."""
    for model in [*BATCH_DEPENDENT, *PER_STATE]:
        assert pyod_adapter._pyod_class(model).__name__ == model


@pytest.mark.parametrize("model", ["KNN", "PCA", "HBOS"])
def test_accepted_models_score_a_state_alone_as_in_a_batch(gaussian, model):
    det = PyOD(model=model).fit(gaussian[:300])
    batch = np.concatenate([gaussian[300:310], gaussian[:5] * 4])
    np.testing.assert_allclose(det.score(batch), [det.score(s)[0] for s in batch], rtol=1e-9)


def test_a_pyod_fit_error_is_an_iodaerror_naming_the_model(gaussian):
    with pytest.raises(ioda.IODAError, match=r"bad params for PyOD KNN .*\(50 states\): .*n_neighbors"):
        PyOD(model="KNN", params={"n_neighbors": 0}).fit(gaussian[:50])


@pytest.mark.parametrize("model", sorted(PER_STATE))
def test_ecod_and_copod_score_each_state_against_d_alone(model):
    """Issue 24: refused by name before. A batch's scores equal each state scored alone, and
    equal PyOD's score of that state as the last row of a model fitted on D and it (an
    independent route: PyOD's fit scores its training rows without a stored X_train)."""
    import importlib

    rng = np.random.default_rng(3)
    mix = np.array([[1.0, 0.0, 0.0], [0.8, 0.6, 0.0], [0.0, -0.5, 2.0]])  # correlated axes
    history = rng.normal(size=(150, 3)) @ mix
    fresh = rng.normal(size=(6, 3)) @ mix  # new draws from D's distribution
    states = np.concatenate([fresh, history[:2], history[:2] + 5.0, [[40.0, -40.0, 40.0]]])
    det = PyOD(model=model, quantile=0.9).fit(history)
    batch = det.score(states)
    alone = np.array([det.score(s)[0] for s in states])
    cls = getattr(importlib.import_module(f"pyod.models.{model.lower()}"), model)
    pyod_own = np.array([cls().fit(np.vstack([history, s])).decision_scores_[-1] for s in states])
    np.testing.assert_allclose(batch, alone, rtol=1e-12)
    np.testing.assert_allclose(batch, pyod_own, rtol=1e-9)
    assert det.predict(states[-1:]).all() and not det.predict(np.zeros((1, 3))).any()
    np.testing.assert_array_equal(det.decision_scores_, cls().fit(history).decision_scores_)
