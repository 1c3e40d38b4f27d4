"""The hulltree search and the step's tracker: exact answers, in control-loop order or not."""

import numpy as np
import pytest

import ioda
from ioda.core.base import Search, Tracker
from ioda.core.synthetic import far_states, outward_walks, trajectories


@pytest.fixture(scope="module")
def history():
    return trajectories(3000, 5, steps=60, seed=4)


def brute(history, metric="l1"):
    m = ioda.create("metric", metric).fit(history.states)
    return ioda.create("search", "brute").fit(history.states, m)


@pytest.mark.parametrize("metric", ["l1", "l2", "mahalanobis"])
@pytest.mark.parametrize("dim", [1, 9, 17])
def test_exact_on_far_states_in_any_dimension(metric, dim):
    h = trajectories(1200, dim, steps=40, seed=dim)
    m = ioda.create("metric", metric).fit(h.states)
    s = ioda.create("search", "hulltree", leaf_size=8).fit(h.states, m)
    Q = np.concatenate([far_states(h, 30, seed=1), outward_walks(h, 3, 10, seed=2).reshape(-1, dim)])
    got, want = s.query(Q, 4), brute(h, metric).query(Q, 4)
    np.testing.assert_allclose(got[0], want[0], rtol=1e-12, atol=1e-12)


def test_ties_go_to_the_lower_index_whatever_the_seed():
    states = np.repeat(np.arange(40.0)[:, None] * [1.0, 2.0], 3, axis=0)  # every state 3 times
    h = ioda.History(states)
    m = ioda.create("metric", "l1").fit(states)
    s = ioda.create("search", "hulltree", leaf_size=2).fit(states, m)
    q = np.array([[100.0, 100.0]])
    _, idx = s.query(q, 2)
    assert idx.tolist() == [[117, 118]]
    tracker = s.tracker()
    tracker.query(np.array([[0.2, 0.1]]))  # seeds the tracker with rows next to 0
    assert tracker.query(q, 2)[1].tolist() == [[117, 118]]
    assert h.states[117].tolist() == [39.0, 78.0]


def test_the_step_tracks_by_default_and_answers_as_without(history):
    tracked = ioda.build(history, detector="knn", metric="l1", search="hulltree")
    plain = ioda.build(history, detector="knn", metric="l1", search="hulltree", track=False)
    assert tracked.tracking and not plain.tracking
    for walk in outward_walks(history, 3, 30, seed=5):
        tracked.reset()
        for q in walk:
            a, b = tracked.imagine(q), plain.imagine(q)
            np.testing.assert_array_equal(a[0], b[0])
            np.testing.assert_array_equal(a[2]["index"], b[2]["index"])
            np.testing.assert_array_equal(a[2]["score"], b[2]["score"])


def test_a_search_that_does_not_track_is_queried_as_before(history):
    step = ioda.build(history, detector="knn", metric="l1", search="kdtree")
    assert not step.tracking
    step.reset()  # nothing to forget
    with pytest.raises(ioda.IODAError, match="search 'kdtree' does not track queries"):
        step.search.tracker()


class Spy(Tracker):
    def __init__(self, search):
        self.search, self.calls, self.resets = search, [], 0

    def reset(self):
        self.resets += 1

    def query(self, X, k=1):
        self.calls.append(len(X))
        return self.search.query(X, k)


class SpiedBrute(Search):
    """Brute force that declares `tracks`, with a tracker that records how it is used."""

    name = "spied_brute"
    tracks = True
    supported_p = None

    def fit(self, states, metric):
        self.inner_ = ioda.create("search", "brute").fit(states, metric)
        self.metric_, self.n_, self.dim_ = metric, len(states), states.shape[1]
        return self

    def query(self, X, k=1):
        return self.inner_.query(X, k)

    def tracker(self):
        self.spy_ = Spy(self)
        return self.spy_


def test_the_step_uses_the_tracker_for_single_states_and_resets_it(history):
    metric = ioda.create("metric", "l1").fit(history.states)
    search = SpiedBrute().fit(history.states, metric)
    detector = ioda.create("detector", "iforest").fit(history.states)
    step = ioda.IODA(detector, search, history, metric=metric)
    far = far_states(history, 3, seed=7)
    spy = search.spy_
    for q in far:
        step.imagine(q)
    step.imagine(far)  # a batch goes to search.query, not to the tracker
    step.reset()
    assert spy.calls == [1, 1, 1] and spy.resets == 1
    assert not ioda.IODA(detector, search, history, track=False).tracking


@pytest.mark.parametrize("leaf_size", [0, 2.5, "8", True])
def test_a_bad_leaf_size_is_refused_by_value(history, leaf_size):
    metric = ioda.create("metric", "l1").fit(history.states)
    with pytest.raises(ioda.IODAError, match=f"leaf_size must be an integer >= 1, got {leaf_size!r}"):
        ioda.create("search", "hulltree", leaf_size=leaf_size).fit(history.states, metric)


def test_a_tracker_refuses_k_out_of_range(history):
    metric = ioda.create("metric", "l1").fit(history.states)
    tracker = ioda.create("search", "hulltree").fit(history.states, metric).tracker()
    with pytest.raises(ioda.IODAError, match="k must be between 1 and the history size 3000, got 0"):
        tracker.query(history.states[:1], 0)


def test_the_controller_resets_the_tracker_when_an_episode_starts(history):
    from ioda.core.controller import Controller
    from ioda.core.partition import Partition

    metric = ioda.create("metric", "l1").fit(history.states)
    search = SpiedBrute().fit(history.states, metric)
    detector = ioda.create("detector", "iforest").fit(history.states)
    step = ioda.IODA(detector, search, history, metric=metric)
    controller = Controller(lambda obs: np.zeros(3), Partition(user_axes=[0], action_dim=3),
                            "ioda", ioda=step)
    controller.reset()
    assert search.spy_.resets == 1
    controller.act(far_states(history, 1, seed=2)[0], np.zeros(1))
    controller.reset()
    assert search.spy_.resets == 2
