"""Ground truth for OOD detection in the pour task: which steps really were out of D.

Two labels per step, each independent of any detector:

* [tilted_beyond][ioda.tasks.pour.oracle.tilted_beyond]: the cup is tilted beyond anything
  in D (the roll's magnitude exceeds the largest in D's states). This is the situation the
  study's detector was meant to catch: D never pours.
* [BehaviourOracle][ioda.tasks.pour.oracle.BehaviourOracle]: the policy does something else
  with the robot's axes than it did in D in the same situation of the robot (the state of
  D nearest in the cup's offset to the goal and its velocity, the roll left out): the
  user's tilt changes what the robot does. A tilt the policy ignores is out of D but
  harmless; this label says where IODA's help matters.

[flag_rates][ioda.tasks.pour.oracle.flag_rates] turns a run's per-step flags into true- and
false-positive rates against a label; the run's detection AUROC against each label comes
from the detector's per-step scores, which the episode loop records ([ioda.core.detection][]).
[intervention_cost][ioda.tasks.pour.oracle.intervention_cost] is what IODA's flags cost:
the share of the projected steps on which the unaltered policy was right, "right" being
the behavioural label's negative (the policy drives the cup's x, y, z as it did in D in the
same robot situation, so the tilt did not change what the robot does).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ioda.core.errors import IODAError
from ioda.core.history import History

ROLL, ROLL_RATE = 3, 7  # the wrist entries of the observation
ROBOT_AXES = [0, 1, 2]  # the action axes the policy drives
ROBOT_STATE = [0, 1, 2, 4, 5, 6]  # the robot's own observation entries: offset to goal, velocity


def max_roll(history: History) -> float:
    """The largest roll magnitude (rad) among the states of ``history``."""
    return float(np.abs(history.states[:, ROLL]).max())


def tilted_beyond(states, history_max_roll: float) -> np.ndarray:
    """Per state ``(n, 8)``: is the cup tilted beyond anything in D?

    Args:
        states: real observations, one per row.
        history_max_roll: the largest roll magnitude in D (rad), see
            [max_roll][ioda.tasks.pour.oracle.max_roll].
    """
    states = np.atleast_2d(np.asarray(states, dtype=np.float64))
    return np.abs(states[:, ROLL]) > history_max_roll


class BehaviourOracle:
    """Per state: does the policy's x, y, z command differ from D's in the same robot situation?

    For each state, the state of D nearest in the robot's own entries (the cup's offset to
    the goal and its velocity; L2) is looked up, and the policy's command there (D's
    recorded action) is compared with the policy's command at the state; true where any of
    the x, y, z commands differs by more than ``tol`` (action units, 1 = full speed). Every
    state of D itself is false.

    Args:
        history: D, with ``actions``.
        policy: the carry policy, ``(n, 8) -> (n, 4)``.
        tol: the largest difference still counted as the same behaviour.

    Raises:
        IODAError: for a history without actions or a ``tol`` that is not positive.
    """

    def __init__(self, history: History, policy: Callable[[np.ndarray], np.ndarray],
                 tol: float = 0.25):
        from scipy.spatial import cKDTree

        if not tol > 0:
            raise IODAError(f"task.oracle_tol={tol!r} must be > 0 (action units)")
        if history.actions is None:
            raise IODAError("the behavioural oracle needs D's actions; the history has none")
        self.policy, self.tol = policy, float(tol)
        self.tree = cKDTree(history.states[:, ROBOT_STATE])
        self.actions = np.asarray(history.actions, dtype=np.float64)

    def __call__(self, states) -> np.ndarray:
        states = np.atleast_2d(np.asarray(states, dtype=np.float32))
        if not len(states):
            return np.zeros(0, dtype=bool)
        _, nearest = self.tree.query(states[:, ROBOT_STATE])
        here = np.asarray(self.policy(states), dtype=np.float64)
        diff = np.abs(here[:, ROBOT_AXES] - self.actions[nearest][:, ROBOT_AXES]).max(axis=1)
        return diff > self.tol


def flag_rates(flags, label) -> tuple[float, float]:
    """True- and false-positive rate of the per-step ``flags`` against ``label``.

    NaN where the label has no positive (for the TPR) or no negative (for the FPR) step.

    Example:
        >>> flag_rates([True, True, False, False], [True, False, True, False])
        (0.5, 0.5)
    """
    flags, label = np.asarray(flags, dtype=bool), np.asarray(label, dtype=bool)
    if flags.shape != label.shape:
        raise IODAError(f"flags {flags.shape} and label {label.shape} must have one entry per step")
    tpr = float(flags[label].mean()) if label.any() else float("nan")
    fpr = float(flags[~label].mean()) if (~label).any() else float("nan")
    return tpr, fpr


def intervention_cost(flags, right) -> float:
    """Of the steps flagged (and so projected), the share on which the policy was ``right``.

    NaN when no step was flagged (``never``, or a condition without IODA): nothing was
    projected, so nothing was projected needlessly.

    Example:
        >>> intervention_cost([True, True, True, False], [True, False, False, True])
        0.3333333333333333
    """
    flags, right = np.asarray(flags, dtype=bool), np.asarray(right, dtype=bool)
    if flags.shape != right.shape:
        raise IODAError(f"flags {flags.shape} and right {right.shape} must have one entry per step")
    return float(right[flags].mean()) if flags.any() else float("nan")
