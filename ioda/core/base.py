"""The three plugin contracts: detectors, metrics and searches.

Plugins subclass [`Detector`][ioda.core.base.Detector], [`Metric`][ioda.core.base.Metric]
or [`Search`][ioda.core.base.Search], set a `name` and register through the `ioda`
hooks. They are scikit-learn estimators (subclasses of `sklearn.base.BaseEstimator`):
`__init__` only stores keyword arguments, `fit` returns `self`, learned attributes end
in `_`, and `get_params`, `set_params`, `sklearn.base.clone` and the `repr` come from
scikit-learn. Every method takes a batch `(n, d)`; a single state `(d,)` is accepted as
a batch of one.

**The contract is the public methods.** [`ioda.build`][ioda.core.build.build] and the
[`IODA`][ioda.core.step.IODA] step call only these:

| plugin | what ioda calls | declared |
| --- | --- | --- |
| detector | `fit(X)` (sets `threshold_`), `score(X)` | `shares_search`, `baseline`, `stateful`, ... |
| metric | `fit(X)`; `embed(X)` if `p` is set, else `pairwise(X, Y)` | `p`, `fits_history` |
| search | `fit(states, metric)`, `query(X, k)`; `tracker()` if `tracks` | `supported_p`, `exact`, `tracks` |

`predict`, `decision_function` and `distance` come from the base classes, built on
those.

A plugin may override those public methods directly, the way scikit-learn and PyOD
users write estimators, or fill in the convenience template of the base class
(`_fit`/`_score`, `_embed`, `_build`/`_query`), whose public methods validate the
input and then call the template.

**Validation stays out of the hot path** as in scikit-learn's `predict(X,
check_input=False)`: the templates `Detector.score`, `Metric.embed` and `Search.query`
take `check_input`; the step validates a state once and passes `check_input=False` only
where [`takes_check_input`][ioda.core.base.takes_check_input] says the method is the
template's own. A plugin's own override is called with the plain signature.

**Optional abilities are declared**, as class attributes the contract names, never
discovered: `Detector.shares_search`, `Detector.stateful`, `Detector.extend_strategy`,
`Metric.fits_history`, `Search.tracks`, `Search.inserts`, `Component.cacheable`. Every
detector's threshold may also be calibrated conformally
([Detector.calibrate][ioda.core.base.Detector.calibrate]), its own code unchanged.
"""

from __future__ import annotations

import inspect
import types
from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np
from sklearn.base import BaseEstimator

from ioda.core.errors import IODAError
from ioda.core.validation import as_states, check_fitted, check_fitted_finite, check_float


class Component(BaseEstimator):
    """Shared by the plugin contracts: a `name`, scikit-learn parameters, declared traits.

    Attributes:
        name: the unique name configs and [`ioda.registry`][ioda.core.plugins.registry] use.
        test_params: constructor arguments that make the conformance checks of
            [`ioda.testing`][ioda.testing] fast (fewer epochs, say).
        cosmetic_params: parameters that change how fitting looks (a progress bar), not
            what it produces; left out of the keys of [`ioda.core.cache`][ioda.core.cache].
        cacheable: the plugin implements `save(path)` and a classmethod `load(path)` (a
            search: `load(path, metric)`), for [`ioda.build`][ioda.core.build.build]'s cache.
    """

    name: ClassVar[str]
    test_params: ClassVar[dict[str, Any]] = {}
    cosmetic_params: ClassVar[frozenset[str]] = frozenset()
    cacheable: ClassVar[bool] = False

    @classmethod
    def default_params(cls) -> dict[str, Any]:
        """The keyword arguments of `__init__` with their defaults (the plugin's config)."""
        params = {}
        for p in inspect.signature(cls.__init__).parameters.values():
            if p.name == "self" or p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
                continue
            params[p.name] = None if p.default is inspect.Parameter.empty else p.default
        return params


class Metric(Component):
    """A distance between states.

    Most metrics are an embedding followed by an Lp norm: set `p` and implement `embed`
    (or `_embed`), and every search can index the embedded history. A metric with no
    embedding sets `p = None` and overrides `pairwise`; only brute force serves it.

    Attributes:
        p: the norm of the embedding, or None for a metric with only `pairwise`.
        fits_history: [`ioda.build`][ioda.core.build.build] calls `fit_history(history)`
            instead of `fit(history.states)`, so it can learn from episodes and actions.
    """

    p: ClassVar[float | None] = None
    fits_history: ClassVar[bool] = False

    def fit(self, X, y=None) -> Metric:
        """Learn data-dependent parameters from the history `X`; returns `self`.

        Args:
            X: the history's states `(n, d)`.
            y: ignored; there for scikit-learn's `fit(X, y=None)` convention.
        """
        self.dim_ = as_states(X, name="history").shape[1]
        return self

    def fit_history(self, history) -> Metric:
        """Fit on a whole [`History`][ioda.core.history.History]; only where `fits_history` is True."""
        raise IODAError(f"metric {self.name!r} does not fit on a whole history "
                        "(fits_history is False); call fit(history.states)")

    def embed(self, X, *, check_input: bool = True) -> np.ndarray:
        """Map states `(n, d)` to the space where the distance is an Lp norm.

        Args:
            X: states `(n, d)` or one state `(d,)`.
            check_input: False skips validating `X` (and that the metric is fitted), for a
                caller that validated it with [`as_states`][ioda.core.validation.as_states].
        """
        if check_input:
            check_fitted(self, "dim_")
            X = as_states(X, self.dim_)
        return self._embed(X)

    def _embed(self, X: np.ndarray) -> np.ndarray:
        """The template's embedding, on input already validated."""
        raise IODAError(f"metric {self.name!r} has no embedding; only brute-force search serves it")

    def pairwise(self, X, Y) -> np.ndarray:
        """Distances `(n, m)` between every row of `X` and every row of `Y`."""
        EX, EY = self.embed(X), self.embed(Y)
        diff = np.abs(EX[:, None, :] - EY[None, :, :])
        if self.p == 1:
            return diff.sum(-1)
        if self.p == 2:
            return np.sqrt((diff**2).sum(-1))
        return (diff**self.p).sum(-1) ** (1.0 / self.p)

    def distance(self, X, Y) -> np.ndarray:
        """Row-wise distances `(n,)` between `X[i]` and `Y[i]`."""
        X = as_states(X, name="X")
        Y = as_states(Y, X.shape[1], name="Y")
        if len(X) != len(Y):
            raise IODAError(f"X and Y must have the same number of rows, got {len(X)} and {len(Y)}")
        if self.p is None:
            return np.array([self.pairwise(x[None], y[None])[0, 0] for x, y in zip(X, Y, strict=True)])
        diff = np.abs(self.embed(X) - self.embed(Y))
        return diff.sum(1) if self.p == 1 else (diff**self.p).sum(1) ** (1.0 / self.p)


class Search(Component):
    """Nearest-neighbour search over the history under a metric.

    Implement the public `fit(states, metric)` and `query(X, k)`, or the template's
    `_build(states)` and `_query(X, k)`: the template's `fit` validates and stores
    `metric_`, `dim_` and `n_`; `_query` gets validated queries, which
    `self._embed_queries(X)` maps through the metric's embedding without validating
    them again.

    Attributes:
        supported_p: the norms the search can index natively in the metric's embedding
            (None: any metric, through `metric.pairwise`).
        exact: whether `query` returns the true nearest neighbours.
        tracks: the search implements `tracker()`, a [`Tracker`][ioda.core.base.Tracker]
            that the [`IODA`][ioda.core.step.IODA] step uses for single states.
        inserts: `grown` adds the new states to a copy of the index (cheaper than a
            fit); otherwise `grown` fits afresh. Either way it runs off the control
            thread while [`IODA.extend`][ioda.core.step.IODA.extend] serves the old index
            plus an exact side buffer of the new states.
    """

    supported_p: ClassVar[tuple[float, ...] | None] = (1, 2)
    exact: ClassVar[bool] = True
    tracks: ClassVar[bool] = False
    inserts: ClassVar[bool] = False

    @classmethod
    def serves(cls, metric: Metric) -> bool:
        """Whether this search can index `metric` natively."""
        return cls.supported_p is None or metric.p in cls.supported_p

    def fit(self, states, metric: Metric) -> Search:
        """Index `states` under `metric` (already fitted); returns `self`."""
        states = as_states(states, name="history", min_rows=1)
        check_fitted(metric)
        if not self.serves(metric):
            raise IODAError(f"search {self.name!r} cannot serve metric {metric.name!r} (p={metric.p}); "
                            f"it supports embedding metrics with p in {list(self.supported_p)}. "
                            "Use search=brute for this metric.")
        self._attach(metric, len(states), states.shape[1])
        self._build(states)
        return self

    def _attach(self, metric: Metric, n: int, dim: int) -> None:
        """Record what the index serves; the template's `fit` and a `load` call this."""
        self.metric_ = metric
        self.dim_ = dim
        self.n_ = n
        self._embed_unchecked = takes_check_input(metric.embed)

    def _embed_queries(self, X: np.ndarray) -> np.ndarray:
        """The metric's embedding of queries `X` already validated."""
        if self._embed_unchecked:
            return self.metric_.embed(X, check_input=False)
        return self.metric_.embed(X)

    def _build(self, states: np.ndarray) -> None:
        raise NotImplementedError(f"search {self.name!r} must implement fit or _build")

    def query(self, X, k: int = 1, *, check_input: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """Return `(distances, indices)`, each `(n, k)`, nearest first.

        Args:
            X: query states `(n, d)` or one state `(d,)`.
            k: neighbours per query, between 1 and the number of states indexed.
            check_input: False skips validating `X` (and that the search is fitted), for a
                caller that validated it with [`as_states`][ioda.core.validation.as_states].
        """
        if check_input:
            check_fitted(self, "metric_")
            X = as_states(X, self.dim_)
        if not 1 <= k <= self.n_:
            raise IODAError(f"k must be between 1 and the history size {self.n_}, got {k}")
        return self._query(X, k)

    def _query(self, X: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError(f"search {self.name!r} must implement query or _query")

    def grown(self, states, metric: Metric, n_old: int) -> Search:
        """A new search over `states`, whose first `n_old` rows are the ones this one indexes.

        This search must keep answering as before (queries may run on it meanwhile), so
        a search that `inserts` adds the rows `n_old:` to a copy; the default fits a
        fresh one with the same parameters (a rebuild), which is what a search that does
        not declare `inserts` gets.
        """
        from sklearn.base import clone

        return clone(self).fit(states, metric)

    def tracker(self) -> Tracker:
        """A new [`Tracker`][ioda.core.base.Tracker] over this fitted search; only where `tracks`."""
        raise IODAError(f"search {self.name!r} does not track queries (tracks is False)")


class Tracker:
    """Answers one fitted search's queries in control-loop order, keeping state between them.

    Successive control states are close, so what one query found can speed up the next.
    Its answers are those of `search.query(X, k)`, only faster. The
    [`IODA`][ioda.core.step.IODA] step keeps one and calls `reset()` as an episode starts.
    """

    def reset(self) -> None:
        """Forget what earlier queries found (the next state may be anywhere)."""

    def query(self, X: np.ndarray, k: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """`(distances, indices)`, each `(n, k)`, for states `X` already validated."""
        raise NotImplementedError(f"{type(self).__name__} must implement query")


class Detector(Component):
    """An out-of-distribution detector fitted on the history D.

    The contract is PyOD's outlier-detector convention, where it does not clash with
    ioda's: `fit(X)` returns `self` and sets `threshold_`; `score(X)` (also
    `decision_function(X)`) is higher for more unfamiliar states; `predict(X)` is
    `score(X) > threshold_`. Unlike PyOD's 0/1 labels (and scikit-learn's -1/+1),
    `predict` returns bool, True where a state is out of distribution: what
    Algorithm 1 branches on. `quantile` plays the part of PyOD's `1 - contamination`.

    The template: implement `_fit(X)` and `_score(X)` on validated input; the base class
    validates, calibrates `threshold_` as the `quantile` of the scores on D (so about
    `1 - quantile` of D is flagged) and keeps those scores in `decision_scores_`.

    Attributes:
        shares_search: the detector scores a state by its neighbours' distances, so it
            can reuse the projection's search: it implements `fit_with_search(X, search)`,
            `score_from_distances(distances)`, and has an int `k`, the neighbours read.
            The step then queries once for both the score and the projection.
        baseline: a reference point that ignores D or the state on purpose (`never`,
            `always`); the conformance checks that far states score higher and are
            flagged ([detector_checks][ioda.testing.detectors.detector_checks]) skip it,
            and conformal calibration keeps its threshold. A real detector leaves it False.
        fits_history: build calls `fit_history(history, policy)` instead of `fit`.
        needs_policy: `fit_history` needs the policy (batch `obs -> action`), or raises.
        stateful: a score depends on the episode's earlier states: `reset()` starts an
            episode, `score_next(X)` scores its next states; `score(X)` each state alone.
        time_thresholds_: None, or a threshold per bin of `time_bin_steps_` steps since
            the episode started (conformal calibration with `bin_steps`).
        extend_strategy: how the detector follows a growing D
            ([`IODA.extend`][ioda.core.step.IODA.extend]): `"refit"` (the default: fitted
            afresh on the grown D in a background thread, threshold recalibrated, and
            swapped in when ready; the old fit serves meanwhile), `"exact"` (right at once
            with nothing to fit: it scores through the step's shared search, or ignores D;
            a shared search's threshold is still recalibrated in the background) or
            `"incremental"` (`partial_fit(new_states)` updates a copy from its current
            fit, threshold included, in the background).
    """

    shares_search: ClassVar[bool] = False
    baseline: ClassVar[bool] = False
    fits_history: ClassVar[bool] = False
    needs_policy: ClassVar[bool] = False
    stateful: ClassVar[bool] = False
    extend_strategy: ClassVar[str] = "refit"
    time_thresholds_: np.ndarray | None = None
    time_bin_steps_: int = 1

    def __init__(self, quantile: float = 0.99):
        self.quantile = quantile

    def fit(self, X, y=None) -> Detector:
        """Fit on the history `X` `(n, d)` and calibrate `threshold_`; returns `self`.

        Args:
            X: the history's states, at least 2.
            y: ignored; there for scikit-learn's `fit(X, y=None)` convention.
        """
        X = self._check_history(X)
        self._fit(X)
        return self._calibrate(X)

    def _check_history(self, X) -> np.ndarray:
        """Validate the history and `quantile`; sets `dim_`. For templates' `fit` paths."""
        X = as_states(X, name="history", min_rows=2)
        check_float("quantile", self.quantile, low=0, high=1, low_open=True, owner=self)
        self.dim_ = X.shape[1]
        return X

    def _calibrate(self, X: np.ndarray) -> Detector:
        """Set `decision_scores_` and `threshold_` from the scores of the history."""
        scores = np.asarray(self._training_scores(X), dtype=np.float64)
        # A NaN or infinite threshold flags nothing or everything: refuse both.
        check_fitted_finite("the scores of the history", scores, owner=self,
                            cause="the detector cannot score these states (too large for "
                            "its arithmetic?); rescale the states")
        self.decision_scores_ = scores
        self.threshold_ = float(np.quantile(scores, self.quantile))
        return self

    def _fit(self, X: np.ndarray) -> None:
        raise NotImplementedError(f"detector {self.name!r} must implement fit or _fit")

    def _score(self, X: np.ndarray) -> np.ndarray:
        raise NotImplementedError(f"detector {self.name!r} must implement score or _score")

    def _training_scores(self, X: np.ndarray) -> np.ndarray:
        """Scores of the history itself, used to calibrate the threshold."""
        return self._score(X)

    def score(self, X, *, check_input: bool = True) -> np.ndarray:
        """Unfamiliarity `(n,)`: higher means further from the history.

        Args:
            X: states `(n, d)` or one state `(d,)`.
            check_input: False skips validating `X` (and that the detector is fitted), for
                a caller that validated it with [`as_states`][ioda.core.validation.as_states].
        """
        if check_input:
            check_fitted(self, "threshold_")
            X = as_states(X, self.dim_)
        return self._score(X)

    def decision_function(self, X) -> np.ndarray:
        """`score(X)` under PyOD's name: higher is more abnormal (scikit-learn's: more normal)."""
        return self.score(X)

    def predict(self, X) -> np.ndarray:
        """`(n,)` bool: True where a state is out of distribution (`score > threshold_`, or
        a NaN score: a state the detector cannot score is not familiar)."""
        return ~(self.score(X) <= self.threshold_)

    def fit_history(self, history, policy=None) -> Detector:
        """Fit on a whole [`History`][ioda.core.history.History] and the policy; where `fits_history`."""
        raise IODAError(f"detector {self.name!r} does not fit on a whole history "
                        "(fits_history is False); call fit(history.states)")

    def reset(self) -> None:
        """Start an episode (a `stateful` detector forgets the last one's states)."""

    def score_next(self, X) -> np.ndarray:
        """Scores `(n,)` of the rows of `X` as the episode's next states (`score` unless `stateful`)."""
        return self.score(X)

    def calibrate(self, held_out, calibration) -> Detector:
        """Set `threshold_` conformally on `held_out`, episodes of D the detector was not fitted on.

        See [ioda.core.calibration][]; only public methods are called: any detector works.
        """
        from ioda.core.calibration import calibrate

        return calibrate(self, held_out, calibration)

    def partial_fit(self, X) -> Detector:
        """Update the fit with the new states `X` and recalibrate; only where
        `extend_strategy == "incremental"`. Returns `self`."""
        raise IODAError(f"detector {self.name!r} has no incremental update (extend_strategy is "
                        f"{type(self).extend_strategy!r})")

    def fit_with_search(self, X, search: Search) -> Detector:
        """Fit on `X` through an already fitted `search` over `X`; only where `shares_search`."""
        raise IODAError(f"detector {self.name!r} does not share a search (shares_search is False)")

    def score_from_distances(self, distances: np.ndarray) -> np.ndarray:
        """The score from `(n, >= k)` neighbour distances; only where `shares_search`."""
        raise IODAError(f"detector {self.name!r} does not share a search (shares_search is False)")


# The template methods that take `check_input`; `takes_check_input` trusts only these.
_TAKES_CHECK_INPUT = frozenset({Detector.score, Metric.embed, Search.query})


def takes_check_input(method: Callable) -> bool:
    """Whether the bound `method` may be called with `check_input=False`.

    True only where it is the base class's own template method (`Detector.score`,
    `Metric.embed`, `Search.query`); a plugin's own override is called with the plain
    signature. A caller that validated its input with
    [`as_states`][ioda.core.validation.as_states] uses this to skip validating it again.

    Example:
        >>> from ioda.plugins.metrics.lp import L1
        >>> takes_check_input(L1().embed)
        True
    """
    return isinstance(method, types.MethodType) and method.__func__ in _TAKES_CHECK_INPUT
