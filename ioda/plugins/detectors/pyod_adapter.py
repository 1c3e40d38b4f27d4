"""Any PyOD detector, selected by class name, as an ioda detector.

The default is PyOD's `KNN` (distance to the 5th nearest state of D): it flags a state
far out along a single axis, and flags every other state on a constant history. PyOD's
`HBOS` (the former default) and `IForest` miss both, by construction: HBOS scores each
axis by a histogram over D's range, so a state beyond the range along one axis falls in
the outermost bin and scores like an edge state of D; isolation forests cut along one axis
at a time, so such a state is hardly easier to isolate than a familiar one; and on a
constant history every state falls in the same bin or leaf.

One state per control step: PyOD's ECOD and COPOD score a batch together with D (their
empirical distributions are refitted on D and the batch), so the adapter gives them one
state at a time (`PER_STATE`): each state's score is PyOD's own score of that state alone
against D, in a batch as in a control step. A class whose score of a state depends on the
other states scored with it, and that cannot be given one state alone, is refused by
name, with the reason (the classes in `BATCH_DEPENDENT`, measured on every class PyOD
ships); any other class is checked at fit, on a few states scored together and one by one.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from ioda.core.base import Detector
from ioda.core.errors import IODAError
from ioda.core.hookspecs import hookimpl
from ioda.core.numerics import safe_std
from ioda.core.validation import check_seed, check_str

_BATCH = "scores a batch against itself, so a state's score depends on the states scored with it"
_AMONG = ("scores a state by its neighbourhood among the states scored with it, not among D: "
          "alone, a state has no neighbours")
# PyOD classes that cannot serve one state per control step, and why: measured on every
# class PyOD ships (scored in a batch of 15 and one by one); those needing labels, other
# detectors, optional packages or one-dimensional data fail at fit anyway.
BATCH_DEPENDENT: dict[str, str] = {
    "LMDD": _BATCH + " (a state's score is its share of the batch's own deviation)",
    "ROD": _BATCH + " (its scores are scaled over the batch: alone, every state scores the same)",
    "RGraph": _BATCH + " (each state is represented by the other states of the batch)",
    "SOS": _BATCH + " (affinities among the states of the batch)",
    "ALAD": _BATCH + " (measured: scores differ by 2% between a batch and one state)",
    "CD": _BATCH + " (Cook's distance of a single state is NaN)",
    "SpectralResidual": _BATCH + " (a time-series detector: the states it is given are one sequence)",
    "VAE": ("samples its latent code when it scores, so a state's score changes from call to call, "
            "in a batch or alone"),
    "COF": _AMONG,
    "SOD": _AMONG,
    "LOCI": _AMONG,
}
PER_STATE: dict[str, str] = {
    "ECOD": "its empirical CDFs are refitted on D together with the states it scores",
    "COPOD": "its empirical copula is refitted on D together with the states it scores",
}
"""PyOD classes whose `decision_function` scores D together with the batch: the adapter
scores each state alone (D and that state), so a batch gives each state the score it has
in a control step. Slower: one PyOD call per state, each over all of D."""
_PROBES = 6  # states of D scored together and one by one at fit


def _pyod_class(model: str) -> type:
    """Find the PyOD class ``model`` (e.g. ``"KNN"``, ``"ECOD"``, ``"DeepSVDD"``)."""
    import pyod.models

    snake = re.sub(r"(?<=[a-z0-9])([A-Z])", r"_\1", model).lower()
    candidates = [model.lower(), snake]
    candidates += [m.name for m in pkgutil.iter_modules(pyod.models.__path__)
                   if m.name not in candidates]
    for module_name in candidates:
        try:
            module = importlib.import_module(f"pyod.models.{module_name}")
        except Exception:  # optional PyOD back-ends may fail to import; skip them
            continue
        cls = getattr(module, model, None)
        if isinstance(cls, type) and hasattr(cls, "decision_function"):
            return cls
    raise IODAError(
        f"no PyOD detector class named {model!r}; use a class name from pyod.models, "
        "e.g. KNN, IForest, HBOS, LOF, OCSVM, PCA, DeepSVDD"
    )


class PyOD(Detector):
    """Adapter for a PyOD detector: ``fit`` and ``decision_function`` (higher = outlier).

    The threshold is the `quantile` of PyOD's own `decision_scores_` (the scores of D
    as PyOD computes them at fit, e.g. leaving each state out of its own neighbours).

    PyOD's ECOD and COPOD score a batch together with D: the adapter scores each state of
    a batch alone (`PER_STATE`), so every state gets PyOD's own score of that one state
    against D. Detectors whose score of a state depends on the other states of the batch
    and means nothing alone (`BATCH_DEPENDENT`: LMDD, ROD, SOS, ...) are refused by name;
    so is any other class whose scores of a few states of D differ scored together and
    one by one.

    Args:
        model: PyOD class name, e.g. ``"KNN"`` (the default), ``"PCA"`` or ``"DeepSVDD"``.
            ``"HBOS"`` and ``"IForest"`` miss states far out along one axis (see the
            module docstring).
        params: keyword arguments for that class. ``n_features`` is filled in for
            detectors that need it (PyOD's DeepSVDD).
        quantile: the threshold is this quantile of the scores on D.
        seed: passed as ``random_state`` to detectors that take one, unless ``params``
            sets it.

    Example:
        >>> det = PyOD(model="KNN", params={"n_neighbors": 3})
    """

    name: ClassVar[str] = "pyod"
    extend_strategy: ClassVar[str] = "refit"  # PyOD has no incremental fit

    def __init__(self, model: str = "KNN", params: dict[str, Any] | None = None,
                 quantile: float = 0.99, seed: int = 0):
        super().__init__(quantile=quantile)
        self.model = model
        self.params = params
        self.seed = seed

    def _fit(self, X: np.ndarray) -> None:
        check_str("model", self.model, owner=self)
        if self.params is not None and (not isinstance(self.params, Mapping)
                                        or not all(isinstance(k, str) for k in self.params)):
            raise IODAError(f"pyod: params must be None or a mapping of keyword names to values, "
                            f"got {self.params!r}")
        check_seed(self.seed, owner=self)
        if self.model in BATCH_DEPENDENT:
            raise IODAError(f"PyOD {self.model} cannot serve ioda: it {BATCH_DEPENDENT[self.model]}, "
                            "while ioda scores one state per control step. Choose another model, "
                            "e.g. KNN, PCA, LOF or KDE")
        cls = _pyod_class(self.model)
        params = dict(self.params or {})
        accepted = inspect.signature(cls.__init__).parameters
        if "n_features" in accepted:
            params.setdefault("n_features", X.shape[1])
        if "random_state" in accepted:
            params.setdefault("random_state", self.seed)
        try:
            self.model_ = cls(**params)
        except TypeError as exc:
            raise IODAError(f"bad params for PyOD {self.model}: {exc}") from exc
        try:
            self.model_.fit(X)
        except Exception as exc:  # noqa: BLE001 - whatever PyOD raises, name the model
            raise IODAError(f"bad params for PyOD {self.model} or a history it cannot fit "
                            f"({len(X)} states): {type(exc).__name__}: {exc}") from exc
        self.accelerator_ = _accelerate(self.model_, X)
        self._check_one_state_at_a_time(X)

    def _check_one_state_at_a_time(self, X: np.ndarray) -> None:
        """Refuse a model whose score of a state depends on the states scored with it."""
        rows = X[np.linspace(0, len(X) - 1, min(_PROBES, len(X))).astype(np.intp)]
        probes = np.concatenate([rows, rows + safe_std(X) + 1.0])  # familiar and not
        try:
            together = self._score(probes)
            alone = np.concatenate([self._score(p[None]) for p in probes])
        except Exception as exc:  # noqa: BLE001 - e.g. NotImplementedError of a transductive model
            raise IODAError(f"PyOD {self.model} cannot score states one at a time, as a control "
                            f"step does: {type(exc).__name__}: {exc}") from exc
        if together.shape != alone.shape or not np.allclose(together, alone, rtol=1e-5, atol=1e-8,
                                                            equal_nan=True):
            raise IODAError(
                f"PyOD {self.model} scores a state differently alone ({alone[:3].tolist()} ...) "
                f"than in a batch ({together[:3].tolist()} ...): its score depends on the states "
                "scored with it, while ioda scores one state per control step. Choose another model"
            )

    def _training_scores(self, X: np.ndarray) -> np.ndarray:
        scores = getattr(self.model_, "decision_scores_", None)
        if scores is not None and np.shape(scores) == (len(X),):
            return np.asarray(scores, dtype=np.float64)
        return self._score(X)

    def _score(self, X: np.ndarray) -> np.ndarray:
        if self.accelerator_ is not None and len(X) <= _ACCELERATED_ROWS:
            return self.accelerator_.score(X)
        if self.model in PER_STATE:  # each state alone against D, as a control step scores it
            return np.array([self._pyod_scores(x[None])[0] for x in X], dtype=np.float64)
        return self._pyod_scores(X)

    def _pyod_scores(self, X: np.ndarray) -> np.ndarray:
        return np.asarray(self.model_.decision_function(X), dtype=np.float64).reshape(-1)


# Up to this many states a compiled scorer answers; a larger batch goes to PyOD, whose
# batched neighbour queries are as fast per state (the scores are equal to rounding).
_ACCELERATED_ROWS = 64


class _KNNScores:
    """PyOD KNN's `decision_function` through ioda's compiled `hulltree` search.

    PyOD's own call spends about 100 us a state in validation and scikit-learn's
    neighbour machinery; this one queries the same k nearest states of D under the
    same norm and reduces them as PyOD does (equal to rounding; the tests compare).
    """

    def __init__(self, X: np.ndarray, k: int, p: int, method: str):
        from ioda.core.plugins import create

        metric = create("metric", "l1" if p == 1 else "l2").fit(X)
        self.search = create("search", "hulltree").fit(X, metric)
        self.k, self.method = k, method

    def score(self, X: np.ndarray) -> np.ndarray:
        dist, _ = self.search.query(X, self.k, check_input=False)
        if self.method == "largest":
            return dist[:, -1].copy()
        return dist.mean(1) if self.method == "mean" else np.median(dist, axis=1)


def _accelerate(model, X: np.ndarray) -> _KNNScores | None:
    """A compiled scorer equal to `model.decision_function`, for the models that have one.

    PyOD's KNN under an L1 or L2 norm (minkowski p = 1 or 2), which is the default, has
    one; for any other model (or setting) scores come from PyOD itself.
    """
    from pyod.models.knn import KNN

    if type(model) is not KNN or model.metric_params is not None:
        return None
    norms = {"minkowski": model.p, "euclidean": 2, "l2": 2, "manhattan": 1, "l1": 1,
             "cityblock": 1}
    p = norms.get(model.metric) if isinstance(model.metric, str) else None
    k = model.n_neighbors
    if p not in (1, 2) or model.method not in ("largest", "mean", "median") \
            or not isinstance(k, int | np.integer) or not 1 <= k <= len(X):
        return None
    return _KNNScores(X, int(k), int(p), model.method)


@hookimpl
def register_detectors():
    return [PyOD]
