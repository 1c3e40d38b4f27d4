"""The error types of every ioda component, and how a message names the component."""

from __future__ import annotations

from typing import Any

from sklearn.exceptions import NotFittedError as _SklearnNotFittedError


class IODAError(ValueError):
    """Raised for bad input to any ioda component; the message names the value and what is accepted."""


class NotFittedError(IODAError, _SklearnNotFittedError, RuntimeError):
    """Raised when a component is used before `fit`.

    It is also scikit-learn's `NotFittedError`, so code written for scikit-learn
    estimators catches it.
    """


def owner_prefix(owner: Any) -> str:
    """``"<name>: "`` for the plugin (or name) a message is about; ``""`` for None.

    A plugin is named by its registered ``name``, else by its class name.
    """
    if owner is None:
        return ""
    name = owner if isinstance(owner, str) else getattr(type(owner), "name", type(owner).__name__)
    return f"{name}: "
