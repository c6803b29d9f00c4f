#!/usr/bin/env python3
"""Summaries and comparisons of Google Benchmark JSON results (standard
library only). Used by bench/run (summary) and bench/compare.

  bench/benchreport.py summary RESULTS_DIR [--markdown]
  bench/benchreport.py compare A B [--threshold PCT] [--counters REGEX] [--filter REGEX]

A and B are results folders (every <binary>.json in them, matched by file
name) or single JSON files.
"""
import argparse
import json
import math
import os
import re
import sys

UNIT_TO_S = {"ns": 1e-9, "us": 1e-6, "ms": 1e-3, "s": 1.0}

# Counters shown in the summary table when a benchmark has them.
SUMMARY_COUNTERS = ["vertices", "vertices_per_s", "iterations_counter", "heap_peak_MiB", "rss_peak_MiB"]
SUMMARY_HEADERS = ["vertices", "vertices/s", "solver it.", "heap peak MiB", "RSS peak MiB"]
_SUFFIX = re.compile(r"/(iterations:\d+|process_time|real_time|manual_time|min_time:[0-9.]+)")


def load(path):
    """{binary: [benchmark dicts]} from a folder or one file."""
    out = {}
    if os.path.isdir(path):
        for f in sorted(os.listdir(path)):
            if f.endswith(".json") and f != "manifest.json":
                out[f[:-5]] = load_file(os.path.join(path, f))
    else:
        out[os.path.basename(path).rsplit(".", 1)[0]] = load_file(path)
    return out


def _pairs(pairs):
    # Google Benchmark writes user counters next to its own fields, so a
    # counter called "iterations" repeats that key: keep the first (the run
    # count) as "iterations" and the counter as "iterations_counter".
    d = {}
    for k, v in pairs:
        if k in d:
            k = k + "_counter"
        d[k] = v
    return d


def load_file(path):
    try:
        with open(path) as fh:
            data = json.load(fh, object_pairs_hook=_pairs)
    except (OSError, ValueError) as e:
        print(f"warning: cannot read {path}: {e}", file=sys.stderr)
        return []
    rows = []
    for b in data.get("benchmarks", []):
        # Plain runs, or the mean of repetitions.
        if b.get("run_type") == "aggregate" and b.get("aggregate_name") != "mean":
            continue
        if b.get("error_occurred"):
            b = dict(b, real_time=float("nan"), cpu_time=float("nan"))
        rows.append(b)
    return rows


def seconds(b, key):
    return float(b.get(key, float("nan"))) * UNIT_TO_S.get(b.get("time_unit", "ns"), 1e-9)


def name_of(b):
    """The benchmark's name without Google Benchmark's option suffixes."""
    n = b["name"] if b.get("run_type") == "aggregate" else (b.get("run_name") or b["name"])
    return _SUFFIX.sub("", n)


def fmt_time(s):
    if s is None or (isinstance(s, float) and math.isnan(s)):
        return "—"
    if s >= 100:
        return f"{s:.0f} s"
    if s >= 1:
        return f"{s:.3g} s"
    if s >= 1e-3:
        return f"{s * 1e3:.3g} ms"
    return f"{s * 1e6:.3g} µs"


def fmt_num(v):
    if isinstance(v, str):
        return v
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "—"
    a = abs(v)
    if a == 0:
        return "0"
    if a >= 1e6:
        return f"{v / 1e6:.3g}M"
    if a >= 1e4:
        return f"{v / 1e3:.3g}k"
    if a >= 100:
        return f"{v:.0f}"
    if a >= 0.01:
        return f"{v:.3g}"
    return f"{v:.2e}"


def table(headers, rows, markdown):
    if markdown:
        lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
        lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
        return "\n".join(lines)
    widths = [max(len(str(h)), *(len(str(r[i])) for r in rows)) if rows else len(str(h))
              for i, h in enumerate(headers)]
    line = lambda r: "  ".join(str(c).ljust(w) for c, w in zip(r, widths)).rstrip()
    return "\n".join([line(headers), line(["-" * w for w in widths])] + [line(r) for r in rows])


def summary(path, markdown=False):
    results = load(path)
    out = []
    for binary, rows in results.items():
        if not rows:
            continue
        out.append(f"\n## {binary}\n" if markdown else f"\n=== {binary} ===")
        body = []
        for b in rows:
            c = [fmt_num(b[k]) if k in b else "" for k in SUMMARY_COUNTERS]
            err = b.get("error_message", "") if b.get("error_occurred") else ""
            body.append([name_of(b) + (f"  [{err}]" if err else ""), fmt_time(seconds(b, "real_time")),
                         fmt_time(seconds(b, "cpu_time")), b.get("iterations", "")] + c)
        out.append(table(["benchmark", "wall", "cpu", "runs"] + SUMMARY_HEADERS, body, markdown))
    for binary in ("stages_bench", "transfer_bench"):
        out.append(scaling(results, binary, markdown))
    out.append(peer_ratios(results, markdown))
    out.append(transfer_breakdown(results, markdown))
    return "\n".join(x for x in out if x)


RES_LABEL = {"100": "10k", "317": "100k", "1000": "1M"}


def scaling(results, binary, markdown):
    """Time vs size: one row per benchmark, one column per size (the last
    argument of the name: the patch resolution); CPU time (wall time)."""
    rows = [b for b in results.get(binary, []) if not b.get("error_occurred")]
    if not rows:
        return ""
    table_rows, sizes = {}, []
    for b in rows:
        stem, _, size = name_of(b).rpartition("/")
        if size not in sizes:
            sizes.append(size)
        table_rows.setdefault(stem, {})[size] = (
            f"{fmt_time(seconds(b, 'cpu_time'))} ({fmt_time(seconds(b, 'real_time'))})")
    sizes.sort(key=lambda x: float(x) if x.replace(".", "").isdigit() else 0)
    body = [[stem] + [cols.get(sz, "") for sz in sizes] for stem, cols in table_rows.items()]
    title = f"{binary}: CPU time (wall time) vs patch vertices"
    head = f"\n## {title}\n" if markdown else f"\n=== {title} ==="
    return head + "\n" + table(["benchmark"] + [RES_LABEL.get(sz, sz) for sz in sizes], body, markdown)


def peer_ratios(results, markdown):
    rows = []
    for b in results.get("cgal_peer_bench", []):
        if not b["name"].startswith("BM_PeerRatio/") or b.get("error_occurred"):
            continue
        rows.append([name_of(b)[len("BM_PeerRatio/"):]] +
                    [fmt_num(b.get(k)) for k in ("precompute_cpu_ratio", "per_iter_cpu_ratio", "total_cpu_ratio",
                                                 "precompute_ratio", "per_iter_ratio", "total_ratio")] +
                    [fmt_time(b.get("cgal_total_cpu_s")), fmt_time(b.get("ours_total_cpu_s"))])
    if not rows:
        return ""
    title = "CGAL time / our time (> 1: ours faster; total = precompute + 10 iterations)"
    head = f"\n## {title}\n" if markdown else f"\n=== {title} ==="
    return head + "\n" + table(["ours/problem", "precompute CPU", "per iteration CPU", "total CPU",
                                "precompute wall", "per iteration wall", "total wall", "CGAL total CPU",
                                "ours total CPU"], rows, markdown)


BREAKDOWN = [("s_validate", "validate"), ("s_segment", "segment"), ("s_thinplate", "thin-plate"),
             ("s_fit_placement", "fit: placement"), ("s_fit_region", "fit: region"),
             ("s_fit_param_patch", "fit: parameterize patch"),
             ("s_fit_param_region", "fit: parameterize region"), ("s_fit_align", "fit: align"),
             ("s_fit_map", "fit: map"), ("s_fit", "fit (total)"), ("s_reconstruct", "reconstruct"),
             ("s_total", "total")]


def transfer_breakdown(results, markdown):
    rows = [b for b in results.get("transfer_bench", []) if not b.get("error_occurred")]
    cols = [b for b in rows if name_of(b).endswith("/317")] or rows
    if not cols:
        return ""
    headers = ["stage"] + [name_of(b).replace("BM_Transfer/", "") for b in cols]
    def cell(b, key):
        v, total = b.get(key), b.get("s_total")
        if v is None:
            return "—"
        return fmt_time(v) + (f" ({100 * v / total:.0f}%)" if total else "")
    body = [[label] + [cell(b, key) for b in cols] for key, label in BREAKDOWN]
    title = "transfer stage breakdown (TransferTimings, wall seconds, share of the total)"
    head = f"\n## {title}\n" if markdown else f"\n=== {title} ==="
    return head + "\n" + table(headers, body, markdown)


def compare(a_path, b_path, threshold=5.0, counters=None, name_filter=None):
    a, b = load(a_path), load(b_path)
    if os.path.isfile(a_path) and os.path.isfile(b_path):
        # Two single files: compare them whatever their names.
        a = {"": next(iter(a.values()), [])}
        b = {"": next(iter(b.values()), [])}
    counter_re = re.compile(counters) if counters else None
    name_re = re.compile(name_filter) if name_filter else None
    rows, only = [], []
    for binary in sorted(set(a) | set(b)):
        ra = {name_of(x): x for x in a.get(binary, [])}
        rb = {name_of(x): x for x in b.get(binary, [])}
        for n in list(ra) + [n for n in rb if n not in ra]:
            label = f"{binary}:{n}" if binary else n
            if name_re and not name_re.search(label):
                continue
            if n not in ra or n not in rb:
                only.append(f"{label}: only in {'A' if n in ra else 'B'}")
                continue
            x, y = ra[n], rb[n]
            items = [("wall", seconds(x, "real_time"), seconds(y, "real_time"), True),
                     ("cpu", seconds(x, "cpu_time"), seconds(y, "cpu_time"), True)]
            if counter_re:
                for k in sorted(set(x) & set(y)):
                    if counter_re.search(k) and isinstance(x[k], (int, float)) and k not in (
                            "real_time", "cpu_time", "iterations", "repetitions"):
                        items.append((k, float(x[k]), float(y[k]), False))
            for what, va, vb, is_time in items:
                change = (vb - va) / va * 100 if va and not math.isnan(va) and not math.isnan(vb) else float("nan")
                flag = ""
                if not math.isnan(change) and abs(change) >= threshold:
                    flag = ("slower" if change > 0 else "faster") if is_time else "changed"
                fa, fb = (fmt_time(va), fmt_time(vb)) if is_time else (fmt_num(va), fmt_num(vb))
                rows.append([label, what, fa, fb, "—" if math.isnan(change) else f"{change:+.1f}%", flag])
    print(table(["benchmark", "measure", "A", "B", "change", f"|change| ≥ {threshold:g}%"], rows, False))
    for o in only:
        print(o)
    return 0


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("summary")
    s.add_argument("results")
    s.add_argument("--markdown", action="store_true")
    c = sub.add_parser("compare")
    c.add_argument("a")
    c.add_argument("b")
    c.add_argument("--threshold", type=float, default=5.0, help="flag changes of at least PCT percent (5)")
    c.add_argument("--counters", help="also compare the counters whose name matches REGEX")
    c.add_argument("--filter", help="only benchmarks whose '<binary>:<name>' matches REGEX")
    args = p.parse_args()
    if args.cmd == "summary":
        if not os.path.exists(args.results):
            sys.exit(f"benchreport: {args.results} does not exist")
        print(summary(args.results, args.markdown))
        return 0
    for x in (args.a, args.b):
        if not os.path.exists(x):
            sys.exit(f"benchreport: {x} does not exist (give a results folder or a JSON file)")
    return compare(args.a, args.b, args.threshold, args.counters, args.filter)


if __name__ == "__main__":
    sys.exit(main())
