#!/usr/bin/python3
"""Box plots of a ferret-bench run, after the paper's Fig. 7: per object count, the discounted
reward and the steps of every trial (a box per planner), and the success rate (bars).

Usage: plot-bench.py --results ferret-bench-results.jsonl [--budget 1s] --out DIR
Writes DIR/reward.png, DIR/steps.png and DIR/success.png. Needs python3-matplotlib.
"""
import argparse
import collections
import json
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--results", required=True)
    ap.add_argument("--budget", default=None, help="only trials with this budget tag")
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    rows = []
    with open(args.results) as f:
        for line in f:
            line = line.strip()
            if not line:
                continue
            try:
                r = json.loads(line)
            except json.JSONDecodeError:
                continue
            if args.budget is None or r.get("budget") == args.budget:
                rows.append(r)
    if not rows:
        raise SystemExit("plot-bench: no trials in " + args.results)
    os.makedirs(args.out, exist_ok=True)
    planners = sorted({r["planner"] for r in rows})
    counts = sorted({r["objects"] for r in rows})
    by = collections.defaultdict(list)
    for r in rows:
        by[(r["objects"], r["planner"])].append(r)

    width = 0.8 / len(planners)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for metric, label in (("discounted_reward", "discounted reward"), ("steps", "steps")):
        fig, ax = plt.subplots(figsize=(max(6, 1.6 * len(counts)), 4))
        for k, p in enumerate(planners):
            data = [[r[metric] for r in by[(c, p)]] for c in counts]
            pos = [i + (k - (len(planners) - 1) / 2) * width for i in range(len(counts))]
            bp = ax.boxplot(data, positions=pos, widths=width * 0.9, patch_artist=True)
            for box in bp["boxes"]:
                box.set_facecolor(colours[k % len(colours)])
                box.set_alpha(0.6)
            ax.plot([], [], color=colours[k % len(colours)], lw=6, alpha=0.6, label=p)
        ax.set_xticks(range(len(counts)))
        ax.set_xticklabels([str(c) for c in counts])
        ax.set_xlabel("objects in the scene")
        ax.set_ylabel(label)
        ax.legend()
        ax.grid(axis="y", alpha=0.3)
        fig.tight_layout()
        fig.savefig(os.path.join(args.out, "reward.png" if metric == "discounted_reward" else "steps.png"), dpi=120)
        plt.close(fig)

    fig, ax = plt.subplots(figsize=(max(6, 1.6 * len(counts)), 4))
    for k, p in enumerate(planners):
        rates = []
        for c in counts:
            trials = by[(c, p)]
            rates.append(100.0 * sum(r["outcome"] == "found" for r in trials) / max(1, len(trials)))
        pos = [i + (k - (len(planners) - 1) / 2) * width for i in range(len(counts))]
        ax.bar(pos, rates, width=width * 0.9, label=p, color=colours[k % len(colours)], alpha=0.8)
    ax.set_xticks(range(len(counts)))
    ax.set_xticklabels([str(c) for c in counts])
    ax.set_xlabel("objects in the scene")
    ax.set_ylabel("success within the step limit (%)")
    ax.set_ylim(0, 105)
    ax.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(args.out, "success.png"), dpi=120)
    plt.close(fig)
    print("plots written to " + args.out)


if __name__ == "__main__":
    main()
