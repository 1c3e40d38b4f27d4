"""The oracle labels a known-quality detector reproduces, computed from the state alone.

Each label is the one a task reports per step as ``oracle_<label>``
([ioda.core.detection][]), recomputed from what a detector sees: the state, and the
history D it is fitted on.

- ``nav2d_outside``: the robot is outside the workspace (nav2d's ``oracle_outside``;
  states ``[x, y, goal_x, goal_y]``).
- ``pour_tilted``: the cup is tilted beyond anything in D (pour's ``oracle_tilted``;
  8-entry states); the largest roll of D is read at fit.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from ioda.core.errors import IODAError

Labeller = Callable[[np.ndarray], np.ndarray]


def _nav2d_outside(history: np.ndarray) -> Labeller:
    from ioda.tasks.nav2d.env import outside_workspace

    return outside_workspace


def _pour_tilted(history: np.ndarray) -> Labeller:
    from ioda.tasks.pour.oracle import ROLL, tilted_beyond

    largest = float(np.abs(history[:, ROLL]).max())  # as ioda.tasks.pour.oracle.max_roll
    return lambda states: tilted_beyond(states, largest)


@dataclass(frozen=True)
class Label:
    """One task's oracle label: the state dimension it applies to and how to fit it on D."""

    name: str
    dim: int
    fit: Callable[[np.ndarray], Labeller]


LABELS: dict[str, Label] = {label.name: label for label in (
    Label("nav2d_outside", 4, _nav2d_outside),
    Label("pour_tilted", 8, _pour_tilted),
)}


def resolve(label: str, dim: int) -> Label:
    """The label called ``label``, or with ``"auto"`` the one for states of dimension ``dim``."""
    if label == "auto":
        found = [lab for lab in LABELS.values() if lab.dim == dim]
        if len(found) != 1:
            raise IODAError(f"label='auto' knows no task with {dim}-dimensional states; known: "
                            + ", ".join(f"{lab.name} ({lab.dim})" for lab in LABELS.values()))
        return found[0]
    if label not in LABELS:
        raise IODAError(f"unknown label {label!r}; available: auto, {', '.join(LABELS)}")
    chosen = LABELS[label]
    if chosen.dim != dim:
        raise IODAError(f"label {label!r} applies to {chosen.dim}-dimensional states, but the "
                        f"history's have {dim}")
    return chosen
