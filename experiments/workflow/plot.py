"""Summary plots of a study's results table (matplotlib, PNG).

    plot.py --out DIR --name NAME --metrics M1,M2 [--timings timings.csv] results.csv

DIR/METRIC.png: one panel per patch; along x the bases, one dot per method
(and per value of the options that vary): the median over the succeeded
placements, with a line from their minimum to their maximum (a log axis
above a linear band near 0 when the values span more than two decades); the
y axis names the metric and its unit. DIR/success.png: the share of
succeeded cases per base and method, with the counts on the bars.
DIR/timings.png (with --timings): per base and method, the mean seconds of
the succeeded cases' stages, stacked, and the mean seconds of the whole
blend command above each bar.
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
MARKERS = ["o", "s", "^", "D", "v", "P"]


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
        # tight: legends and labels outside the axes stay in the picture
        fig.savefig(tmp, dpi=110, bbox_inches="tight", pad_inches=0.1)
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


def series_of(rows):
    """The plotted series: a method, and the values of the case columns that
    vary (split, the grid's options; not the placement, which the median and
    the min-max line take in)."""
    extra = [c for c in rows[0] if c not in st.TABLE_COLUMNS and c != "placement"] if rows else []
    varying = [c for c in ["split"] + extra if len({r[c] for r in rows}) > 1]

    def key(r):
        return (r["method"], ", ".join(f"{c}={r[c]}" for c in varying))
    return key, ordered(key(r) for r in rows)


def pad_y(ax, values, log):
    """Room above the largest and below the smallest value, so that their
    markers are whole."""
    lo, hi = min(values), max(values)
    if log:
        ax.set_ylim(bottom=-0.3 * ax.yaxis.get_transform().linthresh, top=hi * 1.8)
        return
    span = hi - lo or abs(hi) or 1.0
    ax.set_ylim(lo - 0.08 * span, hi + 0.08 * span)


def metric_plot(rows, metric, name, path):
    bases = ordered(r["base"] for r in rows)
    patches = ordered(r["patch"] for r in rows)
    key, series = series_of(rows)
    methods = ordered(m for m, _ in series)
    variants = ordered(v for _, v in series)
    fig, axes = plt.subplots(1, len(patches), figsize=(max(4.5, 3.4 * len(patches)), 4.0),
                             squeeze=False, sharey=True)
    values_all = []
    spread = False  # some dot stands for more than one case
    step = 0.8 / len(series)
    for ax, patch in zip(axes[0], patches):
        for k, serie in enumerate(series):
            method, variant = serie
            label = method + (f", {variant}" if variant else "")
            for i, base in enumerate(bases):
                vals = [number(r[metric]) for r in rows
                        if r["patch"] == patch and r["base"] == base and key(r) == serie
                        and r["status"].startswith("ok")]
                vals = [v for v in vals if v is not None]
                if not vals:
                    continue
                x = i - 0.4 + step * (k + 0.5)
                values_all += vals
                # Colour: the method; marker: the options' values.
                color = COLORS[methods.index(method) % len(COLORS)]
                marker = MARKERS[variants.index(variant) % len(MARKERS)]
                labelled = label in ax.get_legend_handles_labels()[1]
                ax.plot([x], [statistics.median(vals)], marker, color=color, markersize=5,
                        label=None if labelled else label)
                if len(vals) > 1:
                    spread = True
                    ax.plot([x, x], [min(vals), max(vals)], color=color, linewidth=1.2)
        ax.set_xticks(range(len(bases)))
        ax.set_xticklabels(bases, rotation=30, ha="right")
        ax.set_xlim(-0.6, len(bases) - 0.4)
        ax.set_title(patch)
        ax.grid(axis="y", alpha=0.3)
        if not ax.lines:
            ok = sum(r["patch"] == patch and r["status"].startswith("ok") for r in rows)
            ax.text(0.5, 0.5, f"no finite value in its {ok} succeeded cases" if ok else
                    "no succeeded case\n(success.png)", transform=ax.transAxes, ha="center",
                    va="center", color="#a00000", fontsize=8)
    positive = [v for v in values_all if v > 0]
    log = bool(positive and min(values_all) >= 0 and max(positive) / min(positive) > 100)
    if log:
        # Values over many decades (and exact zeros): linear near 0, log above.
        for ax in axes[0]:
            ax.set_yscale("symlog", linthresh=max(min(positive), max(positive) * 1e-6))
    if values_all:
        pad_y(axes[0][0], values_all, log)  # the axes share y
    if not log:
        axes[0][0].ticklabel_format(axis="y", style="sci", scilimits=(-3, 4))
    label = st.METRIC_LABELS.get(metric, metric)
    axes[0][0].set_ylabel(label)
    handles, labels = [], []
    for ax in axes[0]:
        for h, l in zip(*ax.get_legend_handles_labels()):
            if l not in labels:
                handles.append(h)
                labels.append(l)
    fig.suptitle(f"{name}: {label}" + ("\n(dot: median over the placements; line: min to max)"
                                       if spread else ""), fontsize=10)
    fig.tight_layout()
    if labels:
        # Below the panels, as many entries a row as the figure's width holds
        # (bbox_inches="tight" keeps it in the picture).
        longest = max(len(l) for l in labels)
        fits = max(1, min(len(labels), int(fig.get_figwidth() * 72 / (6.0 * longest + 30))))
        rows_needed = math.ceil(len(labels) / fits)
        ncol = math.ceil(len(labels) / rows_needed)  # rows as full as each other
        fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=ncol,
                   fontsize=8, frameon=False)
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
    ax.set_ylim(0, 112)
    ax.set_ylabel("cases succeeded (%)")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False,
              title="method", title_fontsize=8)
    total = sum(r["status"].startswith("ok") for r in rows)
    ax.set_title(f"{name}: {total} of {len(rows)} cases succeeded", fontsize=10)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    save(fig, path)


def timings_plot(rows, name, path):
    """Mean seconds per stage (stacked) of the succeeded cases, per base and
    method; a tick: the mean seconds of the whole blend command."""
    # The stages that add up to a transfer's total; none for scene cases,
    # whose bar is the whole command.
    stages = [c for c in st.STAGES if rows and c in rows[0]]
    ok = [r for r in rows if r["status"] == "ok"]
    bases = ordered(r["base"] for r in rows)
    methods = ordered(r["method"] for r in rows)
    fig, ax = plt.subplots(figsize=(max(5, 0.8 * len(bases) * max(1, len(methods)) + 2.5), 3.8))
    width = 0.8 / len(methods)
    stage_colors = {st_: COLORS[i % len(COLORS)] for i, st_ in enumerate(stages)}
    hatches = ["", "//", "..", "xx", "\\\\", "oo"]
    tops = []
    for k, method in enumerate(methods):
        for i, base in enumerate(bases):
            sel = [r for r in ok if r["base"] == base and r["method"] == method]
            if not sel:
                continue
            x = i - 0.4 + width * (k + 0.5)
            bottom = 0.0
            if not stages:
                ax.bar(x, statistics.mean(number(r["seconds"]) or 0.0 for r in sel), width * 0.9,
                       color=COLORS[k % len(COLORS)])
            for stage in stages:
                vals = [number(r[stage]) for r in sel]
                vals = [v for v in vals if v is not None]
                mean = statistics.mean(vals) if vals else 0.0
                ax.bar(x, mean, width * 0.9, bottom=bottom, color=stage_colors[stage],
                       hatch=hatches[k % len(hatches)], edgecolor="white", linewidth=0.5,
                       label=None if stage in ax.get_legend_handles_labels()[1] else stage)
                bottom += mean
            command = statistics.mean(number(r["seconds"]) or 0.0 for r in sel)
            ax.plot([x - width * 0.45, x + width * 0.45], [command, command], color="black",
                    linewidth=1.5, label="blend command" if "blend command" not in
                    ax.get_legend_handles_labels()[1] else None)
            ax.text(x, command, f"{command:.2g} s" + (f"\n{method}" if len(methods) > 1 else ""),
                    ha="center", va="bottom", fontsize=7)
            tops.append(max(command, bottom))
    ax.set_xticks(range(len(bases)))
    ax.set_xticklabels(bases, rotation=30, ha="right")
    ax.set_xlim(-0.6, len(bases) - 0.4)
    ax.set_ylim(0, (max(tops) if tops else 1.0) * 1.25)
    ax.set_ylabel("seconds (mean over succeeded cases)")
    ax.grid(axis="y", alpha=0.3)
    if not ok:
        ax.text(0.5, 0.5, "no succeeded case", transform=ax.transAxes, ha="center",
                color="#a00000", fontsize=8)
    else:
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False,
                  title="stage", title_fontsize=8)
    ax.set_title(f"{name}: seconds per stage ({len(ok)} succeeded cases)", fontsize=10)
    fig.tight_layout()
    save(fig, path)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--name", required=True)
    ap.add_argument("--metrics", required=True)
    ap.add_argument("--timings", help="timings.csv (collect.py): also DIR/timings.png")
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
    if args.timings:
        with open(args.timings, newline="") as f:
            timing_rows = list(csv.DictReader(f))
        timings_plot(timing_rows, args.name, os.path.join(args.out, "timings.png"))


if __name__ == "__main__":
    main()
