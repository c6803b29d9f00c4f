"""The study's tables and manifest from every case record.

    collect.py --study STUDY.yaml --out DIR --blend BLEND --root REPO RECORD.json...

Writes, each atomically:
  DIR/results.csv  the columns of `blend figures`' results table, then the
                   case columns that vary in the study (placement, then one
                   per option of the grid); one row per case, in study order;
                   no timing, so the same study gives the same bytes
  DIR/results.md   the main columns as a Markdown table, and the success rate
  DIR/cases.csv    per case: id, exit code, seconds, message (the run log)
  DIR/manifest.json  versions, commit, the study, inputs with SHA-256, every
                   case's options, command and outcome
"""

import argparse
import json
import os
import platform
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import study as st  # noqa: E402

MARKDOWN = [("base", "base"), ("patch", "patch"), ("method", "method"), ("split", "split")]
LABELS = {"tilt_change_max_deg": "tilt max (°)", "tilt_change_mean_deg": "tilt mean (°)",
          "shape_rms": "shape RMS", "shape_max": "shape max", "rigid_residual_max":
          "rigid res. max", "base_distance_max_rel": "dist. to base (max/diag)",
          "flipped_faces": "flipped", "height_error_max": "height err. max",
          "arap_energy_per_area": "ARAP energy / area"}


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


def row_of(record, extra):
    spec, row = record["spec"], dict(record["row"])
    pos = spec["position"]
    row["placement"] = spec["placement"] + ("" if pos is None else f"-{pos}")
    return [row.get(c, "") for c in st.TABLE_COLUMNS + extra]


def markdown(study_name, records, extra, metrics):
    header = [h for h, _ in MARKDOWN] + extra + [LABELS.get(m, m) for m in metrics] + \
        ["status"]
    lines = [f"# Study {study_name}: results\n",
             "Every column is in results.csv; exit codes and seconds in cases.csv; "
             "metrics: docs/metrics.md.\n",
             "| " + " | ".join(header) + " |",
             "|" + "|".join("---" if i < 4 + len(extra) else "---:"
                            for i in range(len(header) - 1)) + "|---|"]
    ok = 0
    for r in records:
        row = dict(r["row"])
        row["placement"] = r["spec"]["placement"] + \
            ("" if r["spec"]["position"] is None else f"-{r['spec']['position']}")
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
    return {"path": os.path.relpath(path, root) if path.startswith(root) else path,
            "sha256": st.sha256(path), "bytes": os.path.getsize(path)}


def manifest(args, records, study_text):
    root = os.path.abspath(args.root)
    inputs = {}
    for r in records:
        for role in ("patch", "base", "refs", "source_patch", "source_base"):
            p = r["spec"].get("files", {}).get(role)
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


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--study", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--blend", required=True)
    ap.add_argument("--root", required=True)
    ap.add_argument("--name", required=True)
    ap.add_argument("--metrics", required=True, help="comma-separated")
    ap.add_argument("--snakemake-version", required=True)
    ap.add_argument("records", nargs="+")
    args = ap.parse_args()
    records = []
    for path in args.records:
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
    with open(args.study) as f:
        study_text = f.read()
    st.write_atomic(os.path.join(args.out, "manifest.json"),
                    json.dumps(manifest(args, records, study_text), indent=1, sort_keys=True)
                    + "\n")


if __name__ == "__main__":
    main()
