#!/usr/bin/env python3
"""Plot of a `smarl scaling` study: safe rate and normalised cost against the agent count.

Usage: tools/scaling_plot.py DIR/<stem>.json
Writes DIR/<stem>.png (scaling.json -> scaling.png): two panels (safe rate; normalised cost, 1 = no better than standing still),
the agent count on a log-2 axis, one line per configuration at the mean over its seeds with a band
of ± one sample std where two or more seeds have the point. Metric names: docs/glossary.md.
Exits 4 (printing nothing) when matplotlib cannot be imported, so that `smarl scaling` can say so.
"""
import json
import math
import os
import sys

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    sys.exit(4)

PANELS = [("safe_rate", "safe rate"), ("normalized_cost", "normalised cost (task cost / standing still)")]
MARKERS = {"dgppo": "*", "informarl": "o", "informarl_lagr": "s", "hcbfcrpo": "^", "crpo": "D"}


def number(value):
    return value if isinstance(value, (int, float)) and math.isfinite(value) else None


def main():
    path = sys.argv[1]
    with open(path) as f:
        rows = json.load(f)["rows"]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for index, row in enumerate(rows):
        colour = plt.get_cmap("tab10")(index % 10)
        marker = MARKERS.get(row["algo"], "x")
        label = f'{row["label"]} ({row["env"]}, trained on {row["trained_agents"]})'
        for ax, (key, _) in zip(axes, PANELS):
            xs, means, lows, highs = [], [], [], []
            for point in row["points"]:
                mean = number(point[key]["mean"])
                if mean is None:
                    continue
                std = number(point[key]["std"]) or 0.0
                xs.append(point["agents"])
                means.append(mean)
                lows.append(mean - std)
                highs.append(mean + std)
            if not xs:
                continue
            ax.plot(xs, means, marker=marker, color=colour, label=label)
            ax.fill_between(xs, lows, highs, color=colour, alpha=0.2, linewidth=0)
    for ax, (key, title) in zip(axes, PANELS):
        ax.set_xscale("log", base=2)
        ax.set_xlabel("agents (trained density kept)")
        ax.set_ylabel(title)
        ax.grid(True, alpha=0.3)
        if key == "safe_rate":
            ax.set_ylim(-0.02, 1.02)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=max(1, min(3, len(labels))), fontsize=8)
    fig.tight_layout(rect=(0, 0.12, 1, 1))
    fig.savefig(os.path.splitext(os.path.abspath(path))[0] + ".png", dpi=110)


if __name__ == "__main__":
    main()
