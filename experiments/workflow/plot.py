"""Summary plots of a study's results table (matplotlib, PNG).

    plot.py --out DIR --name NAME --metrics M1,M2 results.csv

DIR/METRIC.png: one panel per patch; along x the bases, one bar per method:
the median over the case's succeeded placements and options, with a line
from their minimum to their maximum (a log axis when the values span more
than two decades). DIR/success.png: the share of succeeded cases per base
and method, with the counts on the bars.
"""

import argparse
import csv
import math
import os
import statistics
import sys
import tempfile

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import study as st  # noqa: E402

COLORS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b"]


def ordered(values):
    seen = []
    for v in values:
        if v not in seen:
            seen.append(v)
    return seen


def save(fig, path):
    """Saves atomically: a temporary PNG, then a rename."""
    fd, tmp = tempfile.mkstemp(dir=os.path.dirname(path), prefix=".tmp-", suffix=".png")
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=110)
        os.replace(tmp, path)
    finally:
        plt.close(fig)
        if os.path.exists(tmp):
            os.unlink(tmp)


def number(text):
    try:
        v = float(text)
    except ValueError:
        return None
    return v if math.isfinite(v) else None


def metric_plot(rows, metric, name, path):
    bases = ordered(r["base"] for r in rows)
    patches = ordered(r["patch"] for r in rows)
    methods = ordered(r["method"] for r in rows)
    fig, axes = plt.subplots(1, len(patches), figsize=(max(4.5, 3.2 * len(patches)), 3.8),
                             squeeze=False, sharey=True)
    values_all = []
    for ax, patch in zip(axes[0], patches):
        width = 0.8 / len(methods)
        for k, method in enumerate(methods):
            for i, base in enumerate(bases):
                vals = [number(r[metric]) for r in rows
                        if r["patch"] == patch and r["base"] == base and r["method"] == method
                        and r["status"].startswith("ok")]
                vals = [v for v in vals if v is not None]
                if not vals:
                    continue
                x = i - 0.4 + width * (k + 0.5)
                med = statistics.median(vals)
                values_all += vals
                labelled = method in ax.get_legend_handles_labels()[1]
                ax.bar(x, med, width * 0.9, color=COLORS[k % len(COLORS)],
                       label=None if labelled else method)
                if len(vals) > 1:
                    ax.plot([x, x], [min(vals), max(vals)], color="black", linewidth=1)
        ax.set_xticks(range(len(bases)))
        ax.set_xticklabels(bases, rotation=30, ha="right")
        ax.set_title(patch)
        ax.grid(axis="y", alpha=0.3)
        if not ax.patches:
            ax.text(0.5, 0.5, "no case succeeded", transform=ax.transAxes, ha="center",
                    color="#a00000")
    positive = [v for v in values_all if v > 0]
    if positive and len(positive) == len(values_all) and max(positive) / min(positive) > 100:
        for ax in axes[0]:
            ax.set_yscale("log")
    axes[0][0].set_ylabel(metric)
    handles, labels = [], []
    for ax in axes[0]:
        for h, l in zip(*ax.get_legend_handles_labels()):
            if l not in labels:
                handles.append(h)
                labels.append(l)
    fig.legend(handles, labels, loc="lower center", ncol=len(labels), fontsize=8, frameon=False)
    fig.suptitle(f"{name}: {metric} per method and base (median; line: min to max)", fontsize=10)
    fig.tight_layout(rect=(0, 0.06, 1, 0.95))
    save(fig, path)


def success_plot(rows, name, path):
    bases = ordered(r["base"] for r in rows)
    methods = ordered(r["method"] for r in rows)
    fig, ax = plt.subplots(figsize=(max(5, 1.1 * len(bases) * max(1, len(methods)) / 2 + 2), 3.8))
    width = 0.8 / len(methods)
    for k, method in enumerate(methods):
        for i, base in enumerate(bases):
            sel = [r for r in rows if r["base"] == base and r["method"] == method]
            if not sel:
                continue
            ok = sum(r["status"].startswith("ok") for r in sel)
            x = i - 0.4 + width * (k + 0.5)
            ax.bar(x, 100.0 * ok / len(sel), width * 0.9, color=COLORS[k % len(COLORS)],
                   label=method if i == 0 else None)
            ax.text(x, 100.0 * ok / len(sel) + 1, f"{ok}/{len(sel)}", ha="center", fontsize=7)
    ax.set_xticks(range(len(bases)))
    ax.set_xticklabels(bases, rotation=30, ha="right")
    ax.set_ylim(0, 110)
    ax.set_ylabel("cases succeeded (%)")
    ax.legend(fontsize=8, loc="lower right")
    total = sum(r["status"].startswith("ok") for r in rows)
    ax.set_title(f"{name}: {total} of {len(rows)} cases succeeded", fontsize=10)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    save(fig, path)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--name", required=True)
    ap.add_argument("--metrics", required=True)
    ap.add_argument("table")
    args = ap.parse_args()
    with open(args.table, newline="") as f:
        rows = list(csv.DictReader(f))
    os.makedirs(args.out, exist_ok=True)
    for metric in [m for m in args.metrics.split(",") if m]:
        if metric not in st.METRICS:
            raise SystemExit(f"plot: '{metric}' is no column of the results table")
        metric_plot(rows, metric, args.name, os.path.join(args.out, metric + ".png"))
    success_plot(rows, args.name, os.path.join(args.out, "success.png"))


if __name__ == "__main__":
    main()
