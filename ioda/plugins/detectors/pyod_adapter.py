"""Any PyOD detector, selected by class name, as an ioda detector."""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re
from typing import Any, ClassVar

import numpy as np

from ioda.core.base import Detector
from ioda.core.hookspecs import hookimpl
from ioda.core.validation import IODAError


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

    Some PyOD detectors (ECOD, COPOD) score a batch against itself together with the
    training data, so a state's score depends on the batch it comes in; they fail
    [`check_detector`][ioda.core.checks.check_detector] and do not suit a control loop.

    Args:
        model: PyOD class name, e.g. ``"HBOS"``, ``"KNN"`` or ``"DeepSVDD"``.
        params: keyword arguments for that class. ``n_features`` is filled in for
            detectors that need it (PyOD's DeepSVDD).
        quantile: the threshold is this quantile of the scores on D.
        seed: passed as ``random_state`` to detectors that take one, unless ``params``
            sets it.

    Example:
        >>> det = PyOD(model="KNN", params={"n_neighbors": 3})
    """

    name: ClassVar[str] = "pyod"

    def __init__(self, model: str = "HBOS", params: dict[str, Any] | None = None,
                 quantile: float = 0.99, seed: int = 0):
        super().__init__(quantile=quantile)
        self.model = model
        self.params = params
        self.seed = seed

    def _fit(self, X: np.ndarray) -> None:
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
        self.model_.fit(X)

    def _score(self, X: np.ndarray) -> np.ndarray:
        return np.asarray(self.model_.decision_function(X), dtype=np.float64).reshape(-1)


@hookimpl
def register_detectors():
    return [PyOD]
