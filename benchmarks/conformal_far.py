"""False-alarm rate of conformally calibrated detectors on held-out in-distribution rollouts.

For each task's shipped history D (nav2d: both variants' policy seed 0; pour: carry
seed 0; lander: policy seed 0), each of ``--splits`` seeded splits of D's episodes gives three disjoint parts:
``test`` (30%: fresh in-distribution rollouts nobody fitted or calibrated on), ``cal``
(20%) and ``fit`` (the rest). Each detector is fitted on ``fit`` once per split, then
calibrated on ``cal`` ([Detector.calibrate][ioda.core.base.Detector.calibrate]) at each
alpha, per step and per episode; the false-alarm rate is the share of ``test`` steps
flagged (unit ``step``) or of ``test`` episodes flagged at any step (unit ``episode``).
Beside them, today's default: the detector's own 0.99 quantile of its scores, fitted on
``fit`` and ``cal`` together (nominally 1% of steps).

    python benchmarks/conformal_far.py --splits 5 --deep-svdd-splits 2 --out benchmarks/results
    python benchmarks/conformal_far.py --tasks lander --splits 5 --deep-svdd-splits 2  # lander's rows anew

Writes ``conformal_far.csv`` (one row per task, detector, calibration, alpha and split)
and ``conformal_far.md`` (mean and 95% t-interval over splits).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import pandas as pd

from ioda.core.calibration import Calibration, episode_scores, min_calibration
from ioda.core.files import atomic_write
from ioda.core.history import History
from ioda.core.plugins import create
from ioda.stats.format import format_mean_ci
from ioda.stats.intervals import mean_ci

ALPHAS = (0.01, 0.05, 0.1)
DETECTORS = {
    "knn": {},
    "iforest": {},
    "deep_svdd": {"progress": False},
    "window knn w5 max": {"inner": "knn", "w": 5},
}


def history_paths() -> dict[str, Path]:
    """Each task's (and nav2d variant's) shipped history of policy seed 0."""
    from ioda.tasks import lander, nav2d, pour

    return {"nav2d/leave_penalty": nav2d.history_path("leave_penalty", 0),
            "nav2d/return": nav2d.history_path("return", 0),
            "pour": pour.history_path(0), "lander": lander.history_path(0)}


def histories(tasks: tuple[str, ...] | None = None) -> dict[str, History]:
    """The histories of ``tasks`` (a task name covers its variants; None: every task)."""
    return {name: History.load(path) for name, path in history_paths().items()
            if tasks is None or name.split("/")[0] in tasks}


def split(history: History, seed: int) -> tuple[History, History, History]:
    """`(fit, cal, test)`: 50/20/30% of the episodes, a seeded draw."""
    episodes = np.random.default_rng(seed).permutation(np.unique(history.episode_ids))
    n_test, n_cal = round(0.3 * len(episodes)), round(0.2 * len(episodes))
    parts = (episodes[n_test + n_cal:], episodes[n_test:n_test + n_cal], episodes[:n_test])
    return tuple(_rows(history, np.isin(history.episode_ids, p)) for p in parts)


def _rows(history: History, keep: np.ndarray) -> History:
    return History(history.states[keep], history.episode_ids[keep])


def _joined(a: History, b: History) -> History:
    return History(np.vstack([a.states, b.states]), np.concatenate([a.episode_ids, b.episode_ids]))


def _fit(name: str, params: dict, history: History):
    kind = "window" if name.startswith("window") else name
    det = create("detector", kind, **params)
    return det.fit_history(history) if type(det).fits_history else det.fit(history.states)


def rates(det, test: History) -> tuple[float, float]:
    """Share of test steps flagged and of test episodes flagged at any step."""
    flags = [s > det.threshold_ for s in episode_scores(det, test)]
    return float(np.concatenate(flags).mean()), float(np.mean([f.any() for f in flags]))


def measure(splits: int, detectors=tuple(DETECTORS), slow_splits: int | None = None,
            tasks: tuple[str, ...] | None = None) -> pd.DataFrame:
    """The rows of the CSV; `deep_svdd` (tens of seconds a fit) on the first `slow_splits` only."""
    rows = []
    for task, history in histories(tasks).items():
        for seed in range(splits):
            fit, cal, test = split(history, seed)
            for name in detectors:
                if name == "deep_svdd" and slow_splits is not None and seed >= slow_splits:
                    continue
                params = DETECTORS[name]
                t0 = time.perf_counter()
                det = _fit(name, params, fit)
                for unit in ("step", "episode"):
                    n = cal.n_episodes if unit == "episode" else len(cal)
                    for alpha in ALPHAS:
                        if n < min_calibration(alpha):
                            continue
                        det.calibrate(cal, Calibration("conformal", alpha=alpha, unit=unit))
                        step_far, episode_far = rates(det, test)
                        rows.append({"task": task, "detector": name, "calibration": f"conformal/{unit}",
                                     "alpha": alpha, "split": seed, "n_cal": n,
                                     "far": step_far if unit == "step" else episode_far})
                default = _fit(name, params, _joined(fit, cal))
                step_far, episode_far = rates(default, test)
                rows.append({"task": task, "detector": name, "calibration": "quantile 0.99 (default)",
                             "alpha": np.nan, "split": seed, "n_cal": len(fit) + len(cal),
                             "far": step_far, "episode_far": episode_far})
                print(f"{task} split {seed} {name}: {time.perf_counter() - t0:.1f} s", flush=True)
    return pd.DataFrame(rows)


def table(frame: pd.DataFrame) -> str:
    lines = ["| task | detector | calibration | alpha | false alarms (mean ± 95% CI over splits) | n_cal |",
             "| --- | --- | --- | --- | --- | --- |"]
    keys = ["task", "detector", "calibration", "alpha"]
    for key, group in frame.groupby(keys, dropna=False, sort=False):
        mean, half = mean_ci(group["far"])
        alpha = "" if np.isnan(key[3]) else f"{key[3]:g}"
        lines.append(f"| {key[0]} | {key[1]} | {key[2]} | {alpha} | "
                     f"{format_mean_ci(mean, half, '.4f', '.4f')} | {int(group['n_cal'].iloc[0])} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--splits", type=int, default=5)
    parser.add_argument("--detectors", default=",".join(DETECTORS),
                        help=f"comma-separated, of: {', '.join(DETECTORS)}")
    parser.add_argument("--deep-svdd-splits", type=int, default=None,
                        help="run deep_svdd on this many of the splits only (default: all)")
    parser.add_argument("--tasks", default=None,
                        help="comma-separated tasks to measure (default: all); the other tasks' "
                             "rows of an existing conformal_far.csv are kept")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results"))
    args = parser.parse_args(argv)
    tasks = tuple(args.tasks.split(",")) if args.tasks else None
    frame = measure(args.splits, args.detectors.split(","), args.deep_svdd_splits, tasks)
    old = args.out / "conformal_far.csv"
    if tasks is not None and old.is_file():
        kept = pd.read_csv(old)
        kept = kept[~kept["task"].str.split("/").str[0].isin(tasks)]
        frame = pd.concat([kept, frame], ignore_index=True)
    args.out.mkdir(parents=True, exist_ok=True)
    atomic_write(args.out / "conformal_far.csv", lambda f: frame.to_csv(f, index=False))
    text = table(frame)
    atomic_write(args.out / "conformal_far.md", lambda f: f.write(text.encode()))
    print(text)


if __name__ == "__main__":
    main()
