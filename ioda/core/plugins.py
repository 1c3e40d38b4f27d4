"""The plugin manager: hookspecs, the ``ioda`` entry-point group, then the built-ins.

A broken plugin never breaks the others. A package whose module does not import, a hook
that raises, a class without a name or of the wrong base, a task that misses part of its
contract ([contract_problems][ioda.core.task.contract_problems]), two plugins claiming
one name: each is reported with a [PluginWarning][ioda.core.plugins.PluginWarning] naming
the package and the problem, left out of [registry][ioda.core.plugins.registry], and
refused with that error only when selected by name ([get_plugin][ioda.core.plugins.get_plugin]).
"""

from __future__ import annotations

import importlib
import importlib.metadata
import warnings
from typing import Any, Literal

import pluggy

from ioda.core import hookspecs
from ioda.core.base import Detector, Metric, Search
from ioda.core.errors import IODAError
from ioda.core.task import Task, contract_problems

DEFAULT_PLUGINS = (
    "ioda.plugins.detectors.action_spread",
    "ioda.plugins.detectors.baselines",
    "ioda.plugins.detectors.deep_svdd",
    "ioda.plugins.detectors.iforest",
    "ioda.plugins.detectors.knn",
    "ioda.plugins.detectors.pyod_adapter",
    "ioda.plugins.detectors.value_gate",
    "ioda.plugins.detectors.window",
    "ioda.plugins.metrics.learned",
    "ioda.plugins.metrics.lp",
    "ioda.plugins.metrics.mahalanobis",
    "ioda.plugins.searches.brute",
    "ioda.plugins.searches.kdtree",
    "ioda.plugins.searches.faiss_search",
    "ioda.plugins.searches.hull_tree",
    "ioda.tasks.lander",
    "ioda.tasks.nav2d",
    "ioda.tasks.pour",
)
ENTRY_POINT_GROUP = "ioda"

Kind = Literal["detector", "metric", "search", "task"]
_HOOKS: dict[str, tuple[str, type]] = {
    "detector": ("register_detectors", Detector),
    "metric": ("register_metrics", Metric),
    "search": ("register_searches", Search),
    "task": ("register_tasks", Task),
}


class PluginWarning(UserWarning):
    """A plugin that could not be registered: the message names its package and the problem."""


class _Manager(pluggy.PluginManager):
    """pluggy's manager, remembering where each plugin came from and what failed to load."""

    def __init__(self):
        super().__init__("ioda")
        self.sources: dict[str, str] = {}  # plugin name in the manager -> the package it came from
        self.load_problems: list[str] = []  # entry points that did not import, unknown hooks


_pm: _Manager | None = None


def _warn(problem: str) -> None:
    warnings.warn(problem, PluginWarning, stacklevel=4)  # the caller of registry()


def _load_entry_points(pm: _Manager) -> None:
    """Register every module of the ``ioda`` entry-point group; one that fails is a problem, not a crash."""
    for dist in importlib.metadata.distributions():
        for ep in dist.entry_points:
            if ep.group != ENTRY_POINT_GROUP or pm.get_plugin(ep.name) or pm.is_blocked(ep.name):
                continue
            source = f"package {dist.metadata['name']!r} (entry point {ep.name} = {ep.value})"
            try:
                pm.register(ep.load(), name=ep.name)
            except Exception as exc:  # noqa: BLE001 - any failure of a third party's import
                pm.load_problems.append(f"{source} was not loaded: {type(exc).__name__}: {exc}")
                continue
            pm.sources[ep.name] = source


def _check_hooks(pm: _Manager) -> None:
    """pluggy's ``check_pending``, as problems: a hook ioda does not declare is most likely a typo."""
    known = sorted(hook for hook, _ in _HOOKS.values())
    for hook_name in list(vars(pm.hook)):
        hook = getattr(pm.hook, hook_name)
        if hook_name.startswith("_") or hook.has_spec():
            continue
        for impl in hook.get_hookimpls():
            if not impl.optionalhook:
                pm.load_problems.append(
                    f"{source_of(pm, impl.plugin)} defines the hook {hook_name!r}, which ioda does not "
                    f"declare (its hooks: {', '.join(known)}); that hook registers nothing")


def get_plugin_manager() -> pluggy.PluginManager:
    """The process-wide plugin manager, built on first use.

    Built lazily so that a third-party plugin may ``import ioda`` at its top level.
    """
    global _pm
    if _pm is None:
        pm = _Manager()
        pm.add_hookspecs(hookspecs)
        _load_entry_points(pm)
        for module in DEFAULT_PLUGINS:
            pm.register(importlib.import_module(module), name=module)
        _check_hooks(pm)
        _pm = pm
    return _pm


def source_of(pm: _Manager, plugin: Any) -> str:
    """The package a registered plugin module came from, for messages."""
    name = pm.get_name(plugin) or repr(plugin)
    return pm.sources.get(name, f"module {name!r}")


def _collect(kind: str) -> tuple[dict[str, type], dict[str, str], list[str]]:
    """The good plugins of ``kind`` by name, the broken ones' problems by name, and the others.

    The others are problems without a plugin name: an entry point that did not import, a
    hook that raised, a class without a name. Every problem is warned about.
    """
    if kind not in _HOOKS:
        raise IODAError(f"unknown plugin kind {kind!r}; expected one of {sorted(_HOOKS)}")
    hook_name, base = _HOOKS[kind]
    pm = get_plugin_manager()
    found: dict[str, list[tuple[type, str]]] = {}
    problems: dict[str, str] = {}
    unnamed: list[str] = []
    for impl in getattr(pm.hook, hook_name).get_hookimpls():
        source = source_of(pm, impl.plugin)
        try:
            classes = list(impl.function() or [])
        except Exception as exc:  # noqa: BLE001 - a third party's hook may fail in any way
            unnamed.append(f"{source}: {hook_name}() raised {type(exc).__name__}: {exc}")
            continue
        for cls in classes:
            name = getattr(cls, "name", None)
            if not isinstance(name, str) or not name:
                unnamed.append(f"{kind} plugin {cls!r} from {source} has no string 'name'")
                continue
            if not (isinstance(cls, type) and issubclass(cls, base)):
                problems[name] = f"{kind} plugin {name!r} from {source} must subclass ioda.{base.__name__}"
                continue
            if kind == "task" and (broken := contract_problems(cls)):
                problems[name] = (f"task {name!r} from {source} does not meet the task contract: "
                                  f"{'; '.join(broken)}")
                continue
            claims = found.setdefault(name, [])
            if all(cls is not other for other, _ in claims):
                claims.append((cls, source))
    good = {}
    for name, claims in sorted(found.items()):
        if len(claims) > 1:
            listed = " and ".join(f"{source} ({cls.__qualname__})" for cls, source in claims)
            problems[name] = f"two plugins claim the {kind} name {name!r}: {listed}; uninstall or rename one"
        elif name not in problems:
            good[name] = claims[0][0]
    unnamed = [*pm.load_problems, *unnamed]
    for problem in [*unnamed, *problems.values()]:
        _warn(problem)
    return good, problems, unnamed


def registry(kind: Kind) -> dict[str, type]:
    """Return ``{name: class}`` of every registered plugin of ``kind`` that is not broken.

    A broken plugin (see the module's docstring) is left out with a
    [PluginWarning][ioda.core.plugins.PluginWarning].

    Raises:
        IODAError: for an unknown kind.
    """
    return _collect(kind)[0]


def get_plugin(kind: Kind, name: str) -> type:
    """The class registered as ``name`` for ``kind``.

    Raises:
        IODAError: the recorded problem of a broken plugin of that name; for an unknown
            name, the names that exist (and the packages that failed to load).
    """
    plugins, problems, unnamed = _collect(kind)
    if name in problems:
        raise IODAError(problems[name])
    if name not in plugins:
        also = f" (not loaded: {'; '.join(unnamed)})" if unnamed else ""
        raise IODAError(f"unknown {kind} {name!r}; available: {', '.join(plugins)}{also}")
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
