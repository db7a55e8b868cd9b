#!/usr/bin/python3
"""Draws one episode's belief over its steps from `ferret-sim --trace FILE`: every object's
P(target) after each step (one line per object, from the step it was first seen; removed
objects end with an x), the share left for "not among the objects seen yet", the action of
each step on the x axis, and the declared object in bold.

    ferret-sim --scene scenes/hidden_2.yaml --trace trace.json ...
    scripts/plot-trace.py trace.json -o trace.png
"""
import argparse
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("trace", help="JSON written by ferret-sim --trace")
    p.add_argument("-o", "--output", default="trace.png")
    a = p.parse_args()
    with open(a.trace) as f:
        trace = json.load(f)
    steps = trace.get("steps", [])
    if not steps:
        sys.exit(f"plot-trace: {a.trace} has no steps")
    series = {}  # object id -> [(step, p)]
    removed_at = {}
    rest = []
    for s in steps:
        total = 0.0
        for o in s["objects"]:
            series.setdefault(o["id"], []).append((s["step"], o["p"]))
            total += o["p"]
            if o["removed"] and o["id"] not in removed_at:
                removed_at[o["id"]] = s["step"]
        rest.append((s["step"], max(0.0, 1.0 - total)))
    declared = None
    last = steps[-1]["action"]
    if last.startswith("declare object "):
        declared = int(last.split()[-1])

    fig, ax = plt.subplots(figsize=(max(7.0, 0.55 * len(steps) + 3), 4.8))
    for oid, points in sorted(series.items()):
        xs, ys = zip(*points)
        bold = oid == declared
        ax.plot(xs, ys, marker="o", markersize=3, linewidth=2.6 if bold else 1.0,
                label=f"object {oid}" + (" (declared)" if bold else ""), zorder=3 if bold else 2)
        if oid in removed_at:
            ax.plot([removed_at[oid]], [dict(points)[removed_at[oid]]], "kx", markersize=7)
    xs, ys = zip(*rest)
    ax.plot(xs, ys, "k--", linewidth=1.0, label="not among the objects seen")
    ax.set_xticks([s["step"] for s in steps])
    ax.set_xticklabels([f'{s["step"]}: {s["action"]}' for s in steps], rotation=40, ha="right",
                       fontsize=7)
    ax.set_ylim(-0.02, 1.02)
    ax.set_ylabel("P(target) after the step")
    ax.set_title(f'{trace.get("scene", "?")}, {trace.get("planner", "?")}: '
                 f'{trace.get("outcome", "?")} after {len(steps)} steps')
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="center left", ncol=2)
    fig.tight_layout()
    fig.savefig(a.output, dpi=120)
    print(f"plot-trace: wrote {a.output}")


if __name__ == "__main__":
    main()
