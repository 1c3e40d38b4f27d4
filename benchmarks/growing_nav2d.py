"""nav2d ``sparse``: does a D that grows by the user's own episodes help IODA? CIs across policy seeds.

On nav2d's ``sparse`` level D is the 10 rollouts the user watched. For each policy seed
(``task.policy_seed``, 0-4), with IODA (kNN + L1 + k-d tree; Deep SVDD refits on every
extend and costs ~20 s a fit on this machine, too much for 200 refits):

* **live**: a ``grow=true`` job (episode ``i`` runs on D plus the user's episodes
  ``0..i-1``, [growing_rows][ioda.bench.growing.growing_rows]) against the same trials
  with the fixed D and under ``rl``, scored in windows of episodes;
* **checkpoints**: D plus the first ``n`` of the user's episodes of that job (``n`` in
  ``--checkpoints``), each fitted from scratch and scored on the same held-out trials
  (``--eval`` of them, trial ids from 1000), beside ``rl`` on those trials.

Each number is the mean of the five per-seed means with a Student-t 95% CI across seeds
([ioda.stats.mean_ci][]); differences are paired per seed (same trials).

    python benchmarks/growing_nav2d.py --out benchmarks/results/growing_nav2d.json \\
        --plot docs/img/growing_nav2d.png
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np
from tqdm.auto import tqdm

from ioda.bench.compose import compose
from ioda.bench.growing import growing_rows
from ioda.bench.run import Run
from ioda.core.files import atomic_write, save_figure
from ioda.stats import mean_ci

COLUMNS = ("score", "success", "ood_fraction")
EVAL_FROM = 1000  # held-out trial ids: apart from the live job's 0..N-1


def overrides(args, seed: int, *more: str) -> list[str]:
    return ["task=nav2d", "task.level=sparse", f"task.variant={args.variant}",
            f"task.policy_seed={seed}", f"detector={args.detector}", "metric=l1", "search=kdtree",
            f"cache_dir={args.cache}", "progress=false", *more]


def episodes(run: Run, condition: str, trials, history=None, desc: str = "") -> list[dict[str, Any]]:
    """Rows of ``trials`` under ``condition`` (IODA fitted on ``history``, default D)."""
    step = run.step(history) if condition == "ioda" else None
    env = run.env(run.setup.controller(condition, ioda=step))
    rows = []
    for i in tqdm(list(trials), desc=desc, leave=False):
        trial = run.trial(i)
        rows.append(run.row(trial, run.episode(trial, env), episode=i, step=step))
    return rows


def means(rows: list[dict[str, Any]]) -> dict[str, float]:
    return {c: float(np.mean([r[c] for r in rows])) for c in COLUMNS}


def one_seed(args, seed: int) -> dict[str, Any]:
    """Every number of one policy seed."""
    n_live = max(args.checkpoints) + 1
    t0 = time.perf_counter()
    grow_run = Run(compose("config", overrides(args, seed, "grow=true", f"episodes={n_live}")))
    grown, step = growing_rows(grow_run)
    grow_s = time.perf_counter() - t0
    run = Run(compose("config", overrides(args, seed)))
    fixed = episodes(run, "ioda", range(n_live), desc=f"seed {seed} fixed D")
    rl = episodes(run, "rl", range(n_live), desc=f"seed {seed} rl")
    out: dict[str, Any] = {"policy_seed": seed, "grow_job_seconds": grow_s,
                           "live": {"episode": list(range(n_live)),
                                    "history_size": [r["history_size"] for r in grown],
                                    **{f"{arm}_{c}": [float(r[c]) for r in rows]
                                       for arm, rows in (("grow", grown), ("fixed", fixed), ("rl", rl))
                                       for c in COLUMNS}}}
    held_out = range(EVAL_FROM, EVAL_FROM + args.eval)
    base = run.setup.history.n_episodes
    out["checkpoints"] = []
    for n in args.checkpoints:
        history = step.history.first_episodes(base + n) if n else None
        rows = episodes(run, "ioda", held_out, history, desc=f"seed {seed} D+{n}")
        out["checkpoints"].append({"n": n, "history_size": len(history or run.setup.history),
                                   **means(rows)})
    out["checkpoints_rl"] = means(episodes(run, "rl", held_out, desc=f"seed {seed} rl held-out"))
    return out


def summarise(seeds: list[dict[str, Any]], windows: list[tuple[int, int]],
              checkpoints: list[int]) -> dict[str, Any]:
    """Across seeds: each window's and checkpoint's mean and CI half width, and paired differences."""
    def ci(values) -> dict[str, float]:
        mean, half = mean_ci(values)
        return {"mean": mean, "ci": half}

    live = []
    for lo, hi in windows:
        row: dict[str, Any] = {"episodes": [lo, hi], "history_size": ci(
            [np.mean(s["live"]["history_size"][lo:hi]) for s in seeds])}
        for c in COLUMNS:
            per = {arm: np.array([np.mean(s["live"][f"{arm}_{c}"][lo:hi]) for s in seeds])
                   for arm in ("grow", "fixed", "rl")}
            row[c] = {arm: ci(v) for arm, v in per.items()}
            row[c]["grow_minus_fixed"] = ci(per["grow"] - per["fixed"])
        live.append(row)
    ckpt = []
    for k, n in enumerate(checkpoints):
        row = {"n": n, "history_size": ci([s["checkpoints"][k]["history_size"] for s in seeds])}
        for c in COLUMNS:
            values = np.array([s["checkpoints"][k][c] for s in seeds])
            fixed = np.array([s["checkpoints"][0][c] for s in seeds])
            row[c] = {**ci(values), "minus_fixed": ci(values - fixed)}
        ckpt.append(row)
    rl = {c: ci([s["checkpoints_rl"][c] for s in seeds]) for c in COLUMNS}
    return {"live": live, "checkpoints": ckpt, "checkpoints_rl": rl}


def plot(summary: dict[str, Any], path: Path, n_seeds: int) -> None:
    """The checkpoint curve (left) and the live windows (right), each with its CIs."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 3.8))
    ck = summary["checkpoints"]
    n = [r["n"] for r in ck]
    mean = np.array([r["score"]["mean"] for r in ck])
    half = np.array([r["score"]["ci"] for r in ck])
    left.errorbar(n, mean, yerr=half, marker="o", capsize=3, label="IODA, D + n of the user's episodes")
    rl = summary["checkpoints_rl"]["score"]
    left.axhspan(rl["mean"] - rl["ci"], rl["mean"] + rl["ci"], color="grey", alpha=0.25)
    left.axhline(rl["mean"], color="grey", label="rl (unaltered policy)")
    left.axhline(mean[0], color="C1", ls="--", label="IODA, fixed D (n = 0)")
    left.set(xlabel="user's own episodes added to D (n)", ylabel="score (held-out trials)",
             title=f"checkpoints: 95% CI across {n_seeds} policy seeds", ylim=(0, 1.05))
    left.legend(fontsize=8, loc="lower right")
    live = summary["live"]
    labels = [f"{r['episodes'][0]}-{r['episodes'][1] - 1}" for r in live]
    x = np.arange(len(live))
    for k, (arm, name) in enumerate((("grow", "IODA, growing D"), ("fixed", "IODA, fixed D"),
                                     ("rl", "rl"))):
        right.errorbar(x + (k - 1) * 0.12, [r["score"][arm]["mean"] for r in live],
                       yerr=[r["score"][arm]["ci"] for r in live], marker="o", ls="none", capsize=3,
                       label=name)
    right.set_xticks(x, labels)
    right.set_xlim(-0.5, len(live) - 0.5)
    right.set(xlabel="episodes of the live job", ylabel="score", ylim=(0, 1.05),
              title="live (grow=true): the same trials")
    right.legend(fontsize=8, loc="lower right")
    fig.suptitle("nav2d sparse: a D that grows by the user's own episodes (kNN + L1)")
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    parser.add_argument("--checkpoints", type=int, nargs="+", default=[0, 5, 10, 20, 40],
                        help="user's episodes added to D (the first must be 0: the fixed D)")
    parser.add_argument("--eval", type=int, default=20, help="held-out trials per checkpoint")
    parser.add_argument("--variant", default="leave_penalty")
    parser.add_argument("--detector", default="knn")
    parser.add_argument("--cache", default=".ioda_cache")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/growing_nav2d.json"))
    parser.add_argument("--plot", type=Path, default=None)
    parser.add_argument("--replot", action="store_true", help="only redraw --plot from --out")
    args = parser.parse_args(argv)
    if args.replot:
        document = json.loads(args.out.read_text())
        plot(document["summary"], args.plot, len(document["policy_seeds"]))
        return 0
    if args.checkpoints[0] != 0 or sorted(args.checkpoints) != args.checkpoints:
        parser.error("--checkpoints must rise from 0 (the fixed D)")
    edges = [0, *args.checkpoints[1:]]
    edges = edges if edges[-1] == max(args.checkpoints) else [*edges, max(args.checkpoints)]
    windows = [(lo, hi) for lo, hi in zip(edges[:-1], edges[1:], strict=True)]
    t0 = time.perf_counter()
    seeds = [one_seed(args, s) for s in tqdm(args.seeds, desc="policy seeds")]
    summary = summarise(seeds, windows, args.checkpoints)
    document = {"what": __doc__.splitlines()[0], "detector": args.detector, "metric": "l1",
                "search": "kdtree", "level": "sparse", "variant": args.variant,
                "policy_seeds": args.seeds, "checkpoints": args.checkpoints, "eval_trials": args.eval,
                "eval_trial_ids": [EVAL_FROM, EVAL_FROM + args.eval - 1],
                "wall_seconds": time.perf_counter() - t0, "summary": summary, "seeds": seeds}
    text = json.dumps(document, indent=1, default=float)
    atomic_write(args.out, lambda f: f.write(text.encode()))
    if args.plot:
        plot(summary, args.plot, len(args.seeds))
    for r in summary["checkpoints"]:
        s = r["score"]
        print(f"D + {r['n']:>2} episodes (|D| {r['history_size']['mean']:.0f}): score "
              f"{s['mean']:.3f} ± {s['ci']:.3f}, minus fixed {s['minus_fixed']['mean']:+.3f} ± "
              f"{s['minus_fixed']['ci']:.3f}")
    rl = summary["checkpoints_rl"]["score"]
    print(f"rl on the held-out trials: {rl['mean']:.3f} ± {rl['ci']:.3f}")
    for r in summary["live"]:
        s = r["score"]
        print(f"live episodes {r['episodes']}: grow {s['grow']['mean']:.3f} ± {s['grow']['ci']:.3f}, "
              f"fixed {s['fixed']['mean']:.3f} ± {s['fixed']['ci']:.3f}, rl {s['rl']['mean']:.3f}; "
              f"grow - fixed {s['grow_minus_fixed']['mean']:+.3f} ± {s['grow_minus_fixed']['ci']:.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
