#!/usr/bin/env python3
"""Draws the time-vs-error plane of every Pareto case of a `kiln bench` result (docs/benchmarks.md).

    python3 bench/pareto.py bench-out/bench.json [OUT_DIR]

One PNG per case (rows with the same "plane"), OUT_DIR/pareto_<case>.png: each configuration a point
(whole-process seconds against mean angular error, both axes logarithmic), each tool's Pareto front a
step line through its non-dominated points. `kiln bench` runs this itself (embedded in the executable)
when python3 and matplotlib are installed; Debian: python3-matplotlib.
"""
import json
import os
import re
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

COLOURS = {"kiln": "#c0392b", "blender": "#2c6fbb"}


def front(points):
    """The points no other point beats in both time and error, sorted by time."""
    best = []
    for p in sorted(points, key=lambda p: (p["seconds"], p["mean"])):
        if not best or p["mean"] < best[-1]["mean"]:
            best.append(p)
    return best


def slug(text):
    return re.sub(r"[^a-z0-9]+", "_", text.lower()).strip("_")


def main():
    path = sys.argv[1] if len(sys.argv) > 1 else "bench-out/bench.json"
    out_dir = sys.argv[2] if len(sys.argv) > 2 else os.path.dirname(path) or "."
    data = json.load(open(path))
    planes = {}
    for r in data["rows"]:
        if r.get("plane") and r["seconds"] > 0 and r["error"]["texels"] > 0:
            planes.setdefault(r["plane"], []).append(
                {"tool": r.get("tool", "kiln"), "config": r["config"], "seconds": r["seconds"],
                 "mean": max(r["error"]["mean_deg"], 1e-6)})
    for plane, points in planes.items():
        fig, ax = plt.subplots(figsize=(7.5, 5))
        for tool in sorted({p["tool"] for p in points}):
            mine = [p for p in points if p["tool"] == tool]
            colour = COLOURS.get(tool, "#555555")
            ax.scatter([p["seconds"] for p in mine], [p["mean"] for p in mine], color=colour, label=tool, zorder=3)
            for p in mine:
                ax.annotate(p["config"], (p["seconds"], p["mean"]), fontsize=6, xytext=(4, 3),
                            textcoords="offset points", color=colour)
            # The front as the boundary of what the tool reaches: a staircase through its non-dominated
            # points, carried on to the slowest point of the plane (so that a front of one point shows).
            f = front(mine)
            xs = [p["seconds"] for p in f] + [max(p["seconds"] for p in points) * 1.15]
            ys = [p["mean"] for p in f] + [f[-1]["mean"]]
            ax.step(xs, ys, where="post", color=colour, alpha=0.6, label=f"{tool} Pareto front")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("whole process, seconds")
        ax.set_ylabel("mean angle to the exact normal, degrees")
        ax.set_title(plane, fontsize=9)
        ax.grid(True, which="both", alpha=0.25)
        ax.legend(fontsize=7)
        fig.text(0.01, 0.01, data.get("machine", ""), fontsize=6, color="#666666")
        fig.tight_layout()
        out = os.path.join(out_dir, f"pareto_{slug(plane)}.png")
        fig.savefig(out, dpi=110)
        plt.close(fig)
        print(out)


if __name__ == "__main__":
    main()
