"""The checks of the [`Detector`][ioda.core.base.Detector] contract, one function per rule.

Each runs on its own ([ioda.testing][] says what they take):

```python
from ioda.testing.detectors import check_far_states_flagged

check_far_states_flagged(MyDetector)
```

[detector_checks][ioda.testing.detectors.detector_checks] yields the ones that apply, on one
[DetectorCase][ioda.testing.detectors.DetectorCase].
"""

from __future__ import annotations

import functools
from collections.abc import Iterator

import numpy as np

from ioda.core.base import Detector
from ioda.core.errors import IODAError, NotFittedError
from ioda.core.plugins import create
from ioda.core.synthetic import far_states, trajectories
from ioda.core.validation import check_int
from ioda.testing.common import (
    Check,
    PluginCase,
    case_of,
    check_clone,
    check_name,
    expect_error,
    expect_valid,
    named,
)


class DetectorCase(PluginCase):
    """A detector to check, with a synthetic history ``X`` and states ``far`` far from it.

    The detector and `params` are taken as by [PluginCase][ioda.testing.common.PluginCase];
    `dim` and `seed` set the history's state dimension and seed. The detector is fitted
    once, when a check first needs it.
    """

    base = Detector

    def __init__(self, detector, *, params: dict | None = None, dim: int = 4, seed: int = 0):
        super().__init__(detector, params)
        history = trajectories(600, dim, steps=60, seed=seed)
        self.history = history
        self.X = history.states
        self.far = far_states(history, 50, seed=seed)

    @functools.cached_property
    def fitted(self) -> Detector:
        """The detector fitted on ``X`` (shared by the checks that only read it)."""
        det = self.fresh()
        det.fit(self.X)
        return det

    @functools.cached_property
    def scores(self) -> np.ndarray:
        """The fitted detector's scores of ``X``."""
        return np.asarray(self.fitted.score(self.X))


def _case(detector, options) -> DetectorCase:
    return case_of(detector, DetectorCase, options)


def check_unfitted_score_raises(detector, **options) -> None:
    """``score`` before ``fit`` raises [ioda.NotFittedError][]."""
    case = _case(detector, options)
    expect_error(NotFittedError, lambda: case.fresh().score(case.X[:3]),
                 "score before fit must raise ioda.NotFittedError")


def check_fit_returns_self(detector, **options) -> None:
    """``fit`` returns the detector."""
    case = _case(detector, options)
    det = case.fresh()
    if det.fit(case.X) is not det:
        raise AssertionError("fit must return self")


def check_threshold(detector, **options) -> None:
    """``fit`` sets ``threshold_`` to a finite float."""
    threshold = getattr(_case(detector, options).fitted, "threshold_", None)
    if not isinstance(threshold, float | np.floating) or not np.isfinite(threshold):
        raise AssertionError(f"fit must set threshold_ to a finite float, got {threshold!r}")


def check_score_shape(detector, **options) -> None:
    """``score`` gives one finite value per state."""
    case = _case(detector, options)
    s = case.scores
    if s.shape != (len(case.X),) or not np.isfinite(s).all():
        raise AssertionError(f"score must return ({len(case.X)},) finite values, got {s.shape}")


def check_predict(detector, **options) -> None:
    """``predict(X)`` is ``score(X) > threshold_``, as a bool array."""
    case = _case(detector, options)
    det, X = case.fitted, case.X
    flags = np.asarray(det.predict(X))
    if flags.dtype != bool or flags.shape != (len(X),):
        raise AssertionError(f"predict must return ({len(X)},) bool, got {flags.dtype} {flags.shape}")
    if not np.array_equal(flags, case.scores > det.threshold_):
        raise AssertionError("predict(X) must be score(X) > threshold_")


def check_decision_function(detector, **options) -> None:
    """``decision_function(X)`` equals ``score(X)``."""
    case = _case(detector, options)
    if not np.allclose(case.fitted.decision_function(case.X), case.scores, rtol=1e-9, atol=1e-12):
        raise AssertionError("decision_function(X) must equal score(X)")


def check_single_state(detector, **options) -> None:
    """A single ``(d,)`` state scores like the first row of a batch."""
    case = _case(detector, options)
    single = np.asarray(case.fitted.score(case.X[0]))
    if single.shape != (1,) or not np.isclose(single[0], case.scores[0], rtol=1e-6, atol=1e-9):
        raise AssertionError("a single (d,) state must score like the first row of a batch")


def check_scores_one_state_at_a_time(detector, **options) -> None:
    """Each state scores alone as it scores in a batch.

    A control step scores one state: a score that depends on the batch (PyOD's ECOD)
    is not the score the step sees.
    """
    case = _case(detector, options)
    det = case.fitted
    Q = np.concatenate([case.X[::75] + 0.01, case.far[:4]])
    alone = np.array([np.asarray(det.score(q)).reshape(-1)[0] for q in Q])
    if not np.allclose(np.asarray(det.score(Q)), alone, rtol=1e-6, atol=1e-9):
        raise AssertionError("each state must score alone as it scores in a batch")


def check_far_states_score_higher(detector, **options) -> None:
    """States far from D score above the 90th percentile of D's scores (median)."""
    case = _case(detector, options)
    s, far_scores = case.scores, np.asarray(case.fitted.score(case.far))
    if not np.median(far_scores) > np.quantile(s, 0.9):
        raise AssertionError(
            f"states far from D must score above D: median far score {np.median(far_scores):.4g} "
            f"<= 90th percentile on D {np.quantile(s, 0.9):.4g}"
        )


def check_far_states_flagged(detector, **options) -> None:
    """More than 90% of the states far from D are flagged OOD."""
    case = _case(detector, options)
    share = np.asarray(case.fitted.predict(case.far)).mean()
    if not share > 0.9:
        raise AssertionError(f"only {share:.0%} of far states were flagged OOD")


def check_fit_idempotent(detector, **options) -> None:
    """Fitting again with the same parameters gives the same scores."""
    case = _case(detector, options)
    again = case.fresh().fit(case.X).score(case.X)
    if not np.allclose(again, case.scores, rtol=1e-5, atol=1e-8):
        raise AssertionError("fitting twice with the same parameters must give the same scores")


def check_nan_refused(detector, **options) -> None:
    """A NaN state raises [ioda.IODAError][]."""
    case = _case(detector, options)
    bad = case.X[:3].copy()
    bad[1, 0] = np.nan
    expect_error(IODAError, lambda: case.fitted.score(bad), "a NaN state must raise IODAError")


def check_wrong_dimension_refused(detector, **options) -> None:
    """A state of another dimension than D's raises [ioda.IODAError][]."""
    case = _case(detector, options)
    expect_error(IODAError, lambda: case.fitted.score(case.X[:3, :-1]),
                 "a wrong state dimension must raise IODAError")


def check_one_row_history_refused(detector, **options) -> None:
    """Fitting on a one-row history raises [ioda.IODAError][]."""
    case = _case(detector, options)
    expect_error(IODAError, lambda: case.fresh().fit(case.X[:1]), "a 1-row history must raise IODAError")


def check_shared_search_scores_match(detector, **options) -> None:
    """A detector declaring ``shares_search`` scores from the search's distances as ``score`` does."""
    case = _case(detector, options)
    X = case.X
    metric = create("metric", "l1").fit(X)
    search = create("search", "brute").fit(X, metric)
    det = case.fresh()
    if det.fit_with_search(X, search) is not det:
        raise AssertionError("fit_with_search must return self")
    k = expect_valid(check_int, "k (of a detector that shares a search)", det.k, low=1, high=len(X) - 1,
                     owner=det)
    if not np.isfinite(det.threshold_):
        raise AssertionError(f"fit_with_search must set a finite threshold_, got {det.threshold_}")
    Q = np.concatenate([X[::50] + 0.01, case.far[:10]])
    shared = det.score_from_distances(search.query(Q, k)[0])
    if not np.allclose(shared, det.score(Q), rtol=1e-6, atol=1e-9):
        raise AssertionError("score_from_distances(search.query(X, k)[0]) must equal score(X)")


def _fitted_on(det: Detector, history, search) -> Detector:
    """`det` fitted on `history` as ioda.build fits it (through `search` if it shares one)."""
    traits = type(det)
    if traits.fits_history or traits.needs_policy:
        return det.fit_history(history, None)
    if traits.shares_search:
        return det.fit_with_search(history.states, search)
    return det.fit(history.states)


def check_extend_follows_strategy(detector, **options) -> None:
    """[IODA.extend][ioda.core.step.IODA.extend] works as the declared `extend_strategy` says.

    A step built on the first episodes of D is extended by the rest. Every strategy: the
    detector the step had is left unchanged, and once `wait()` returns the step's
    threshold is finite. `exact`: the step's scores are, at once, those of the detector
    fitted on the whole D; after `wait()` its threshold is too. `refit`: after `wait()`
    the scores and threshold are those of the detector fitted on the whole D (same
    parameters, same seed). `incremental`: after `wait()` far states are still flagged
    (unless `baseline`).
    """
    from ioda.core.extend import STRATEGIES
    from ioda.core.history import History
    from ioda.core.step import IODA

    case = _case(detector, options)
    strategy = getattr(case.cls, "extend_strategy", None)
    if strategy not in STRATEGIES:
        raise AssertionError(f"extend_strategy must be one of {STRATEGIES}, got {strategy!r}")
    history = case.history
    ids = np.unique(history.episode_ids)
    first = np.isin(history.episode_ids, ids[: 2 * len(ids) // 3])
    old = History(history.states[first], history.episode_ids[first])
    new = History(history.states[~first], history.episode_ids[~first])
    grown = old.extended(new)
    metric = create("metric", "l1").fit(old.states)
    shares = case.cls.shares_search
    det = _fitted_on(case.fresh(), old, create("search", "brute").fit(old.states, metric))
    step = IODA(det, det.search_ if shares else create("search", "brute").fit(old.states, metric),
                old, metric=metric, detector_shares_search=shares)
    Q = np.concatenate([case.X[::40] + 0.01, case.far[:10]])
    before = np.asarray(det.score(Q)).copy()
    scratch = _fitted_on(case.fresh(), grown, create("search", "brute").fit(grown.states, metric))
    step.reset()
    step.extend(new)
    if strategy == "exact":
        step.reset()
        at_once = step.imagine(Q)[2]["score"]
        if not np.allclose(at_once, scratch.score(Q), rtol=1e-9, atol=1e-12):
            raise AssertionError("an 'exact' detector must score over the grown D at once, as one "
                                 "fitted on it does")
    step.wait()
    if not np.array_equal(np.asarray(det.score(Q)), before):
        raise AssertionError("extend must leave the step's earlier detector unchanged (refit a copy)")
    if len(step.history) != len(grown):
        raise AssertionError(f"the step must serve the grown D of {len(grown)} states, "
                             f"got {len(step.history)}")
    after = step.detector
    if not np.isfinite(after.threshold_):
        raise AssertionError(f"after extend the threshold must be finite, got {after.threshold_}")
    if strategy in ("exact", "refit"):
        if not np.allclose(after.score(Q), scratch.score(Q), rtol=1e-6, atol=1e-9):
            raise AssertionError(f"after extend and wait(), a {strategy!r} detector must score as "
                                 "one fitted on the grown D")
        if not np.isclose(after.threshold_, scratch.threshold_, rtol=1e-6, atol=1e-9):
            raise AssertionError(f"after extend and wait(), a {strategy!r} detector's threshold "
                                 f"{after.threshold_} must be that of one fitted on the grown D "
                                 f"{scratch.threshold_}")
    elif not case.cls.baseline and not np.asarray(after.predict(case.far)).mean() > 0.9:
        raise AssertionError("after an incremental extend, far states must still be flagged")


def detector_checks(detector, *, params: dict | None = None, dim: int = 4,
                    seed: int = 0) -> Iterator[Check]:
    """The named checks of the [`Detector`][ioda.core.base.Detector] contract that apply.

    A detector that declares `baseline` (it ignores the state on purpose, as `never`
    and `always` do) is not given `check_far_states_score_higher` and
    `check_far_states_flagged`; it gets every other check. One that declares
    `shares_search` also gets `check_shared_search_scores_match`. Every detector gets
    `check_extend_follows_strategy` (a growing D, by its declared `extend_strategy`).

    It takes the arguments of [DetectorCase][ioda.testing.detectors.DetectorCase].

    Yields:
        `(name, check)` pairs; `check()` raises `AssertionError` naming the broken rule.
        One fitted detector is shared by the checks that only read it.
    """
    case = DetectorCase(detector, params=params, dim=dim, seed=seed)
    checks = [check_name, check_clone, check_unfitted_score_raises, check_fit_returns_self,
              check_threshold, check_score_shape, check_predict, check_decision_function,
              check_single_state, check_scores_one_state_at_a_time]
    if not case.cls.baseline:  # never/always ignore the state on purpose: nothing to rank far states by
        checks += [check_far_states_score_higher, check_far_states_flagged]
    checks += [check_fit_idempotent, check_nan_refused, check_wrong_dimension_refused,
               check_one_row_history_refused]
    if case.cls.shares_search:
        checks.append(check_shared_search_scores_match)
    checks.append(check_extend_follows_strategy)
    for fn in checks:
        yield named(fn, case)
