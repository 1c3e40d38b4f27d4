"""A cache of fitted artefacts shared by many jobs, keyed by everything that determines them.

A plugin takes part when it declares `cacheable = True` and so can write and read itself
without pickle: a detector or metric with `save(path)` and a classmethod `load(path)`, a
search with `save(path)` and `load(path, metric)`. Everything else is refitted, which is
cheap for the built-ins that do not take part.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ioda.core.base import Component
from ioda.core.errors import IODAError
from ioda.core.history import History

log = logging.getLogger("ioda.cache")
CACHE_VERSION = 1


def fingerprint(history: History) -> str:
    """A digest of the history's states and episode ids."""
    digest = hashlib.sha256()
    digest.update(str(history.states.shape).encode())
    digest.update(np.ascontiguousarray(history.states).tobytes())
    digest.update(np.ascontiguousarray(history.episode_ids).tobytes())
    return digest.hexdigest()


def key_params(obj: Component) -> dict[str, Any]:
    """The parameters that determine what `obj` fits: its `__init__` parameters
    (scikit-learn's `get_params(deep=False)`) less its declared `cosmetic_params`, such
    as a progress bar, which must not force a refit.
    """
    params = obj.get_params(deep=False)
    return {k: v for k, v in params.items() if k not in type(obj).cosmetic_params}


def artefact_key(kind: str, name: str, params: dict[str, Any], *parents: str) -> str:
    """A digest of one artefact: its kind, plugin name, parameters and what it was fitted on.

    Pass [`key_params(obj)`][ioda.core.cache.key_params] as `params`.
    """
    document = json.dumps([CACHE_VERSION, kind, name, params, list(parents)], sort_keys=True,
                          default=str)
    return hashlib.sha256(document.encode()).hexdigest()


class ArtefactCache:
    """Fitted detectors, metrics and search indexes under `root`, one `.npz` file each.

    Entries are written whole or not at all (the plugins' `save` writes atomically), so
    jobs running in parallel can share a cache: at worst two fit the same entry.
    """

    def __init__(self, root: str | os.PathLike):
        self.root = Path(root)

    def path(self, kind: str, name: str, key: str) -> Path:
        """Where the entry `key` of plugin `name` lives."""
        return self.root / kind / f"{name}-{key[:24]}.npz"

    def get_or_fit(self, kind: str, obj: Any, key: str, fit: Callable[[], Any],
                   load: Callable[[Path], Any]) -> tuple[Any, bool]:
        """The cached artefact for `key`, or `fit()` saved under it; and whether it was a hit.

        Objects of a class that does not declare `cacheable` are fitted every time. An
        entry that `load` refuses (truncated, corrupt, of an older format, built for
        another metric: an [`IODAError`][ioda.core.errors.IODAError]) is removed with
        a warning and fitted again, so one bad file does not fail every later job.
        """
        if not type(obj).cacheable:
            return fit(), False
        path = self.path(kind, obj.name, key)
        if path.exists():
            try:
                loaded = load(path)
            except IODAError as exc:
                log.warning("cache entry %s refused, refitting it: %s", path, exc)
                path.unlink(missing_ok=True)
            else:
                log.info("cache hit: %s %s (%s)", kind, obj.name, path.name)
                return loaded, True
        fitted = fit()
        fitted.save(path)
        log.info("cache write: %s %s (%s)", kind, obj.name, path.name)
        return fitted, False
