#!/usr/bin/env python3
"""Plots of a `smarl report`: learning curves and safe rate vs task cost, one entry per configuration.

Usage: tools/report_plots.py DIR/report.json
Reads the groups of report.json (written by `smarl report DIR`) and each run's metrics.jsonl, and
writes into DIR:
  curves.png          eval reward, violation, safe rate and goal rate over env steps: per configuration the mean over
                      its seeds, with a band of ± one sample std (n - 1) where two or more seeds have
                      that point
  safety_vs_cost.png  final eval safe rate vs final eval task cost (the paper's cost: −reward),
                      one marker per configuration at the mean over seeds, error bars ± one sample std
Metric names: docs/glossary.md.
Exits 4 (printing nothing) when matplotlib cannot be imported, so that `smarl report` can say so.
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

PANELS = [("eval/reward", "eval reward (sum over episode)"),
          ("eval/violation", "eval violation (sum over t of max(h, 0))"),
          ("eval/safe_rate", "eval safe rate"),
          ("eval/goal_rate", "eval goal rate (within dist2goal, last step)"),
          ("eval/goal_rate_agent_radius", "eval goal rate (within the agent radius)")]


# One marker shape per algorithm and one of 20 colours per configuration, so that a scan's 20+ rows
# stay apart; the legends sit outside the axes.
MARKERS = {"dgppo": "*", "informarl": "o", "informarl_lagr": "s", "hcbfcrpo": "^", "crpo": "D"}


def style(index, group):
    colour = plt.get_cmap("tab20")(index % 20)
    return colour, MARKERS.get(group.get("algo"), "P")


def read_eval_rows(run_dir):
    rows = []
    with open(os.path.join(run_dir, "metrics.jsonl")) as f:
        for line in f:
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                continue  # a line torn by a crash
            if any(row.get(key) is not None for key, _ in PANELS):
                rows.append(row)
    return rows


def mean_std(values):
    values = [v for v in values if v is not None and math.isfinite(v)]
    if not values:
        return math.nan, math.nan
    mean = sum(values) / len(values)
    if len(values) < 2:
        return mean, math.nan
    return mean, math.sqrt(sum((v - mean) ** 2 for v in values) / (len(values) - 1))


def trained_steps(row):
    """The env steps the evaluated policy had seen (older metrics files: env_steps)."""
    return row.get("trained_env_steps", row.get("env_steps", 0))


def curve(runs, key):
    """Mean and std over runs at every env step where some run has `key`."""
    by_step = {}
    for rows in runs:
        for row in rows:
            if row.get(key) is not None:
                by_step.setdefault(trained_steps(row), []).append(row[key])
    steps = sorted(by_step)
    stats = [mean_std(by_step[s]) for s in steps]
    return steps, [m for m, _ in stats], [s for _, s in stats]


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    report_file = sys.argv[1]
    folder = os.path.dirname(os.path.abspath(report_file))
    with open(report_file) as f:
        groups = json.load(f)["groups"]

    legend_rows = math.ceil(len(groups) / 3)
    fig, axes = plt.subplots(1, len(PANELS), figsize=(21, 4.5 + 0.2 * legend_rows))
    for index, group in enumerate(groups):
        color, marker = style(index, group)
        runs = [read_eval_rows(os.path.join(folder, run)) for run in group["runs"]]
        label = f'{group["label"]} (n={len(runs)})'
        for ax, (key, title) in zip(axes, PANELS):
            steps, means, stds = curve(runs, key)
            ax.plot(steps, means, color=color, marker=marker, markersize=3, label=label)
            low = [m - s if math.isfinite(s) else m for m, s in zip(means, stds)]
            high = [m + s if math.isfinite(s) else m for m, s in zip(means, stds)]
            ax.fill_between(steps, low, high, color=color, alpha=0.2, linewidth=0)
            ax.set_title(title)
            ax.set_xlabel("env steps")
            ax.grid(alpha=0.3)
    axes[2].set_ylim(-0.05, 1.05)
    axes[3].set_ylim(-0.05, 1.05)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=3, fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.2 * legend_rows / (4.5 + 0.2 * legend_rows), 1, 1))
    curves = os.path.join(folder, "curves.png")
    fig.savefig(curves, dpi=100)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7 + (4 if len(groups) > 6 else 2), 5))
    for index, group in enumerate(groups):
        def stat(name):
            value = group[name]
            mean = value["mean"] if value["mean"] is not None else math.nan
            std = value["std"] if value["std"] is not None else 0.0
            return mean, std
        reward, reward_std = stat("reward")
        task_cost = -reward  # the paper's x axis: the summed stage cost
        safe, safe_std = stat("safe_rate")
        color, marker = style(index, group)
        ax.errorbar(task_cost, safe, xerr=reward_std, yerr=safe_std, fmt=marker, color=color,
                    markersize=10 if marker == "*" else 6, capsize=4, label=f'{group["label"]} (n={len(group["runs"])})')
    ax.set_xlabel("final eval task cost (-reward)")
    ax.set_ylabel("final eval safe rate")
    ax.set_ylim(-0.05, 1.05)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    fig.tight_layout()
    scatter = os.path.join(folder, "safety_vs_cost.png")
    fig.savefig(scatter, dpi=100)
    print(curves)
    print(scatter)


if __name__ == "__main__":
    main()
