"""The hooks through which detectors, metrics and searches are registered.

A plugin module (built-in or from another package's ``ioda`` entry point) implements any
of these with ``@ioda.hookimpl`` and returns a list of classes. Each class carries a
unique ``name`` by which configs and [`ioda.registry`][ioda.registry] select it.
"""

from __future__ import annotations

import pluggy

hookspec = pluggy.HookspecMarker("ioda")
hookimpl = pluggy.HookimplMarker("ioda")


@hookspec
def register_detectors() -> list[type]:
    """Return OOD detector classes (subclasses of [`ioda.Detector`][ioda.Detector])."""


@hookspec
def register_metrics() -> list[type]:
    """Return distance metric classes (subclasses of [`ioda.Metric`][ioda.Metric])."""


@hookspec
def register_searches() -> list[type]:
    """Return projection search classes (subclasses of [`ioda.Search`][ioda.Search])."""


@hookspec
def register_tasks() -> list[type]:
    """Return benchmark task classes (subclasses of [`ioda.Task`][ioda.Task])."""
