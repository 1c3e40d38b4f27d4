"""How a detector's threshold is set: the quantile of D (default) or conformal calibration.

`quantile` (what every detector has always done): the threshold is the detector's own
`quantile` of its scores on the states it was fitted on. `conformal` holds episodes of D
out of fitting and sets the threshold from their scores with the finite-sample correction
of split conformal prediction: with `n` calibration scores, the threshold is the
`k`-th smallest, `k = ceil((n + 1)(1 - alpha))`, so a fresh score exchangeable with them
exceeds it with probability at most `alpha` (and at least `alpha - 1/(n + 1)` without
ties). That needs `n >= ceil(1/alpha) - 1` scores
([min_calibration][ioda.core.calibration.min_calibration]): 9 for alpha = 0.1, 19 for
0.05, 99 for 0.01.

Which episodes are held out: a seeded draw of `round(holdout * episodes)` of D's
episodes (at least one, and at least one left to fit on). What is a score:

- `unit="step"`: every step of the held-out episodes, pooled; `alpha` bounds the share of
  in-distribution *steps* flagged (episodes are the exchangeable units, so the bound holds
  on average over fresh episodes; steps of one episode are not independent).
- `unit="episode"`: one score per held-out episode, its largest; `alpha` bounds the share
  of fresh in-distribution *episodes* flagged at any step (exact, and what a monitor that
  stops a robot needs; it needs `min_calibration(alpha)` held-out episodes).
- `bin_steps=b` (with `unit="step"`): a threshold per bin of `b` time steps, as
  FAIL-Detect's time-varying bands; a bin with fewer than `min_calibration(alpha)` scores
  uses the pooled threshold. The IODA step counts the steps since its `reset()`.

A detector marked `baseline` (`never`, `always`) keeps its own threshold.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from ioda.core.errors import IODAError
from ioda.core.validation import check_float, check_int

METHODS = ("quantile", "conformal")
UNITS = ("step", "episode")


@dataclass(frozen=True)
class Calibration:
    """How [ioda.build][ioda.core.build.build] calibrates the detector's threshold.

    Args:
        method: `quantile` (the detector's own quantile of its scores on D) or `conformal`.
        alpha: the false-alarm rate conformal calibration bounds, in (0, 1).
        holdout: share of D's episodes held out of fitting to calibrate on, in (0, 1).
        unit: `step` (bound the share of steps flagged) or `episode` (the share of episodes
            flagged at any step).
        bin_steps: with `unit="step"`, a threshold per bin of this many time steps; None
            for one threshold.
        seed: seed of the draw of held-out episodes.

    Example:
        >>> Calibration.of({"method": "conformal", "alpha": 0.1}).alpha
        0.1
    """

    method: str = "quantile"
    alpha: float = 0.05
    holdout: float = 0.2
    unit: str = "step"
    bin_steps: int | None = None
    seed: int = 0

    def __post_init__(self):
        if self.method not in METHODS:
            raise IODAError(f"calibration method {self.method!r} is unknown; accepted: "
                            f"{', '.join(METHODS)}")
        if self.unit not in UNITS:
            raise IODAError(f"calibration unit {self.unit!r} is unknown; accepted: {', '.join(UNITS)}")
        check_float("alpha", self.alpha, low=0, high=1, low_open=True, high_open=True,
                    owner="calibration")
        check_float("holdout", self.holdout, low=0, high=1, low_open=True, high_open=True,
                    owner="calibration")
        if self.bin_steps is not None:
            check_int("bin_steps (or null)", self.bin_steps, low=1, owner="calibration")
            if self.unit != "step":
                raise IODAError("calibration bin_steps needs unit='step'; a per-episode score "
                                f"has no time step (got unit={self.unit!r})")
        check_int("seed", self.seed, low=0, owner="calibration")

    @classmethod
    def of(cls, spec: Calibration | Mapping[str, Any] | None) -> Calibration:
        """A calibration from itself, a mapping of its fields (a config node) or None (the default)."""
        if spec is None or isinstance(spec, Calibration):
            return spec or cls()
        unknown = sorted(set(spec) - set(cls.__dataclass_fields__))
        if unknown:
            raise IODAError(f"calibration has no field(s) {unknown}; accepted: "
                            f"{sorted(cls.__dataclass_fields__)}")
        return cls(**dict(spec))

    @property
    def conformal(self) -> bool:
        """Whether episodes are held out and calibrated on."""
        return self.method == "conformal"

    def record(self) -> dict[str, Any]:
        """The fields that bear on the threshold, for provenance (only `method` for `quantile`)."""
        return asdict(self) if self.conformal else {"method": self.method}


def min_calibration(alpha: float) -> int:
    """The fewest calibration scores for which the conformal threshold at `alpha` is finite.

    Example:
        >>> min_calibration(0.1), min_calibration(0.05), min_calibration(0.01)
        (9, 19, 99)
    """
    n = max(0, math.ceil(1 / alpha - 1 - 1e-9))
    while _rank(n, alpha) > n:  # guard the float rounding of 1/alpha
        n += 1
    return n


def _rank(n: int, alpha: float) -> int:
    return math.ceil((n + 1) * (1 - alpha) - 1e-9)


def conformal_threshold(scores, alpha: float) -> float:
    """The `ceil((n + 1)(1 - alpha))`-th smallest of `n` calibration scores.

    A state is flagged when its score is above the threshold, so a fresh score
    exchangeable with `scores` is flagged with probability at most `alpha`.

    Raises:
        IODAError: with fewer than [min_calibration][ioda.core.calibration.min_calibration]
            scores (the threshold would be infinite), naming how many are needed.

    Example:
        >>> conformal_threshold(range(1, 20), 0.1)  # n = 19: the 18th smallest
        18.0
    """
    s = np.sort(np.asarray(scores, dtype=np.float64).reshape(-1))
    n = len(s)
    if n < min_calibration(alpha):
        raise IODAError(f"conformal calibration at alpha={alpha} needs at least "
                        f"{min_calibration(alpha)} calibration scores, got {n}; hold out more "
                        "episodes (calibration holdout) or raise alpha")
    return float(s[_rank(n, alpha) - 1])


def split_episodes(history, calibration: Calibration):
    """`(fit, held_out)`: D's episodes split by the calibration's seeded draw.

    Raises:
        IODAError: when D has fewer than 2 episodes, or, for `unit="episode"`, fewer
            held-out episodes than `min_calibration(alpha)`.
    """
    from ioda.core.history import History

    episodes = np.unique(history.episode_ids)
    if len(episodes) < 2:
        raise IODAError(f"conformal calibration holds episodes of D out of fitting; D has "
                        f"{len(episodes)} episode(s), it needs at least 2")
    n_out = min(max(1, round(calibration.holdout * len(episodes))), len(episodes) - 1)
    if calibration.unit == "episode" and n_out < min_calibration(calibration.alpha):
        raise IODAError(f"conformal calibration per episode at alpha={calibration.alpha} needs "
                        f"{min_calibration(calibration.alpha)} held-out episodes; holdout="
                        f"{calibration.holdout} of D's {len(episodes)} episodes holds out {n_out}")
    rng = np.random.default_rng(calibration.seed)
    held = np.isin(history.episode_ids, rng.choice(episodes, size=n_out, replace=False))

    def part(rows):
        return History(*(None if a is None else a[rows] for a in
                         (history.states, history.episode_ids, history.next_states,
                          history.actions)))

    return part(~held), part(held)


def episode_scores(detector, history) -> list[np.ndarray]:
    """The detector's scores of each episode of `history`, in order of appearance.

    A detector that declares `stateful` scores each episode from its start
    (`reset()`, then `score_next`), as a control loop would.
    """
    _, first = np.unique(history.episode_ids, return_index=True)
    out = []
    stateful = type(detector).stateful
    if not stateful:
        all_scores = np.asarray(detector.score(history.states), dtype=np.float64)
    for ep in history.episode_ids[np.sort(first)]:
        rows = np.flatnonzero(history.episode_ids == ep)
        if stateful:
            detector.reset()
            out.append(np.asarray(detector.score_next(history.states[rows]), dtype=np.float64))
        else:
            out.append(all_scores[rows])
    if stateful:
        detector.reset()
    return out


def calibrate(detector, held_out, calibration: Calibration):
    """Set `detector.threshold_` (and `time_thresholds_`) conformally on `held_out`; returns it.

    The detector is fitted already, on episodes other than `held_out`'s. Its
    `calibration_` then records the calibration's fields, `n_scores` and `n_episodes`.
    """
    per_episode = episode_scores(detector, held_out)
    alpha = calibration.alpha
    if calibration.unit == "episode":
        scores = np.array([s.max() if len(s) else -np.inf for s in per_episode])
    else:
        scores = np.concatenate(per_episode)
    if not np.isfinite(scores).all():
        raise IODAError(f"detector {type(detector).__name__} gave non-finite scores to "
                        f"{int((~np.isfinite(scores)).sum())} held-out states; cannot calibrate")
    detector.threshold_ = conformal_threshold(scores, alpha)
    detector.time_thresholds_ = None
    if calibration.bin_steps is not None:
        steps = np.concatenate([np.arange(len(s)) for s in per_episode]) // calibration.bin_steps
        bins = np.full(int(steps.max()) + 1, detector.threshold_)
        for b in range(len(bins)):
            in_bin = scores[steps == b]
            if len(in_bin) >= min_calibration(alpha):
                bins[b] = conformal_threshold(in_bin, alpha)
        detector.time_thresholds_ = bins
        detector.time_bin_steps_ = int(calibration.bin_steps)
    detector.calibration_ = {**calibration.record(), "n_scores": int(len(scores)),
                             "n_episodes": len(per_episode)}
    return detector
