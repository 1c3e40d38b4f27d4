"""The three plugin contracts: :class:`Detector`, :class:`Metric` and :class:`Search`.

Plugins subclass these, set a ``name`` and register through the ``ioda`` hooks. Following
scikit-learn, ``__init__`` only stores keyword arguments, ``fit`` returns ``self`` and learned
attributes end in ``_``. Every method takes a batch ``(n, d)``; a single state ``(d,)`` is
accepted as a batch of one.
"""

from __future__ import annotations

import inspect
from typing import Any, ClassVar

import numpy as np

from ioda.core.validation import IODAError, as_states, check_fitted


class Component:
    """Shared behaviour of plugin classes: a name and introspectable parameters."""

    name: ClassVar[str]

    @classmethod
    def default_params(cls) -> dict[str, Any]:
        """The keyword arguments of ``__init__`` with their defaults (the plugin's config)."""
        params = {}
        for p in inspect.signature(cls.__init__).parameters.values():
            if p.name == "self" or p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
                continue
            params[p.name] = None if p.default is inspect.Parameter.empty else p.default
        return params

    def get_params(self) -> dict[str, Any]:
        """The current values of the ``__init__`` parameters."""
        return {k: getattr(self, k) for k in self.default_params()}

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.get_params().items())
        return f"{type(self).__name__}({args})"


class Metric(Component):
    """A distance between states.

    Most metrics are an embedding followed by an Lp norm: set ``p`` and implement
    :meth:`embed`, and every search can index the embedded history. A metric with no
    embedding sets ``p = None`` and overrides :meth:`pairwise`; only exact brute force
    can serve it.
    """

    p: ClassVar[float | None] = None

    def fit(self, X) -> Metric:
        """Learn data-dependent parameters from the history ``X``; returns ``self``."""
        self.dim_ = as_states(X, name="history").shape[1]
        return self

    def embed(self, X) -> np.ndarray:
        """Map states ``(n, d)`` to the space where the distance is an Lp norm."""
        check_fitted(self, "dim_")
        return self._embed(as_states(X, self.dim_))

    def _embed(self, X: np.ndarray) -> np.ndarray:
        """``embed`` on input already validated; searches call this on the hot path."""
        raise IODAError(f"metric {self.name!r} has no embedding; only brute-force search serves it")

    def pairwise(self, X, Y) -> np.ndarray:
        """Distances ``(n, m)`` between every row of ``X`` and every row of ``Y``."""
        EX, EY = self.embed(X), self.embed(Y)
        diff = np.abs(EX[:, None, :] - EY[None, :, :])
        if self.p == 1:
            return diff.sum(-1)
        if self.p == 2:
            return np.sqrt((diff**2).sum(-1))
        return (diff**self.p).sum(-1) ** (1.0 / self.p)

    def distance(self, X, Y) -> np.ndarray:
        """Row-wise distances ``(n,)`` between ``X[i]`` and ``Y[i]``."""
        X, Y = as_states(X, name="X"), as_states(Y, X.shape[1], name="Y")
        if len(X) != len(Y):
            raise IODAError(f"X and Y must have the same number of rows, got {len(X)} and {len(Y)}")
        if self.p is None:
            return np.array([self.pairwise(x[None], y[None])[0, 0] for x, y in zip(X, Y, strict=True)])
        diff = np.abs(self.embed(X) - self.embed(Y))
        return diff.sum(1) if self.p == 1 else (diff**self.p).sum(1) ** (1.0 / self.p)


class Search(Component):
    """Nearest-neighbour search over the history under a metric.

    ``supported_p`` lists the norms the search can index natively in the metric's
    embedding (``None``: any metric, through ``metric.pairwise``). ``exact`` says whether
    ``query`` returns the true nearest neighbours.
    """

    supported_p: ClassVar[tuple[float, ...] | None] = (1, 2)
    exact: ClassVar[bool] = True

    @classmethod
    def serves(cls, metric: Metric) -> bool:
        """Whether this search can index ``metric`` natively."""
        return cls.supported_p is None or metric.p in cls.supported_p

    def fit(self, states, metric: Metric) -> Search:
        """Index ``states`` under ``metric`` (already fitted); returns ``self``."""
        check_fitted(metric, "dim_")
        states = as_states(states, metric.dim_, name="history", min_rows=1)
        if not self.serves(metric):
            raise IODAError(
                f"search {self.name!r} cannot serve metric {metric.name!r} (p={metric.p}); "
                f"it supports embedding metrics with p in {list(self.supported_p)}. "
                "Use search=brute for this metric."
            )
        self.metric_ = metric
        self.dim_ = states.shape[1]
        self.n_ = states.shape[0]
        self._build(states)
        return self

    def _build(self, states: np.ndarray) -> None:
        raise NotImplementedError

    def query(self, X, k: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(distances, indices)``, each ``(n, k)``, nearest first."""
        check_fitted(self, "metric_")
        X = as_states(X, self.dim_)
        if not 1 <= k <= self.n_:
            raise IODAError(f"k must be between 1 and the history size {self.n_}, got {k}")
        return self._query(X, k)

    def _query(self, X: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError


class Detector(Component):
    """An out-of-distribution detector fitted on the history D.

    Subclasses implement ``_fit`` and ``_score``; the base class validates input and
    calibrates ``threshold_`` as the ``quantile`` of the scores on D, so that about
    ``1 - quantile`` of D is flagged.
    """

    def __init__(self, quantile: float = 0.99):
        self.quantile = quantile

    def fit(self, X) -> Detector:
        """Fit on the history ``X`` ``(n, d)`` and calibrate ``threshold_``; returns ``self``."""
        X = as_states(X, name="history", min_rows=2)
        if not 0.0 < self.quantile <= 1.0:
            raise IODAError(f"quantile must be in (0, 1], got {self.quantile}")
        self.dim_ = X.shape[1]
        self._fit(X)
        self.threshold_ = float(np.quantile(self._training_scores(X), self.quantile))
        return self

    def _fit(self, X: np.ndarray) -> None:
        raise NotImplementedError

    def _score(self, X: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def _training_scores(self, X: np.ndarray) -> np.ndarray:
        """Scores of the history itself, used to calibrate the threshold."""
        return self._score(X)

    def score(self, X) -> np.ndarray:
        """Unfamiliarity ``(n,)``: higher means further from the history."""
        check_fitted(self, "threshold_")
        return self._score(as_states(X, self.dim_))

    def predict(self, X) -> np.ndarray:
        """``(n,)`` bool: True where a state is out of distribution."""
        return self.score(X) > self.threshold_
