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
    """A digest of everything a history holds: states, episode ids, next states and actions.

    A plugin may fit on any of them (the learned metric trains on the actions), so two
    histories that differ in any array never share a cache entry.
    """
    digest = hashlib.sha256()
    for field in ("states", "episode_ids", "next_states", "actions"):
        array = getattr(history, field)
        if array is None:
            digest.update(f"{field}:none;".encode())
            continue
        digest.update(f"{field}:{array.dtype.str}{array.shape};".encode())
        digest.update(np.ascontiguousarray(array).tobytes())
    return digest.hexdigest()


def key_params(obj: Component) -> dict[str, Any]:
    """The parameters that determine what `obj` fits: its `__init__` parameters
    (scikit-learn's `get_params(deep=False)`) less its declared `cosmetic_params`, such
    as a progress bar, which must not force a refit.

    A parameter the class declares in `file_params` (a path it reads, such as the
    learned metric's `weights`) is keyed by the file's content digest as well as its
    path, so a file rewritten in place is read again.
    """
    params = obj.get_params(deep=False)
    params = {k: v for k, v in params.items() if k not in type(obj).cosmetic_params}
    for key in getattr(type(obj), "file_params", ()):
        value = params.get(key)
        if isinstance(value, str | os.PathLike) and Path(value).is_file():
            params[key] = {"path": str(value), "sha256": file_digest(Path(value))}
    return params


def file_digest(path: Path) -> str:
    """The SHA-256 of a file's content, read in chunks."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(2**20):
            digest.update(chunk)
    return digest.hexdigest()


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
        a warning and fitted again, so one bad file does not fail every later job. A
        cache that cannot be read or written (full, read-only) is skipped with a
        warning: the job runs uncached instead of failing.
        """
        if not type(obj).cacheable:
            return fit(), False
        path = self.path(kind, obj.name, key)
        try:
            exists = path.exists()
        except OSError as exc:
            log.warning("cache %s cannot be read, running uncached: %s", self.root, exc)
            exists = False
        if exists:
            try:
                loaded = load(path)
            except (IODAError, OSError) as exc:
                log.warning("cache entry %s refused, refitting it: %s", path, exc)
                try:
                    path.unlink(missing_ok=True)
                except OSError:
                    pass  # a read-only cache: the entry stays, and is refused again next time
            else:
                log.info("cache hit: %s %s (%s)", kind, obj.name, path.name)
                return loaded, True
        fitted = fit()
        try:
            fitted.save(path)
        except OSError as exc:
            log.warning("cache %s cannot be written (%s: %s); this %s runs uncached", self.root,
                        type(exc).__name__, exc, kind)
            return fitted, False
        log.info("cache write: %s %s (%s)", kind, obj.name, path.name)
        return fitted, False
