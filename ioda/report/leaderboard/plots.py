"""The leaderboard's pictures: performance profiles and the probabilities of improvement."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from ioda.core.files import save_figure
from ioda.report.leaderboard.entries import Entry
from ioda.stats import performance_profile
from ioda.stats.aggregate import stratified_redraws

TAUS = np.linspace(0.0, 1.0, 101)


def plot_profile(entries: list[Entry], path: str | Path, main: str, reps: int = 200,
                 seed: int = 0) -> Path:
    """Performance profiles: the share of runs better than each tau, with 95% bands.

    Better is above tau, or below it where the metric is better when lower; the taus
    span [0, 1] for a score in it, else the range of the runs' values.
    """
    fig = Figure(figsize=(6.0, 3.8))
    ax = fig.subplots()
    rng = np.random.default_rng(seed)
    values = np.concatenate([s for e in entries for s in e.strata.values()])
    taus = TAUS if values.min() >= 0 and values.max() <= 1 else np.linspace(values.min(),
                                                                             values.max(), 101)
    lower = bool(entries and entries[0].lower)
    sign = -1.0 if lower else 1.0  # share below tau = share of -value above -tau
    for e in entries:
        strata = [sign * s for s in e.strata.values()]
        profile = performance_profile(strata, sign * taus)
        boots = np.array([performance_profile(sample, sign * taus)
                          for sample in stratified_redraws(strata, reps, rng)])
        low, high = np.percentile(boots, [2.5, 97.5], axis=0)
        (line,) = ax.plot(taus, profile, lw=1.5, label=e.detector)
        ax.fill_between(taus, low, high, color=line.get_color(), alpha=0.15, lw=0)
    ax.set_xlabel(f"{main} threshold tau")
    ax.set_ylabel(f"share of runs with {main} {'<' if lower else '>'} tau")
    ax.set_title("performance profiles (runs: settings x policy seeds)", fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return save_figure(fig, path)


def plot_improvement(document: dict, path: str | Path) -> Path:
    """P(X better than Y) with its 95% CI for every pair, X ranked above Y, one row each."""
    pairs = [p for p in document["improvement"] if p["point"] is not None]
    fig = Figure(figsize=(6.0, 1.0 + 0.24 * max(len(pairs), 1)))
    ax = fig.subplots()
    y = np.arange(len(pairs))
    point = np.array([p["point"] for p in pairs], dtype=float)
    low = np.array([p["point"] - (p["low"] if p["low"] is not None else p["point"])
                    for p in pairs], dtype=float)
    high = np.array([(p["high"] if p["high"] is not None else p["point"]) - p["point"]
                     for p in pairs], dtype=float)
    apart = np.array([p["low"] is not None and (p["low"] > 0.5 or p["high"] < 0.5)
                      for p in pairs], dtype=bool)
    colours = np.where(apart, "#4c72b0", "#999999")
    for k in range(len(pairs)):
        ax.errorbar(point[k], y[k], xerr=[[low[k]], [high[k]]], fmt="o", ms=4, capsize=2,
                    color=colours[k])
    ax.axvline(0.5, color="k", lw=0.8, ls="--")
    ax.set_yticks(y, [f"{p['x']} vs {p['y']}" for p in pairs], fontsize=7)
    ax.invert_yaxis()
    ax.set_xlim(0, 1)
    ax.set_xlabel(f"P(X better than Y) on {document['metric']} (95% CI)")
    ax.set_title("probability of improvement (blue: CI excludes 0.5)", fontsize=9)
    ax.grid(alpha=0.3, axis="x")
    fig.tight_layout()
    return save_figure(fig, path)
