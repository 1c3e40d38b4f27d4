"""Draw docs/img/overview.png: one control step of partitioned control with IODA.

    python docs/scripts/make_overview_figure.py
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import FancyArrowPatch, FancyBboxPatch  # noqa: E402

OUT = Path(__file__).resolve().parents[1] / "img" / "overview.png"

# name: (x, y, label, colour), in plot units.
BOXES = {
    "env": (0.9, 1.6, "environment\nreal state s", "#e8e8e8"),
    "detector": (3.4, 3.0, "detector\nis s OOD\nfor history D?", "#cfe2f3"),
    "search": (5.9, 1.6, "search + metric\ns' = argmin d(s, x)\nover x in D", "#cfe2f3"),
    "policy": (8.4, 3.0, "policy π\na = π(s or s')", "#d9ead3"),
    "compose": (8.4, 0.35, "partition\nu ∘ a", "#fce5cd"),
    "user": (10.9, 0.35, "user\nu on user axes", "#fce5cd"),
}
W, H = 2.1, 0.95


def box(ax, x, y, label, colour):
    ax.add_patch(FancyBboxPatch((x - W / 2, y - H / 2), W, H, boxstyle="round,pad=0.05",
                                fc=colour, ec="#444", lw=1.0))
    ax.text(x, y, label, ha="center", va="center", fontsize=8.5)


def arrow(ax, a, b, label="", style="-|>", rad=0.0, offset=(0.0, 0.12)):
    patch = FancyArrowPatch(a, b, arrowstyle=style, mutation_scale=11, lw=1.1, color="#333",
                            connectionstyle=f"arc3,rad={rad}", shrinkA=2, shrinkB=2)
    ax.add_patch(patch)
    if label:
        ax.text((a[0] + b[0]) / 2 + offset[0], (a[1] + b[1]) / 2 + offset[1], label,
                ha="center", va="bottom", fontsize=8, color="#333", style="italic")


def main() -> None:
    fig, ax = plt.subplots(figsize=(9.0, 3.3), dpi=100)
    ax.set_xlim(-0.2, 12.0)
    ax.set_ylim(-0.45, 3.85)
    ax.axis("off")
    ax.add_patch(FancyBboxPatch((2.15, 0.98), 5.0, 2.55, boxstyle="round,pad=0.05", fc="#f7fbff",
                                ec="#3d85c6", lw=1.0, ls="--"))
    ax.text(4.65, 3.68, "IODA.imagine", ha="center", fontsize=9, weight="bold", color="#3d85c6")
    for x, y, label, colour in BOXES.values():
        box(ax, x, y, label, colour)
    x = {k: v[0] for k, v in BOXES.items()}
    y = {k: v[1] for k, v in BOXES.items()}
    hw, hh = W / 2, H / 2
    arrow(ax, (x["env"] + 0.3, y["env"] + hh), (x["detector"] - hw, y["detector"]), "s",
          offset=(-0.25, 0.0))
    arrow(ax, (x["detector"] + hw, y["detector"]), (x["policy"] - hw, y["policy"]),
          "no: the real s")
    arrow(ax, (x["detector"] + 0.4, y["detector"] - hh), (x["search"] - hw, y["search"]),
          "yes", rad=0.25, offset=(-0.4, -0.2))
    arrow(ax, (x["search"] + hw, y["search"]), (x["policy"] - 0.4, y["policy"] - hh),
          "imagined s'", rad=0.25, offset=(0.55, -0.45))
    arrow(ax, (x["policy"], y["policy"] - hh), (x["compose"], y["compose"] + hh), "a",
          offset=(0.22, -0.3))
    arrow(ax, (x["user"] - hw, y["user"]), (x["compose"] + hw, y["compose"]), "u")
    # The loop closes through the environment: s <- T(s, u o a).
    ax.plot([x["compose"] - hw, x["env"]], [y["compose"], y["compose"]], color="#333", lw=1.1)
    arrow(ax, (x["env"], y["compose"]), (x["env"], y["env"] - hh))
    ax.text(4.6, y["compose"] - 0.12, "s ← T(s, u ∘ a)", ha="center", va="top", fontsize=8,
            style="italic", color="#333")
    ax.text(11.9, 3.6, "Controller.act:\none control step", ha="right", va="top", fontsize=8,
            color="#555")
    OUT.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(OUT, bbox_inches="tight", facecolor="white")
    print(f"wrote {OUT} ({OUT.stat().st_size // 1024} KiB)")


if __name__ == "__main__":
    main()
