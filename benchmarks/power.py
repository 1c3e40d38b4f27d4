"""Resolving power of a leaderboard: which differences in detection quality a preset's size separates.

The detectors of known quality (``benchmarks/known_quality``: ``known<q>`` flags agree
with the task's oracle label on ``q``% of states) differ by known amounts. From ONE
large sweep that ran them (beside any others), this script draws many leaderboards of a
candidate size, ranks each with the leaderboard's own statistic
([ioda.report.leaderboard.rank][]: runs rescaled within each setting and policy seed,
settings weighed equally, a stratified-bootstrap 95% CI over policy seeds), and counts, for each pair of
known-quality detectors, how often the better one's CI lies wholly above the worse
one's: the pair's *power* at that size. Beside it, a diagnostic: how often a *paired*
CI of the pair's difference (policy seeds redrawn jointly for both, as both ran on the
same policies) excludes 0 ([paired_differences][]).

A leaderboard of ``E`` episodes per job and ``S`` policy seeds is drawn as a sweep of
that size would run, paired as a sweep is: ``S`` of the sweep's policy seeds, the same
for every detector and setting (without replacement up to the sweep's number, all of
them at that number, since a preset runs the shipped policies; with replacement beyond,
an extrapolation to policies not trained), then, in each setting and seed, ``E``
episodes drawn with replacement, the same episode numbers (the same layouts) for every
detector. Redrawn episodes add their spread to that of the sweep's own run means, so
CIs come out wider than a fresh sweep's, the more so the closer ``E`` is to the sweep's
episodes per job: run the sweep with several times the largest candidate ``E``.

For each size the report gives every pair's power and the smallest quality
difference resolved: the least ``d`` such that every pair ``d`` or more apart separates
in at least ``--power`` of the draws (0.8 by default); and, for ``--difference`` (10
points), the smallest size that resolves it.

    python benchmarks/power.py outputs/power_nav2d --episodes 5,10,20,40 --seeds 3,5,8 \\
        --draws 100 --out benchmarks/results

The input is collected results with one row per episode: job folders (a sweep's
directory) or CSVs that ``ioda-report`` writes. Writes ``power.csv`` (one row per size
and pair), ``power_sizes.csv`` (one row per size) and ``power.md``.
"""

from __future__ import annotations

import argparse
import re
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

Interval = tuple[float, float, float]
"""A detector's score on one leaderboard: ``(point, low, high)``."""
Ranker = Callable[[pd.DataFrame], dict[str, Interval]]
"""A leaderboard statistic: a runs table (one row per job) -> per detector ``(point, low, high)``."""

KNOWN = re.compile(r"^(known|regional)(\d+)$")
REPLICATE = "policy_seed"


def quality(detector: str) -> int | None:
    """The known quality of a detector named ``known<q>`` or ``regional<q>`` (percent), else None."""
    match = KNOWN.match(str(detector))
    return int(match.group(2)) if match else None


def families(detector: str) -> set[str]:
    """The known-quality families a detector belongs to: ``known<q>`` errs state by state,
    ``regional<q>`` in regions; ``known100`` errs nowhere, so it heads both."""
    match = KNOWN.match(str(detector))
    if not match:
        return set()
    return {"known", "regional"} if int(match.group(2)) == 100 else {match.group(1)}


def leaderboard_ranker(task: str = "nav2d", main: str = "score", reps: int = 1000,
                       seed: int = 0) -> Ranker:
    """The leaderboard's own ranking ([ioda.report.leaderboard.rank][]) as a [Ranker][]."""
    from ioda.report.leaderboard import rank

    def ranker(runs: pd.DataFrame) -> dict[str, Interval]:
        ranking = rank(runs, task, main, reps=reps, seed=seed)
        return {e.detector: tuple(map(float, e.score)) for e in ranking.entries}

    return ranker


@dataclass
class Grid:
    """A sweep's episode scores on a full grid: ``scores[detector, setting, seed, episode]``.

    Missing episodes are NaN; ``settings`` holds each setting's key values, in order.
    """

    scores: np.ndarray
    detectors: list[str]
    settings: list[tuple]
    keys: list[str]
    seeds: list[int]
    task: str

    @classmethod
    def from_frame(cls, frame: pd.DataFrame, main: str = "score",
                   keys: Sequence[str] | None = None) -> Grid:
        """The IODA rows of ``frame`` (one per episode) on a grid.

        ``keys``: the columns that make a setting; by default the leaderboard's (the
        task's ``settings``, and ``user`` where the sweep varies it).

        Raises:
            ValueError: when ``frame`` lacks a needed column, or holds no IODA episode, or
                several tasks.
        """
        if keys is None:
            from ioda.report.leaderboard.entries import setting_keys

            task = frame["task"].iloc[0] if "task" in frame and len(frame) else ""
            keys = setting_keys(frame, str(task))
        needed = {"task", "condition", "detector", REPLICATE, "episode", main, *keys}
        missing = sorted(needed - set(frame.columns))
        if missing:
            raise ValueError(f"the results lack the columns {missing}; power needs one row per "
                             f"episode with {sorted(needed)}")
        rows = frame[frame["condition"] == "ioda"]
        if "error" in rows:
            rows = rows[rows["error"].isna() | (rows["error"].astype(str) == "")]
        if rows.empty or rows["task"].nunique() != 1:
            raise ValueError(f"power needs the IODA episodes of one task; found tasks "
                             f"{sorted(rows['task'].unique().tolist())}")
        keys = list(keys)
        detectors = sorted(rows["detector"].astype(str).unique())
        settings = sorted(rows[keys].drop_duplicates().itertuples(index=False, name=None))
        seeds = sorted(int(s) for s in rows[REPLICATE].unique())
        episodes = int(rows["episode"].max()) + 1
        scores = np.full((len(detectors), len(settings), len(seeds), episodes), np.nan)
        d = pd.Index(detectors).get_indexer(rows["detector"].astype(str))
        s = pd.MultiIndex.from_tuples(settings).get_indexer(
            pd.MultiIndex.from_frame(rows[keys]))
        r = pd.Index(seeds).get_indexer(rows[REPLICATE].astype(int))
        scores[d, s, r, rows["episode"].to_numpy(int)] = rows[main].to_numpy(float)
        return cls(scores, detectors, settings, keys, seeds, str(rows["task"].iloc[0]))

    def draw(self, episodes: int, seeds: int, rng: np.random.Generator,
             main: str = "score") -> pd.DataFrame:
        """One leaderboard of ``episodes`` per job and ``seeds`` policy seeds, as a runs table.

        ``seeds`` of the sweep's policy seeds are drawn, the same for every detector and
        setting: without replacement when the sweep has that many (all of them when
        ``seeds`` is the sweep's number: the shipped policies are fixed), with
        replacement beyond (an extrapolation). Then ``episodes`` of each setting and
        seed, with replacement, the same episode numbers for every detector; each run is
        the mean of its drawn episodes, and each drawn seed a replicate of its own.
        """
        n_set = self.scores.shape[1]
        chosen = rng.choice(len(self.seeds), size=seeds, replace=seeds > len(self.seeds))
        rows = []
        for s in range(n_set):
            for k, seed in enumerate(chosen):
                cell = self.scores[:, s, seed]                    # (detectors, episodes)
                ran = np.flatnonzero(~np.isnan(cell).all(axis=0))  # episodes some detector ran
                if len(ran) == 0:
                    continue
                pick = ran[rng.integers(len(ran), size=episodes)]
                with warnings.catch_warnings():  # a detector that did not run here: NaN
                    warnings.simplefilter("ignore", RuntimeWarning)
                    means = np.nanmean(cell[:, pick], axis=1)
                for d, value in enumerate(means):
                    if np.isnan(value):
                        continue
                    rows.append({**dict(zip(self.keys, self.settings[s], strict=True)),
                                 "detector": self.detectors[d], REPLICATE: k, main: value,
                                 "job": f"{d}/{s}/{k}"})
        runs = pd.DataFrame(rows)
        return runs.assign(task=self.task, condition="ioda")


def paired_differences(runs: pd.DataFrame, pairs: Sequence[tuple[str, str, int]], keys: Sequence[str],
                       *, reps: int = 1000, seed: int = 0, main: str = "score",
                       confidence: float = 0.95) -> dict[tuple[str, str], Interval]:
    """Each pair's paired difference in the leaderboard's score, as the leaderboard's JSON
    gives it ([ioda.report.leaderboard.document.paired][]): the difference of the two
    scores on the policies both ran on, with a CI that redraws the policy seeds of each
    setting jointly for both (they ran on the same policies, histories and layouts); the
    leaderboard's own CIs redraw each detector's runs on its own.
    """
    from ioda.report.leaderboard import rank
    from ioda.report.leaderboard.document import paired

    del keys  # the leaderboard's own settings are used
    ranking = rank(runs, str(runs["task"].iloc[0]), main, reps=reps, seed=seed)
    found = {(p["better"], p["worse"]): (p["point"], p["low"], p["high"])
             for p in paired(ranking, confidence) or []}
    out = {}
    for better, worse, _ in pairs:
        if (better, worse) in found:
            out[(better, worse)] = found[(better, worse)]
        elif (worse, better) in found:  # ranked the other way round on this draw
            point, low, high = found[(worse, better)]
            out[(better, worse)] = (-point, -high, -low)
    return out


def pairs_of(detectors: Sequence[str]) -> list[tuple[str, str, int]]:
    """Every pair of known-quality detectors of one family, better first, with their
    difference in points."""
    known = sorted(((quality(d), d) for d in detectors if quality(d) is not None), reverse=True)
    return [(a, b, qa - qb) for i, (qa, a) in enumerate(known) for qb, b in known[i + 1:]
            if qa != qb and families(a) & families(b)]


def power(grid: Grid, sizes: Sequence[tuple[int, int]], ranker: Ranker, *, draws: int = 100,
          seed: int = 0, main: str = "score", paired_reps: int | None = None) -> pd.DataFrame:
    """Per size and pair: the share of drawn leaderboards that separate the pair.

    Returns one row per ``(episodes, seeds, better, worse)`` with ``difference``
    (points), ``separated`` (the better one's CI wholly above the worse one's),
    ``reversed`` (wholly below: a separation in the wrong order) and ``ci_width`` (the
    mean width of the two CIs); with ``paired_reps``, also ``paired_separated`` and
    ``paired_reversed``: the paired CI of [paired_differences][] excludes 0, on the
    right or the wrong side.
    """
    pairs = pairs_of(grid.detectors)
    if not pairs:
        raise ValueError(f"no two known-quality detectors (known<q>) among {grid.detectors}")
    rows = []
    for episodes, seeds in sizes:
        rng = np.random.default_rng([seed, episodes, seeds])
        counts = {p: np.zeros(5) for p in pairs}
        for i in range(draws):
            runs = grid.draw(episodes, seeds, rng, main)
            scores = ranker(runs)
            paired = (paired_differences(runs, pairs, grid.keys, reps=paired_reps, seed=i,
                                         main=main) if paired_reps else {})
            for better, worse, diff in pairs:
                a, b = scores[better], scores[worse]
                d = paired.get((better, worse), (np.nan,) * 3)
                counts[(better, worse, diff)] += (a[1] > b[2], a[2] < b[1],
                                                  (a[2] - a[1] + b[2] - b[1]) / 2,
                                                  d[1] > 0, d[2] < 0)
        for (better, worse, diff), (sep, rev, width, psep, prev) in counts.items():
            row = {"episodes": episodes, "seeds": seeds, "better": better, "worse": worse,
                   "difference": diff, "separated": sep / draws, "reversed": rev / draws,
                   "ci_width": width / draws, "draws": draws}
            if paired_reps:
                row.update(paired_separated=psep / draws, paired_reversed=prev / draws)
            rows.append(row)
    return pd.DataFrame(rows)


CRITERIA = {"separated": "the leaderboard's CIs do not overlap",
            "paired_separated": "the paired CI of the difference excludes 0"}
"""The separation criteria a power table may hold, by column."""


def smallest_resolved(table: pd.DataFrame, threshold: float = 0.8,
                      difference: int = 10) -> pd.DataFrame:
    """Per family, size and criterion: the least difference ``d`` every pair ``>= d`` apart
    resolves (a family: the pairs of ``known<q>``, or of ``regional<q>``; see [families][]).

    A pair is resolved when its power is at least ``threshold``. For each criterion of
    [CRITERIA][] in ``table``: ``<criterion>_smallest`` (NaN where even the largest
    difference is not resolved) and ``<criterion>_least_power``, the lowest power of the
    pairs ``difference`` apart.
    """
    table = table.assign(family=[pair_family(a, b) for a, b in zip(table["better"],
                                                                     table["worse"], strict=True)])
    rows = []
    for (family, episodes, seeds), group in table.groupby(["family", "episodes", "seeds"],
                                                          sort=True):
        row = {"family": family, "episodes": episodes, "seeds": seeds,
               "episodes_per_detector": episodes * seeds}
        for column in (c for c in CRITERIA if c in group):
            worst = group.groupby("difference")[column].min().sort_index()
            resolved = np.nan
            for diff in worst.index[::-1]:  # from the largest difference down
                if worst[diff] < threshold:
                    break
                resolved = diff
            row[f"{column}_smallest"] = resolved
            row[f"{column}_least_power"] = float(worst.get(difference, np.nan))
        rows.append(row)
    return pd.DataFrame(rows)


def pair_family(better: str, worse: str) -> str:
    """The family two known-quality detectors share (``known`` or ``regional``)."""
    shared = sorted(families(better) & families(worse))
    return shared[0] if len(shared) == 1 else "known"


def smallest_size(sizes: pd.DataFrame, difference: int = 10,
                  criterion: str = "separated") -> pd.Series | None:
    """The size with the fewest episodes per detector and setting that resolves ``difference``
    (in the rows of ``sizes`` given: one family's)."""
    ok = sizes[sizes[f"{criterion}_smallest"] <= difference]
    if ok.empty:
        return None
    return ok.sort_values(["episodes_per_detector", "seeds"]).iloc[0]


def _points(value: float) -> str:
    return "none" if np.isnan(value) else f"{value:g}"


def markdown(table: pd.DataFrame, sizes: pd.DataFrame, grid: Grid, threshold: float,
             difference: int, source: str) -> str:
    """The report: the sweep used, the smallest difference per size, and each pair's power."""
    criteria = [c for c in CRITERIA if c in table]
    lines = [
        f"# Resolving power of the {grid.task} leaderboard",
        "",
        f"From {source}: {len(grid.detectors)} detectors, {len(grid.settings)} settings, "
        f"{len(grid.seeds)} policy seeds, up to {grid.scores.shape[-1]} episodes per job; "
        f"{int(table['draws'].iloc[0])} drawn leaderboards per size. A pair is resolved at a "
        f"size when it is separated in at least {threshold:.0%} of the draws: "
        + "; ".join(f"`{c}`: {CRITERIA[c]}" for c in criteria) + ".",
        "",
        "Families: `known` (known<q>: each state wrong on its own draw) and `regional` "
        "(regional<q>: whole cells of states wrong together); `known100` heads both.",
        "",
        "| family | episodes per job | policy seeds | "
        + " | ".join(f"smallest difference resolved, {c} (least power at {difference})"
                     for c in criteria) + " |",
        "| --- | --- | --- | " + " | ".join("---" for _ in criteria) + " |",
    ]
    for _, row in sizes.iterrows():
        cells = [f"{_points(row[f'{c}_smallest'])} ({row[f'{c}_least_power']:.2f})"
                 for c in criteria]
        lines.append(f"| {row['family']} | {int(row['episodes'])} | {int(row['seeds'])} | "
                     f"{' | '.join(cells)} |")
    lines.append("")
    for family, rows in sizes.groupby("family", sort=True):
        for c in criteria:
            need = smallest_size(rows, difference, c)
            lines.append(f"Smallest size resolving {difference} points, {family} ({c}): "
                         + (f"{int(need['episodes'])} episodes per job x {int(need['seeds'])} "
                            "policy seeds." if need is not None else "none of the sizes tried.")
                         + "  ")
    lines.append("")
    shown = ["separated", "reversed", "paired_separated", "paired_reversed"]
    shown = [c for c in shown if c in table]
    lines += ["| episodes | seeds | better | worse | difference | " + " | ".join(shown)
              + " | mean CI width |", "| --- " * (6 + len(shown)) + "|"]
    for _, row in table.iterrows():
        cells = " | ".join(f"{row[c]:.2f}" for c in shown)
        lines.append(f"| {row['episodes']} | {row['seeds']} | {row['better']} | {row['worse']} | "
                     f"{row['difference']} | {cells} | {row['ci_width']:.3f} |")
    return "\n".join(lines) + "\n"


def _ints(text: str) -> list[int]:
    values = [int(v) for v in text.split(",") if v.strip()]
    if not values or min(values) < 1:
        raise argparse.ArgumentTypeError(f"expected positive integers separated by commas, "
                                         f"got {text!r}")
    return values


def read_results(paths: Sequence[str | Path]) -> pd.DataFrame:
    """Episode rows from CSV files and sweep folders (read with [ioda.core.results.collect][])."""
    frames = []
    for path in map(Path, paths):
        if path.is_dir():
            from ioda.core.results import collect

            frames.append(collect(path))
        else:
            frames.append(pd.read_csv(path))
    return pd.concat(frames, ignore_index=True)


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", nargs="+", help="sweep folders or collected results.csv files")
    parser.add_argument("--episodes", type=_ints, default=[5, 10, 20],
                        help="candidate episodes per job, e.g. 5,10,20")
    parser.add_argument("--seeds", type=_ints, default=[3, 5],
                        help="candidate policy seeds per setting, e.g. 3,5")
    parser.add_argument("--draws", type=int, default=100, help="drawn leaderboards per size")
    parser.add_argument("--reps", type=int, default=1000,
                        help="bootstrap samples of each leaderboard's CIs")
    parser.add_argument("--paired-reps", type=int, default=1000,
                        help="bootstrap samples of the paired diagnostic (0: leave it out)")
    parser.add_argument("--power", type=float, default=0.8, dest="threshold",
                        help="the share of draws that must separate a pair")
    parser.add_argument("--difference", type=int, default=10,
                        help="the difference (points) whose needed size is reported")
    parser.add_argument("--main", default="score", help="the result column ranked")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default=None, help="folder for power.csv, power_sizes.csv, power.md")
    parser.add_argument("--table", default=None,
                        help="a power.csv written before: summarise its draws again (e.g. with "
                             "another --power) instead of drawing")
    args = parser.parse_args(argv)
    frame = read_results(args.results)
    grid = Grid.from_frame(frame, args.main)
    if args.table is not None:  # summarise draws made before
        table = pd.read_csv(args.table)
    else:
        ranker = leaderboard_ranker(grid.task, args.main, reps=args.reps, seed=args.seed)
        sizes = [(e, s) for e in args.episodes for s in args.seeds]
        table = power(grid, sizes, ranker, draws=args.draws, seed=args.seed, main=args.main,
                      paired_reps=args.paired_reps or None)
    summary = smallest_resolved(table, args.threshold, args.difference)
    text = markdown(table, summary, grid, args.threshold, args.difference,
                    ", ".join(map(str, args.results)))
    print(text)
    if args.out:
        from ioda.core.files import atomic_write

        out = Path(args.out)
        for name, data in (("power.csv", table.to_csv(index=False)),
                           ("power_sizes.csv", summary.to_csv(index=False)), ("power.md", text)):
            atomic_write(out / name, lambda f, data=data: f.write(data.encode()))


if __name__ == "__main__":
    main()
