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

Each task config key (``task.n_subgoals``, ``task.subgoal_margin``,
``task.history_rollouts``) overrides its level's value when set.
"""

from __future__ import annotations

from dataclasses import dataclass

from ioda.core.validation import IODAError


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
    """

    name: str
    n_subgoals: int
    margin: tuple[float, float]
    history_rollouts: int | None
    description: str
    plane: float = 3.0


LEVELS: dict[str, Level] = {level.name: level for level in (
    Level("near", 2, (0.2, 0.45), None,
          "two subgoals just outside the workspace (the paper's Fig. 2 layout)"),
    Level("mid", 1, (0.8, 1.3), None, "one subgoal 0.8-1.3 beyond the workspace's edge"),
    Level("sparse", 1, (0.8, 1.3), 10,
          "mid's layout, but the user watched only 10 rollouts: D is sparse"),
    Level("far", 1, (2.2, 3.0), None, "one subgoal 2.2-3.0 beyond the edge, on a wider plane",
          plane=4.0),
)}


def get_level(name: str) -> Level:
    """The level called ``name``; an unknown name lists the levels."""
    if name not in LEVELS:
        raise IODAError(f"unknown nav2d level {name!r}; available: {', '.join(LEVELS)}")
    return LEVELS[name]
