"""IODA.extend: a step grown by rollouts equals a step built on the grown D."""

import threading

import numpy as np
import pytest

import ioda
from ioda.core.base import Detector
from ioda.core.errors import IODAError
from ioda.core.extend import BufferedSearch
from ioda.core.history import History
from ioda.core.plugins import create
from ioda.core.synthetic import far_states, trajectories
from ioda.testing.detectors import check_extend_follows_strategy

D = trajectories(1500, 3, steps=50, seed=0)  # 30 episodes
OLD = History(D.states[:900], D.episode_ids[:900], D.next_states[:900])
NEW = History(D.states[900:], D.episode_ids[900:], D.next_states[900:])
GROWN = OLD.extended(NEW)
Q = np.concatenate([D.states[::37] + 0.02, far_states(D, 20, seed=1)])
EXACT = [("brute", {}), ("kdtree", {}), ("hulltree", {}), ("faiss", {"index": "flat"})]


def _same(a, b, exact=True):
    """Two imagine answers agree: identical (exact), or to rounding (the buffer's arithmetic)."""
    (sa, oa, ia), (sb, ob, ib) = a, b
    np.testing.assert_array_equal(oa, ob)
    np.testing.assert_array_equal(ia["index"], ib["index"])
    if exact:
        np.testing.assert_array_equal(sa, sb)
        np.testing.assert_array_equal(ia["distance"], ib["distance"])
        np.testing.assert_array_equal(ia["score"], ib["score"])
    else:
        np.testing.assert_allclose(ia["distance"], ib["distance"], rtol=1e-5, equal_nan=True)
        np.testing.assert_allclose(ia["score"], ib["score"], rtol=1e-5)


@pytest.mark.parametrize("search, params", EXACT, ids=[s for s, _ in EXACT])
def test_exact_search_grown_step_equals_step_built_on_grown_d(search, params):
    step = ioda.build(OLD, "knn", "l1", search, search_params=params)
    scratch = ioda.build(GROWN, "knn", "l1", search, search_params=params)
    step.extend(NEW)
    # At once (old index + buffer, or already swapped): the same states, to rounding.
    _same(step.imagine(Q), scratch.imagine(Q), exact=False)
    step.wait()
    assert not step.pending
    _same(step.imagine(Q), scratch.imagine(Q))
    assert step.detector.threshold_ == scratch.detector.threshold_
    assert step.provenance == scratch.provenance
    np.testing.assert_array_equal(step.history.states, GROWN.states)
    np.testing.assert_array_equal(step.history.episode_ids, GROWN.episode_ids)


@pytest.mark.parametrize("search, params", [*EXACT, ("faiss", {"index": "hnsw"})],
                         ids=[*[s for s, _ in EXACT], "hnsw"])
def test_buffered_search_is_exact_over_old_index_and_new_states(search, params):
    metric = create("metric", "l2").fit(OLD.states)
    base = create("search", search, **params).fit(OLD.states, metric)
    buffered = BufferedSearch(base, NEW.states, metric, len(OLD))
    truth = create("search", "brute").fit(GROWN.states, metric).query(Q, 4)
    got = buffered.query(Q, 4)
    if base.exact:
        np.testing.assert_array_equal(got[1], truth[1])
        np.testing.assert_allclose(got[0], truth[0], rtol=1e-5)  # faiss: float32
    else:  # the buffer is exact; the HNSW base finds most of its own part
        assert np.isclose(got[0][:, 0], truth[0][:, 0], rtol=1e-5).mean() >= 0.9
    single = buffered.query(Q[0], 1)
    assert single[1][0, 0] == got[1][0, 0]


def test_hnsw_grows_by_insertion_with_recall_stated():
    """HNSW is approximate: the grown graph (old graph plus inserted states) is not the graph
    of a fit on the grown D, so answers are compared with brute force, not with a refit:
    recall@1 at least 0.9 over D's neighbourhood and far states."""
    step = ioda.build(OLD, "always", "l1", "faiss", search_params={"index": "hnsw"})
    step.extend(NEW, background=False)
    truth = create("search", "brute").fit(GROWN.states, step.metric).query(Q, 1)[0][:, 0]
    got = step.imagine(Q)[2]["distance"]
    assert np.isclose(got, truth, rtol=1e-5).mean() >= 0.9
    assert step.search.index_.ntotal == len(GROWN)


POLICY = (lambda s: s * np.abs(s))  # noqa: E731 - the probe policies of the detectors' tests
DETECTORS = [
    ("iforest", {}), ("deep_svdd", {"epochs": 2}), ("pyod", {}), ("never", {}), ("always", {}),
    ("window", {"inner": "iforest"}), ("action_spread", {}),
    ("value_gate", {"critic": lambda s, a: -np.square(a).sum(1)}),
]


@pytest.mark.parametrize("detector, params", DETECTORS, ids=[d for d, _ in DETECTORS])
def test_refit_detector_after_wait_equals_detector_built_on_grown_d(detector, params):
    """Same parameters, same seed: the background refit is the fit on the grown D."""
    kw = dict(detector_params=params, policy=POLICY)
    step = ioda.build(OLD, detector, "l1", "kdtree", **kw)
    old_detector = step.detector
    before = old_detector.score(Q)
    step.extend(NEW).wait()
    scratch = ioda.build(GROWN, detector, "l1", "kdtree", **kw)
    step.reset()
    scratch.reset()
    _same(step.imagine(Q), scratch.imagine(Q))
    assert step.detector.threshold_ == scratch.detector.threshold_
    np.testing.assert_array_equal(old_detector.score(Q), before)  # refitted a copy


@pytest.mark.parametrize("detector", ["iforest", "knn"])
def test_conformal_calibration_is_redone_on_the_grown_d(detector):
    calibration = {"method": "conformal", "alpha": 0.1, "bin_steps": 10}
    step = ioda.build(OLD, detector, "l1", "kdtree", calibration=calibration)
    step.extend(NEW, background=False)
    scratch = ioda.build(GROWN, detector, "l1", "kdtree", calibration=calibration)
    for s in (step, scratch):
        s.reset()
    _same(step.imagine(Q), scratch.imagine(Q))
    np.testing.assert_array_equal(step.detector.time_thresholds_, scratch.detector.time_thresholds_)
    assert step.provenance["calibration"] == scratch.provenance["calibration"]


def test_several_extensions_during_a_refit_all_end_in_the_grown_d():
    step = ioda.build(OLD, "iforest", "l1", "hulltree")
    parts = [History(NEW.states[i:i + 100], NEW.episode_ids[i:i + 100],
                     NEW.next_states[i:i + 100]) for i in range(0, len(NEW), 100)]
    for part in parts:
        step.extend(part)
    step.wait()
    scratch = ioda.build(OLD.extended(NEW), "iforest", "l1", "hulltree")
    _same(step.imagine(Q), scratch.imagine(Q))
    assert len(step.history) == len(GROWN)


def test_extending_while_another_thread_imagines_never_mixes_states():
    """Every answer is the exact nearest state of one of the D's the step went through."""
    step = ioda.build(OLD, "always", "l1", "hulltree")
    cuts = [900, 1000, 1100, 1200, 1500]
    brute = [create("search", "brute").fit(GROWN.states[:c], step.metric) for c in cuts]
    answers, stop = [], threading.Event()

    def control():
        i = 0
        while not stop.is_set():
            q = Q[i % len(Q)]
            out, _, info = step.imagine(q)
            answers.append((i % len(Q), out[0].copy(), info["distance"][0], info["index"][0]))
            i += 1

    thread = threading.Thread(target=control)
    thread.start()
    for a, b in zip(cuts[:-1], cuts[1:], strict=True):
        step.extend(History(GROWN.states[a:b], GROWN.episode_ids[a:b], GROWN.next_states[a:b]))
    step.wait()
    stop.set()
    thread.join()
    assert len(answers) > 50
    truths = np.array([s.query(Q, 1)[0][:, 0] for s in brute])  # (cuts, queries)
    for q, state, distance, index in answers:
        np.testing.assert_array_equal(state, GROWN.states[index])  # the state at that index
        assert np.isclose(truths[:, q], distance, rtol=1e-9).any()  # nearest in some D
    _same(step.imagine(Q), ioda.build(GROWN, "always", "l1", "hulltree").imagine(Q))


@pytest.mark.parametrize("bad, match", [
    (np.ones((5, 4)), "dimension 4"),
    (np.array([[0.0, np.nan, 1.0]]), "NaN|finite"),
    (np.empty((0, 3)), "at least 1|rows"),
    (History(np.ones((3, 3))), "records next_states"),
])
def test_bad_rollouts_refused_and_step_unchanged(bad, match):
    step = ioda.build(OLD, "knn", "l1", "brute")
    with pytest.raises(IODAError, match=match):
        step.extend(bad)
    assert len(step.history) == len(OLD) and not step.pending
    with pytest.raises(IODAError, match="background must be"):
        step.extend(NEW, background="yes")


def test_a_failed_background_refit_is_reported_and_the_buffer_keeps_serving():
    step = ioda.build(OLD, "always", "l1", "faiss")
    far = np.full((3, 3), 1e200)  # beyond float32 in the faiss frame: its insertion fails
    step.extend(History(far, next_states=far), background=True)
    with pytest.raises(IODAError, match="failed in the background.*float32"):
        step.wait()
    assert len(step.history) == len(OLD) + 3  # the old index and the buffer serve the grown D
    _same(step.imagine(Q[:20]), ioda.build(OLD, "always", "l1", "faiss").imagine(Q[:20]))


class RunningMean(Detector):
    """A third party's incremental detector: distance to the running mean of D."""

    name = "running_mean"
    extend_strategy = "incremental"

    def _fit(self, X):
        self.n_, self.mean_ = len(X), X.mean(0)

    def _score(self, X):
        return np.abs(X - self.mean_).sum(1)

    def partial_fit(self, X):
        total = self.mean_ * self.n_ + X.sum(0)
        self.n_ += len(X)
        self.mean_ = total / self.n_
        self.threshold_ = float(self.threshold_)  # kept: a real one would recalibrate
        return self


class Unknown(RunningMean):
    name = "unknown_strategy"
    extend_strategy = "sometimes"


def test_conformance_check_covers_an_incremental_third_party_detector():
    check_extend_follows_strategy(RunningMean)


def test_conformance_check_and_step_refuse_an_unknown_strategy():
    with pytest.raises(AssertionError, match="extend_strategy must be one of"):
        check_extend_follows_strategy(Unknown)
    with pytest.raises(IODAError, match="extend_strategy='sometimes'"):
        ioda.IODA(Unknown().fit(OLD.states), create("search", "brute").fit(
            OLD.states, create("metric", "l1").fit(OLD.states)), OLD)


def test_brute_insertion_leaves_the_old_search_and_a_sibling_intact():
    metric = create("metric", "l1").fit(GROWN.states)
    old = create("search", "brute").fit(OLD.states, metric)
    before = old.query(Q, 2)
    a = old.grown(GROWN.states, metric, len(OLD))
    other = np.concatenate([OLD.states, NEW.states[::-1]])
    b = old.grown(other, metric, len(OLD))  # a second growth of the same search
    a2 = a.grown(np.concatenate([GROWN.states, OLD.states[:5] + 9.0]), metric, len(GROWN))
    for s, states in ((old, OLD.states), (a, GROWN.states), (b, other)):
        truth = create("search", "brute").fit(states, metric).query(Q, 2)
        np.testing.assert_array_equal(s.query(Q, 2)[1], truth[1])
    np.testing.assert_array_equal(old.query(Q, 2)[1], before[1])
    assert a2.n_ == len(GROWN) + 5 and a.n_ == len(GROWN)
