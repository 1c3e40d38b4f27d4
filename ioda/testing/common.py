"""What the check modules share: the plugin case, the checks every plugin gets, expecting errors."""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterable
from typing import Any, ClassVar

from ioda.core.base import Component
from ioda.core.errors import IODAError

Check = tuple[str, Callable[[], None]]
"""A named check: ``(name, check)``; ``check()`` raises `AssertionError` naming the broken rule."""


def prototype(obj, base: type, params: dict | None) -> Component:
    """An unfitted instance to check: a class with its `test_params`, or the instance given."""
    if isinstance(obj, type):
        if not issubclass(obj, base):
            raise AssertionError(f"{obj.__name__} must subclass ioda.{base.__name__}")
        return obj(**{**obj.test_params, **(params or {})})
    if not isinstance(obj, base):
        raise AssertionError(f"{obj!r} must be an ioda.{base.__name__}")
    return fresh(obj, params)


def fresh(proto: Component, params: dict | None = None) -> Any:
    """A new unfitted instance with `proto`'s parameters (what `clone` makes, uncopied)."""
    return type(proto)(**{**proto.get_params(deep=False), **(params or {})})


class PluginCase:
    """A plugin to check: ``proto``, the unfitted instance, and ``cls``, its class.

    Args:
        plugin: a plugin class (built with its `test_params`) or unfitted instance.
        params: constructor arguments that override those.
    """

    base: ClassVar[type] = Component
    """The contract the plugin must implement."""

    def __init__(self, plugin, params: dict | None = None):
        self.proto = prototype(plugin, self.base, params)
        self.cls = type(self.proto)

    def fresh(self) -> Any:
        """A new unfitted plugin with the checked parameters."""
        return fresh(self.proto)


def expect_error(exc_types, fn: Callable[[], Any], rule: str) -> None:
    """Raise `AssertionError` saying `rule` unless `fn()` raises one of `exc_types`."""
    try:
        fn()
    except exc_types:
        return
    except Exception as exc:  # noqa: BLE001 - the wrong exception type is the failure
        raise AssertionError(f"{rule}: raised {type(exc).__name__}: {exc}") from exc
    raise AssertionError(f"{rule}: no error was raised")


def expect_valid(check: Callable[..., Any], *args, **kwargs) -> Any:
    """Run a [validation][ioda.core.validation] check such as `check_int`; its refusal is the
    `AssertionError` of a broken rule (its `IODAError` message, unchanged)."""
    try:
        return check(*args, **kwargs)
    except IODAError as exc:
        raise AssertionError(str(exc)) from None


def named(fn: Callable[..., None], *args: Any) -> Check:
    """``(fn.__name__, check)`` where ``check()`` calls ``fn(*args)``."""

    @functools.wraps(fn)
    def check() -> None:
        fn(*args)

    return fn.__name__, check


def case_of(obj, case_type: type, options: dict[str, Any]):
    """``obj`` itself when it is already a ``case_type``, else a new case built from it."""
    if isinstance(obj, case_type):
        if options:
            raise TypeError(f"options {sorted(options)} must be given when the "
                            f"{case_type.__name__} is built, not with it")
        return obj
    return case_type(obj, **options)


def run_all(checks: Iterable[Check]) -> None:
    """Run every check; the first failure is raised with the check's name in front."""
    for name, check in checks:
        try:
            check()
        except AssertionError as exc:
            raise AssertionError(f"{name}: {exc}") from exc


def _proto(plugin, options: dict[str, Any]) -> Component:
    """The unfitted plugin to check, from a case, a class or an instance."""
    if isinstance(plugin, PluginCase):
        return case_of(plugin, type(plugin), options).proto
    return prototype(plugin, Component, options.get("params"))


def check_name(plugin, **options) -> None:
    """The class's ``name`` is an identifier; no ``__init__`` parameter ends in ``_``.

    Args:
        plugin: a plugin class (built with its `test_params`), an unfitted instance or a
            [PluginCase][ioda.testing.common.PluginCase].
        **options: `params`, constructor arguments that override the class's
            `test_params`; the other options of a case (`dim`, `seed`, ...) do not bear
            on it. A case takes none: it was built with them.
    """
    cls = type(_proto(plugin, options))
    name = getattr(cls, "name", None)
    if not isinstance(name, str) or not name.isidentifier():
        raise AssertionError(f"{cls.__name__}.name must be an identifier string, got {name!r}")
    for key in cls.default_params():
        if key.endswith("_"):
            raise AssertionError(f"{cls.__name__} parameter {key!r} must not end in '_'")


def check_clone(plugin, **options) -> None:
    """``sklearn.base.clone`` gives an equal unfitted plugin; the params are ``__init__``'s.

    Takes what [check_name][ioda.testing.common.check_name] takes.
    """
    from sklearn.base import clone

    proto = _proto(plugin, options)
    params = proto.get_params(deep=False)
    twin = clone(proto)
    if type(twin) is not type(proto) or twin.get_params(deep=False).keys() != params.keys():
        raise AssertionError("sklearn.base.clone must give an equal unfitted instance")
    if twin.set_params(**params) is not twin:
        raise AssertionError("set_params must return self")
    if sorted(params) != sorted(type(proto).default_params()):
        raise AssertionError(f"get_params() keys {sorted(params)} must be the __init__ "
                             f"parameters {sorted(type(proto).default_params())}")
