"""Per-trial measures of the pour study beyond pour error: the paper's observed patterns.

* [flowers_watered][ioda.tasks.pour.measures.flowers_watered] and
  [top_two_share][ioda.tasks.pour.measures.top_two_share]: the STOP condition's "many of the
  beads will accidentally be poured into one or two flowers as opposed to an even spread".
* [away_from_user][ioda.tasks.pour.measures.away_from_user]: the RL condition's "it would
  begin to move away from the participant". The participant stands on the -y side of the
  bed (where the side camera is), so away is +y.
* [phase_deviation][ioda.tasks.pour.measures.phase_deviation] and
  [path_deviation][ioda.tasks.pour.measures.path_deviation]: how far the robot strayed
  from the carry the user watched, measured against that carry itself (at the same time,
  and anywhere along its path) rather than with IODA's nearest-neighbour rule, so the
  measure of expectation does not share the projection's assumptions.
"""

from __future__ import annotations

import numpy as np

from ioda.tasks.pour.model import BIN_TARGET_G

USER_SIDE_Y = -1.0  # the participant stands on the -y side of the bed


def flowers_watered(bin_masses_g, share: float = 0.5, target_g: float = BIN_TARGET_G) -> int:
    """How many bins got at least ``share`` of their ``target_g``.

    Example:
        >>> flowers_watered([68, 40, 10, 0, 200])
        3
    """
    return int(np.sum(np.asarray(bin_masses_g, dtype=float) >= share * target_g))


def top_two_share(bin_masses_g) -> float:
    """The fraction of the beads in bins that went to the two fullest bins (NaN if none).

    0.4 is an even spread over five bins; 1.0 means one or two flowers got everything.

    Example:
        >>> top_two_share([68, 68, 68, 68, 68])
        0.4
    """
    m = np.sort(np.asarray(bin_masses_g, dtype=float))[::-1]
    total = m.sum()
    return float(m[:2].sum() / total) if total > 0 else float("nan")


def away_from_user(trajectory, start_y: float = 0.0) -> float:
    """The farthest the cup got from the bed's centre line away from the user (m, >= 0).

    Args:
        trajectory: cup positions ``(T, 3)``.
        start_y: the y of the bed's centre line.
    """
    y = np.asarray(trajectory, dtype=float)[:, 1] - start_y
    return float(max(0.0, (-USER_SIDE_Y * y).max())) if len(y) else 0.0


def _carry_at(carry_cup: np.ndarray, steps: int) -> np.ndarray:
    """The watched carry's cup position at each of ``steps`` steps (held at its end)."""
    idx = np.minimum(np.arange(steps), len(carry_cup) - 1)
    return carry_cup[idx]


def phase_deviation(trajectory, carry_cup) -> float:
    """Mean distance (m) from the cup to where the watched carry had it at the same time.

    The expectation user's own model of the robot: at time t the cup is where it was at t
    in the carry it watched (and stays at the goal once that carry ended).

    Args:
        trajectory: cup positions of the trial ``(T, 3)``.
        carry_cup: cup positions of the watched bed carry ``(T_D, 3)``, same time step.
    """
    cup = np.asarray(trajectory, dtype=float)
    ref = _carry_at(np.asarray(carry_cup, dtype=float), len(cup))
    return float(np.linalg.norm(cup - ref, axis=1).mean()) if len(cup) else float("nan")


def path_deviation(trajectory, carry_cup) -> float:
    """Mean distance (m) from the cup to the nearest point of the watched carry's path.

    Timing does not count here: a robot that stops on the familiar path scores 0.

    Args:
        trajectory: cup positions of the trial ``(T, 3)``.
        carry_cup: cup positions of the watched bed carry ``(T_D, 3)``.
    """
    cup = np.asarray(trajectory, dtype=float)
    path = np.asarray(carry_cup, dtype=float)
    if not len(cup):
        return float("nan")
    a, b = path[:-1], path[1:]
    ab = b - a
    length2 = np.maximum((ab**2).sum(axis=1), 1e-12)
    # Distance of every cup position to every segment of the path.
    t = np.clip(((cup[:, None, :] - a[None]) * ab[None]).sum(-1) / length2[None], 0.0, 1.0)
    nearest = a[None] + t[..., None] * ab[None]
    return float(np.linalg.norm(cup[:, None, :] - nearest, axis=-1).min(axis=1).mean())
