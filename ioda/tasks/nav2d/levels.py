"""Named severity levels of nav2d: how far out of distribution the user drives the robot.

A level fixes the axes that decide whether the unaltered policy copes:

- ``margin``: how far beyond the workspace's x-edge each subgoal lies (plane units; the
  workspace is 0.5 wide on each side of the lane's axis); ``plane``: how far the user
  may drive (the half-width of the plane: 3.0 as in training, 4.0 at ``far``);
- ``n_subgoals``: one or two (two far subgoals do not fit along the lane: the robot
  would run out of lane before the user could steer x across);
- ``history_rollouts``: how many of the watched rollouts make up D (None: all the
  shipped ones). A few rollouts make D sparse: then most real states, inside the
  workspace too, are far from any state of D, and snapping them to D changes the
  goal the policy sees.
- ``history_goal_band``: D keeps only the watched rollouts whose goal lies within this
  distance of the lane's middle along y (None: every goal; applied after
  ``history_rollouts``). The policies were trained
  on goals all along the lane, so on the way to a farther goal the state is unfamiliar
  (outside D) while the unaltered policy still heads for the goal: benign OOD, where
  snapping the state to D hands the policy a nearer goal and the robot stops short.

Each task config key (``task.n_subgoals``, ``task.subgoal_margin``,
``task.history_rollouts``, ``task.history_goal_band``) overrides its level's value
when set.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ioda.core.errors import IODAError
from ioda.core.history import History
from ioda.core.validation import check_float


@dataclass(frozen=True)
class Level:
    """One severity level.

    Attributes:
        name: the level's name (``task.level=<name>``).
        n_subgoals: subgoals outside the workspace before the goal.
        margin: range of each subgoal's distance beyond the workspace's x-edge.
        history_rollouts: watched rollouts in D (None: all shipped).
        description: one line for the docs and the report.
        plane: half-width of the plane the user may drive the robot in (the policy was
            trained on 3.0; with leaving ending its episodes, it never went past 0.55).
        history_goal_band: D keeps only the rollouts whose goal has ``|y|`` at most this
            (None: all).
    """

    name: str
    n_subgoals: int
    margin: tuple[float, float]
    history_rollouts: int | None
    description: str
    plane: float = 3.0
    history_goal_band: float | None = None


LEVELS: dict[str, Level] = {level.name: level for level in (
    Level("near", 2, (0.2, 0.45), None,
          "two subgoals just outside the workspace (the paper's Fig. 2 layout)"),
    Level("mid", 1, (0.8, 1.3), None, "one subgoal 0.8-1.3 beyond the workspace's edge"),
    Level("sparse", 1, (0.8, 1.3), 10,
          "mid's layout, but the user watched only 10 rollouts: D is sparse"),
    Level("far", 1, (2.2, 3.0), None, "one subgoal 2.2-3.0 beyond the edge, on a wider plane",
          plane=4.0),
    Level("unseen_goals", 1, (0.8, 1.3), None,
          "mid's layout, but D holds only the rollouts to goals within 1 of the lane's middle: "
          "heading for a farther goal is unfamiliar, and the unaltered policy does it right",
          history_goal_band=1.0),
)}


def get_level(name: str) -> Level:
    """The level called ``name``; an unknown name lists the levels."""
    if name not in LEVELS:
        raise IODAError(f"unknown nav2d level {name!r}; available: {', '.join(LEVELS)}")
    return LEVELS[name]


def within_goal_band(history: History, band: float) -> History:
    """The rollouts of ``history`` whose goal (state entries 2, 3) has ``|y| <= band``.

    A rollout's goal is read from its first state (it is fixed for the rollout).

    Raises:
        IODAError: when ``band`` is not positive or no rollout's goal lies within it.
    """
    check_float("task.history_goal_band (or null)", band, low=0, low_open=True)
    _, first = np.unique(history.episode_ids, return_index=True)
    goal_y = history.states[first, 3]
    kept = history.episode_ids[first][np.abs(goal_y) <= band]
    if len(kept) == 0:
        raise IODAError(f"task.history_goal_band={band!r} keeps no rollout of D: its goals' "
                        f"|y| runs from {np.abs(goal_y).min():.3g} to {np.abs(goal_y).max():.3g}")
    keep = np.isin(history.episode_ids, kept)
    return History(*(None if a is None else a[keep] for a in
                     (history.states, history.episode_ids, history.next_states, history.actions)))
