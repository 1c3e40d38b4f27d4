"""The runtime monitors on a small nav2d sweep: closed-loop score, detection, lead time.

For each variant and shipped policy seed at one level, every monitor runs the same
episodes (the same layouts) twice: under ``ioda`` (it flags, IODA projects: the task's
score) and under ``rl`` with the step only watching ([Controller][ioda.Controller]'s
``monitor``: the unaltered policy's episodes, on which detection against the oracle
labels and the lead time to each failure are measured). CIs are Student-t over the
(variant, policy seed) runs; ``d_score`` is the paired difference to ``never`` (IODA
with no state flagged: the unaltered policy) on the same runs.

    python benchmarks/monitors_nav2d.py --episodes 10 --seeds 0,1,2,3,4 --out benchmarks/results

Writes ``monitors_nav2d_rows.csv`` (one row per episode), ``monitors_nav2d.csv`` and
``monitors_nav2d.md`` (one row per monitor).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import pandas as pd

from ioda.bench.compose import compose
from ioda.bench.run import Run
from ioda.core.build import build
from ioda.core.cache import ArtefactCache
from ioda.core.controller import Controller
from ioda.core.detection import run_detection
from ioda.core.files import atomic_write
from ioda.core.lead_time import run_lead_time
from ioda.stats.format import format_mean_ci
from ioda.stats.intervals import mean_ci


def monitors(policy_file: Path) -> dict[str, dict]:
    """name -> build arguments: the existing detectors, then the new monitors."""
    return {
        "never": {"detector": "never"},
        "deep_svdd": {"detector": "deep_svdd", "detector_params": {"progress": False}},
        "knn": {"detector": "knn"},
        "knn conformal a=0.05": {"detector": "knn", "calibration": {"method": "conformal",
                                                                     "alpha": 0.05}},
        "window knn w5 max": {"detector": "window", "detector_params": {"inner": "knn", "w": 5}},
        "window knn w5 cusum": {"detector": "window", "detector_params": {
            "inner": "knn", "w": 5, "aggregate": "cusum"}},
        "action_spread": {"detector": "action_spread", "detector_params": {"axes": [1]}},
        "value_gate(knn)": {"detector": "value_gate", "detector_params": {
            "inner": "knn", "critic": str(policy_file)}},
    }


def episodes_of(run: Run, step, condition: str, episodes: int) -> list[dict]:
    setup = run.setup
    if condition == "ioda":
        controller = setup.controller("ioda", ioda=step)
    else:
        controller = Controller(setup.policy, setup.partition, "rl", monitor=step)
    env = run.env(controller)
    rows = []
    for i in range(episodes):
        trial = run.trial(i)
        record = run.episode(trial, env)
        row = run.row(trial, record, episode=i, step=step)
        row["states"] = record.observations[:-1].astype(np.float64)
        rows.append(row)
    return rows


def sweep(variants, seeds, level: str, episodes: int, only=None) -> tuple[pd.DataFrame, pd.DataFrame]:
    from ioda.tasks.nav2d import policy_path

    cache = ArtefactCache(".ioda_cache")
    jobs, per_episode = [], []
    for variant in variants:
        for seed in seeds:
            run = Run(compose("config", ["task=nav2d", f"task.variant={variant}",
                                         f"task.level={level}", f"task.policy_seed={seed}",
                                         "metric=l1", "search=kdtree"]))
            for name, spec in monitors(policy_path(variant, seed)).items():
                if only and name not in only:
                    continue
                t0 = time.perf_counter()
                spec = dict(spec)
                step = build(run.setup.history, spec.pop("detector"), "l1", "kdtree",
                             policy=run.setup.policy, cache=cache, **spec)
                job = {"variant": variant, "policy_seed": seed, "monitor": name}
                for condition in ("ioda", "rl"):
                    rows = episodes_of(run, step, condition, episodes)
                    scalars = [{k: v for k, v in r.items() if np.ndim(v) == 0} for r in rows]
                    per_episode += [{**job, "condition": condition, **s} for s in scalars]
                    if condition == "ioda":
                        job.update(score=float(np.mean([r["score"] for r in rows])),
                                   success=float(np.mean([r["success"] for r in rows])),
                                   flagged_ioda=float(np.mean([r["ood_fraction"] for r in rows])),
                                   intervention_cost=float(np.nanmean([r["intervention_cost"]
                                                                        for r in rows])))
                    else:
                        detection = run_detection(rows)
                        job.update({k: detection.get(k, np.nan) for k in (
                            "flagged_fraction", "auroc_wrong", "tpr_wrong", "fpr_wrong",
                            "auroc_outside")})
                        job.update(run_lead_time(rows))
                        if name.startswith("value_gate"):
                            job.update(gate_share(step, rows))
                jobs.append(job)
                print(f"{variant} seed {seed} {name}: score {job['score']:.3f}, lead "
                      f"{job.get('lead_time_steps', np.nan):.1f} ({time.perf_counter() - t0:.0f} s)",
                      flush=True)
    return pd.DataFrame(jobs), pd.DataFrame(per_episode)


def gate_share(step, rows) -> dict[str, float]:
    """Of the steps the gate's inner detector flags (where the critic is consulted), the
    share outside the workspace (where neither actor nor critic was trained) and the share
    the critic declined."""
    det = step.detector
    inner_flags, declined, outside = 0, 0, 0
    for row in rows:
        states = row["states"]
        if not len(states):
            continue
        flagged = det.inner_.predict(states)
        inner_flags += int(flagged.sum())
        declined += int((flagged & ~det.predict(states)).sum())
        outside += int((flagged & np.asarray(row["oracle_outside"])).sum())
    if not inner_flags:
        return {"gate_consulted_outside": np.nan, "gate_declined": np.nan}
    return {"gate_consulted_outside": outside / inner_flags, "gate_declined": declined / inner_flags}


def summary(jobs: pd.DataFrame) -> pd.DataFrame:
    base = jobs[jobs.monitor == "never"].set_index(["variant", "policy_seed"])["score"]
    out = []
    columns = ["score", "success", "flagged_ioda", "intervention_cost", "flagged_fraction",
               "auroc_wrong", "fpr_wrong", "lead_time_steps", "lead_time_detected",
               "gate_consulted_outside", "gate_declined"]
    for name, group in jobs.groupby("monitor", sort=False):
        row = {"monitor": name, "runs": len(group)}
        for col in columns:
            if col in group:
                row[col] = mean_ci(group[col])
        paired = group.set_index(["variant", "policy_seed"])["score"] - base
        row["d_score"] = mean_ci(paired.dropna())
        out.append(row)
    return pd.DataFrame(out)


def table(frame: pd.DataFrame) -> str:
    cols = [c for c in frame.columns if c not in ("monitor", "runs")]
    lines = ["| monitor | " + " | ".join(cols) + " |", "| --- |" + " --- |" * len(cols)]
    for _, row in frame.iterrows():
        cells = []
        for c in cols:
            value = row[c]
            cells.append(format_mean_ci(*value, ".3f", ".3f") if isinstance(value, tuple) else "")
        lines.append(f"| {row['monitor']} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--variants", default="leave_penalty,return")
    parser.add_argument("--seeds", default="0,1,2,3,4")
    parser.add_argument("--level", default="far")
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--only", default="", help="comma-separated monitor names (default: all)")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results"))
    args = parser.parse_args(argv)
    jobs, rows = sweep(args.variants.split(","), [int(s) for s in args.seeds.split(",")],
                       args.level, args.episodes, [s for s in args.only.split(",") if s])
    frame = summary(jobs)
    args.out.mkdir(parents=True, exist_ok=True)
    atomic_write(args.out / "monitors_nav2d_rows.csv", lambda f: rows.to_csv(f, index=False))
    atomic_write(args.out / "monitors_nav2d.csv", lambda f: jobs.to_csv(f, index=False))
    text = table(frame)
    atomic_write(args.out / "monitors_nav2d.md", lambda f: f.write(text.encode()))
    print(text)


if __name__ == "__main__":
    main()
