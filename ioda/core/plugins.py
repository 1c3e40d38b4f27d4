"""The plugin manager: hookspecs, the ``ioda`` entry-point group, then the built-ins."""

from __future__ import annotations

import importlib
from typing import Any, Literal

import pluggy

from ioda.core import hookspecs
from ioda.core.base import Detector, Metric, Search
from ioda.core.task import Task
from ioda.core.validation import IODAError

DEFAULT_PLUGINS = (
    "ioda.plugins.detectors.baselines",
    "ioda.plugins.detectors.deep_svdd",
    "ioda.plugins.detectors.iforest",
    "ioda.plugins.detectors.knn",
    "ioda.plugins.detectors.pyod_adapter",
    "ioda.plugins.metrics.learned",
    "ioda.plugins.metrics.lp",
    "ioda.plugins.metrics.mahalanobis",
    "ioda.plugins.searches.brute",
    "ioda.plugins.searches.kdtree",
    "ioda.plugins.searches.faiss_search",
    "ioda.plugins.searches.hull_tree",
    "ioda.tasks.nav2d",
    "ioda.tasks.pour",
)

Kind = Literal["detector", "metric", "search", "task"]
_HOOKS: dict[str, tuple[str, type]] = {
    "detector": ("register_detectors", Detector),
    "metric": ("register_metrics", Metric),
    "search": ("register_searches", Search),
    "task": ("register_tasks", Task),
}

_pm: pluggy.PluginManager | None = None


def get_plugin_manager() -> pluggy.PluginManager:
    """The process-wide plugin manager, built on first use.

    Built lazily so that a third-party plugin may ``import ioda`` at its top level.
    """
    global _pm
    if _pm is None:
        pm = pluggy.PluginManager("ioda")
        pm.add_hookspecs(hookspecs)
        pm.load_setuptools_entrypoints("ioda")
        for module in DEFAULT_PLUGINS:
            pm.register(importlib.import_module(module), name=module)
        pm.check_pending()
        _pm = pm
    return _pm


def registry(kind: Kind) -> dict[str, type]:
    """Return ``{name: class}`` of every registered plugin of ``kind``.

    Raises `IODAError` for an unknown kind, a class without a ``name``, a class of
    the wrong base, or two plugins claiming one name.
    """
    if kind not in _HOOKS:
        raise IODAError(f"unknown plugin kind {kind!r}; expected one of {sorted(_HOOKS)}")
    hook_name, base = _HOOKS[kind]
    pm = get_plugin_manager()
    hook = getattr(pm.hook, hook_name)
    found: dict[str, tuple[type, str]] = {}
    for impl in hook.get_hookimpls():
        plugin_name = pm.get_name(impl.plugin) or repr(impl.plugin)
        for cls in impl.function() or []:
            name = getattr(cls, "name", None)
            if not isinstance(name, str) or not name:
                raise IODAError(f"{kind} plugin {cls!r} from {plugin_name} has no string 'name'")
            if not (isinstance(cls, type) and issubclass(cls, base)):
                raise IODAError(
                    f"{kind} plugin {name!r} from {plugin_name} must subclass ioda.{base.__name__}"
                )
            if name in found and found[name][0] is not cls:
                raise IODAError(
                    f"two plugins claim the {kind} name {name!r}: "
                    f"{found[name][1]} ({found[name][0].__qualname__}) and "
                    f"{plugin_name} ({cls.__qualname__})"
                )
            found[name] = (cls, plugin_name)
    return {n: c for n, (c, _) in sorted(found.items())}


def get_plugin(kind: Kind, name: str) -> type:
    """The class registered as ``name`` for ``kind``; an unknown name lists the known ones."""
    plugins = registry(kind)
    if name not in plugins:
        raise IODAError(f"unknown {kind} {name!r}; available: {', '.join(plugins)}")
    return plugins[name]


def create(kind: Kind, name: str, **params: Any):
    """Instantiate the ``kind`` plugin ``name`` with ``params``; unknown parameters are an error."""
    cls = get_plugin(kind, name)
    allowed = cls.default_params()
    unknown = sorted(set(params) - set(allowed))
    if unknown:
        raise IODAError(
            f"{kind} {name!r} has no parameter(s) {unknown}; accepted: {sorted(allowed)}"
        )
    return cls(**params)
