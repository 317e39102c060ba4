#!/usr/bin/env python3
"""Learning curves of smarl runs: eval reward, violation, safe rate and goal rate over env steps (docs/glossary.md).

Usage: tools/plot.py RUN_DIR [RUN_DIR ...] [-o OUT.png]
Reads each run's metrics.jsonl (rows with eval/* figures) and writes one PNG with four panels (the
goal rate panel stays empty for runs from before eval/goal_rate existed); by default into the first
run folder as learning_curve.png.
"""
import argparse
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

PANELS = [("eval/reward", "eval reward (sum over episode)"),
          ("eval/violation", "eval violation (sum over t of max(h, 0))"),
          ("eval/safe_rate", "eval safe rate"),
          ("eval/goal_rate", "eval goal rate (within dist2goal, last step)"),
          ("eval/goal_rate_agent_radius", "eval goal rate (within the agent radius)")]


def read_rows(run_dir):
    path = os.path.join(run_dir, "metrics.jsonl")
    if not os.path.isfile(path):
        sys.exit(f"plot: {run_dir}: no metrics.jsonl")
    rows = []
    with open(path) as f:
        for line in f:
            try:
                rows.append(json.loads(line))
            except json.JSONDecodeError:
                pass  # a line torn by a crash
    return rows


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+")
    parser.add_argument("-o", "--output")
    args = parser.parse_args()
    output = args.output or os.path.join(args.runs[0], "learning_curve.png")
    fig, axes = plt.subplots(1, len(PANELS), figsize=(5 * len(PANELS), 4))
    for run in args.runs:
        rows = [r for r in read_rows(run) if r.get("eval/reward") is not None]
        if not rows:
            sys.exit(f"plot: {run}: no evaluation rows yet")
        # The env steps the evaluated policy had seen (older metrics files: env_steps).
        steps = [r.get("trained_env_steps", r.get("env_steps", 0)) for r in rows]
        label = os.path.basename(os.path.normpath(run))
        for ax, (key, title) in zip(axes, PANELS):
            values = [r.get(key) for r in rows]
            values = [math.nan if v is None else v for v in values]
            ax.plot(steps, values, marker="o", markersize=3, label=label)
            ax.set_title(title)
            ax.set_xlabel("env steps")
            ax.grid(alpha=0.3)
    axes[2].set_ylim(-0.05, 1.05)
    axes[3].set_ylim(-0.05, 1.05)
    if len(args.runs) > 1:
        axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(output, dpi=100)
    print(output)


if __name__ == "__main__":
    main()
