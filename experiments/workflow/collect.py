"""The study's tables and manifest from every case record.

    collect.py --study STUDY.yaml --out DIR --blend BLEND --root REPO \
               --name NAME --metrics M1,M2 --snakemake-version V (RECORD.json... | --records LIST)

The workflow's collect rule runs it as a Snakemake script (the records are
its inputs, the rest its params); the command line above is for running it
by hand (LIST: a file with one record path a line). Writes, each atomically:
  DIR/results.csv  the columns of `blend figures`' results table, then the
                   case columns that vary in the study (placement, then one
                   per option of the grid); one row per case, in study order;
                   no timing, so the same study gives the same bytes
  DIR/results.md   the main columns as a Markdown table, and the success rate
  DIR/cases.csv    per case: id, exit code, seconds, message (the run log)
  DIR/timings.csv  per case: base, patch, method, placement, status (ok or
                   failed), the blend command's seconds and the report's
                   per-stage seconds
  DIR/manifest.json  versions, commit, the study, inputs with SHA-256 (an
                   input that could not be made: "missing": true), every
                   case's options, command and outcome
"""

import argparse
import json
import os
import platform
import subprocess
import sys
import types

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import study as st  # noqa: E402

MARKDOWN = [("base", "base"), ("patch", "patch"), ("method", "method"), ("split", "split")]


def csv_field(s):
    """A CSV cell as the results table writes it (experiments/figures.cpp)."""
    if not any(c in s for c in ',"\n'):
        return s
    return '"' + s.replace('"', '""') + '"'


def csv_text(header, rows):
    return "".join(",".join(csv_field(c) for c in r) + "\n" for r in [header] + rows)


def extra_columns(records):
    """Case columns beyond the figures' table: placement when the study has
    more than one placement or position, then the grid options."""
    if not records:
        return []
    specs = [r["spec"] for r in records]
    cols = []
    if len({(s["placement"], s["position"]) for s in specs}) > 1 or \
            any(s["position"] is not None for s in specs):
        cols.append("placement")
    return cols + list(specs[0]["option_columns"])


def placement_cell(spec):
    """The placement column: its name, and the position index of a random one."""
    pos = spec["position"]
    return spec["placement"] + ("" if pos is None else f"-{pos}")


def row_of(record, extra):
    row = dict(record["row"], placement=placement_cell(record["spec"]))
    return [row.get(c, "") for c in st.TABLE_COLUMNS + extra]


def markdown(study_name, records, extra, metrics):
    header = [h for h, _ in MARKDOWN] + extra + [st.METRIC_LABELS.get(m, m) for m in metrics] + \
        ["status"]
    lines = [f"# Study {study_name}: results\n",
             "Every column is in results.csv; exit codes and seconds in cases.csv; "
             "metrics: docs/metrics.md.\n",
             "| " + " | ".join(header) + " |",
             "|" + "|".join("---" if i < 4 + len(extra) else "---:"
                            for i in range(len(header) - 1)) + "|---|"]
    ok = 0
    for r in records:
        row = dict(r["row"], placement=placement_cell(r["spec"]))
        good = row["status"].startswith("ok")
        ok += good
        cells = [row[c] for _, c in MARKDOWN] + [row.get(c, "") for c in extra]
        cells += [("-" if row[m] == "nan" else row[m]) if good else "" for m in metrics]
        cells.append(row["status"].replace("|", "\\|"))
        lines.append("| " + " | ".join(cells) + " |")
    n = len(records)
    lines.append("")
    lines.append(f"Succeeded: {ok} of {n} cases ({100.0 * ok / n if n else 0:.1f}%).")
    return "\n".join(lines) + "\n"


def version_of(cmd):
    try:
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
        return (r.stdout.strip() or r.stderr.strip()).splitlines()[0]
    except (OSError, IndexError, subprocess.TimeoutExpired):
        return "unknown"


def git_state(root):
    def git(*args):
        r = subprocess.run(["git", "-C", root] + list(args), capture_output=True, text=True)
        return r.stdout.strip() if r.returncode == 0 else ""
    commit = git("rev-parse", "HEAD")
    return {"commit": commit or "unknown",
            "modified_files": len(git("status", "--porcelain", "--untracked-files=no")
                                  .splitlines()) if commit else 0}


def file_entry(path, root):
    """An input with its SHA-256 and size; one that is not there (an input
    whose preparation failed, a scene's missing data file) as missing."""
    entry = {"path": os.path.relpath(path, root) if path.startswith(root) else path}
    if not os.path.isfile(path):
        return dict(entry, missing=True)
    return dict(entry, sha256=st.sha256(path), bytes=os.path.getsize(path))


def manifest(args, records, study_text):
    root = os.path.abspath(args.root)
    inputs = {}
    for r in records:
        for _, p in sorted(r["spec"].get("files", {}).items()):
            if p and p not in inputs:
                inputs[p] = file_entry(p, root)
    return {
        "program": "blend study workflow (experiments/workflow/Snakefile)",
        "study": {"file": os.path.relpath(os.path.abspath(args.study), root),
                  "sha256": st.sha256(args.study), "text": study_text},
        "versions": {"blend": version_of([args.blend, "--version"]),
                     "snakemake": args.snakemake_version,
                     "python": platform.python_version()},
        "git": git_state(root),
        "inputs": [inputs[k] for k in sorted(inputs)],
        "cases": [{"id": r["id"], "options": r["spec"]["options"], "method": r["spec"]["method"],
                   "command": [os.path.basename(r["command"][0])] + r["command"][1:],
                   "exit_code": r["exit_code"], "status": r["row"]["status"]} for r in records],
        "succeeded": sum(r["row"]["status"].startswith("ok") for r in records),
        "cases_total": len(records),
    }


def timings(records, extra):
    """timings.csv: the seconds of every case and of its report's stages."""
    found = []
    for r in records:
        for k in r.get("stage_seconds", {}):
            if k not in found:
                found.append(k)
    # The stages that add up to the total first, then the total, then the
    # rest (prepare, the fit's own stages, ...).
    first = [k for k in st.STAGES + ["total"] if k in found]
    stages = first + [k for k in found if k not in first]
    header = ["base", "patch", "method"] + (["placement"] if "placement" in extra else []) + \
        ["status", "seconds"] + stages
    rows = []
    for r in records:
        spec, stage = r["spec"], r.get("stage_seconds", {})
        rows.append([spec["base"], spec["patch"], spec["method"]] +
                    ([placement_cell(spec)] if "placement" in extra else []) +
                    ["ok" if r["row"]["status"].startswith("ok") else "failed",
                     "%.3f" % r["seconds"]] +
                    ["%.4f" % stage[k] if k in stage else "" for k in stages])
    return csv_text(header, rows)


def parse_args():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--study", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--blend", required=True)
    ap.add_argument("--root", required=True)
    ap.add_argument("--name", required=True)
    ap.add_argument("--metrics", required=True, help="comma-separated")
    ap.add_argument("--snakemake-version", required=True)
    ap.add_argument("--records", help="a file with one record path a line")
    ap.add_argument("record", nargs="*")
    args = ap.parse_args()
    if args.records:
        with open(args.records) as f:
            args.record += [line.strip() for line in f if line.strip()]
    if not args.record:
        ap.error("no case records")
    return args


def args_of(job):
    """The arguments from the collect rule's Snakemake script object."""
    p = job.params
    return types.SimpleNamespace(study=p.study, out=p.out, blend=p.blend, root=p.root,
                                 name=p.name, metrics=p.metrics,
                                 snakemake_version=p.snakemake_version, record=list(job.input))


def main(args):
    records = []
    for path in args.record:
        with open(path) as f:
            records.append(json.load(f))
    extra = extra_columns(records)
    rows = [row_of(r, extra) for r in records]
    st.write_atomic(os.path.join(args.out, "results.csv"),
                    csv_text(st.TABLE_COLUMNS + extra, rows))
    metrics = [m for m in args.metrics.split(",") if m]
    st.write_atomic(os.path.join(args.out, "results.md"),
                    markdown(args.name, records, extra, metrics))
    st.write_atomic(os.path.join(args.out, "cases.csv"),
                    csv_text(["id", "exit_code", "seconds", "message"],
                             [[r["id"], str(r["exit_code"]), "%.3f" % r["seconds"], r["message"]]
                              for r in records]))
    st.write_atomic(os.path.join(args.out, "timings.csv"), timings(records, extra))
    with open(args.study) as f:
        study_text = f.read()
    st.write_atomic(os.path.join(args.out, "manifest.json"),
                    json.dumps(manifest(args, records, study_text), indent=1, sort_keys=True)
                    + "\n")


if __name__ == "__main__":
    main(args_of(snakemake) if "snakemake" in globals() else parse_args())  # noqa: F821
