"""One study case: runs the blend program and writes the case's record.

    run_case.py --spec SPEC.json --blend BLEND --work DIR --out CASE.json
                [--patch MESH --base MESH [--refs FILE]] [--threads N] [--timeout S]

SPEC.json: the case's spec (the workflow writes it to OUT/specs/ID.json),
or a case record, whose "spec" it takes.

A transfer case runs `blend transfer --report` and turns the report into a
row of the results table; a scene case runs `blend figures --only
table_results --case BASE/PATCH/METHOD/SPLIT` and takes its row as it is.
The record (CASE.json: the row, exit code, message, command, seconds and
the report's per-stage seconds) is written atomically, and a failed transfer
is a record too: this script exits 0 unless it cannot run at all, so one
failed case never stops a study (a blend command stopped by SIGINT, SIGTERM
or SIGHUP, from outside, leaves no record and fails the job, which runs
again). A blend command still running after the
timeout is killed and its case is a row "failed (timeout after S s)", exit
code 124.
"""

import argparse
import csv
import json
import math
import os
import signal
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import study as st  # noqa: E402


def fmt(v):
    """A number as the results table writes it (experiments/figures.cpp fmt)."""
    if v is None:
        return "nan"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if math.isnan(v):
        return "nan"
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    if v == 0.0:
        return "0"
    return "%.6g" % v


def report_row(spec, report, patch_vertices, base_vertices):
    """The results-table cells of a transfer report. arap_energy_per_area
    and the height errors need the generator's ground truth and the
    figures' energy, which a transfer report does not have: empty."""
    m = report.get("metrics", {})
    d = report["diagnostics"]
    rec = d["reconstruct"]
    seg = d["segmentation"]
    stretch = m.get("stretch", {})
    base_dist = m.get("base_distance", {})
    row = {c: "" for c in st.TABLE_COLUMNS}
    row.update(base=spec["base"], patch=spec["patch"], method=spec["method"],
               split=report["options"]["segment"]["split"], status="ok",
               patch_vertices=str(patch_vertices), base_vertices=str(base_vertices),
               feature_vertices=fmt(seg["feature_vertices"]),
               converged=fmt(rec["converged"]), iterations=fmt(rec["iterations"]),
               flipped_faces=fmt(rec["flipped_faces"]))
    if "error" in m:
        row["status"] = "ok (metrics: " + m["error"] + ")"
        return row
    row.update(feature_components=fmt(len(m.get("components", []))),
               tilt_change_max_deg=fmt(m.get("tilt_change_max_deg")),
               tilt_change_mean_deg=fmt(m.get("tilt_change_mean_deg")),
               shape_rms=fmt(m.get("shape_rms")), shape_max=fmt(m.get("shape_max")),
               rigid_residual_max=fmt(m.get("rigid_residual_max")),
               rigid_residual_mean=fmt(m.get("rigid_residual_mean")),
               support_flipped_faces=fmt(stretch.get("flipped_faces")),
               base_distance_rms_rel=fmt(base_dist.get("rms_relative")),
               base_distance_max_rel=fmt(base_dist.get("max_relative")))
    for name, key in (("edge_ratio", "edge_ratio"), ("area_ratio", "area_ratio")):
        q = stretch.get(key, [])
        if len(q) == 5:
            row[name + "_p05"], row[name + "_p95"] = fmt(q[1]), fmt(q[3])
    return row


def last_error(stderr, rc):
    lines = [l for l in stderr.strip().splitlines() if l.strip()]
    errors = [l for l in lines if l.startswith("blend: ")]
    text = (errors or lines or [f"exit code {rc}"])[-1]
    return text[len("blend: "):] if text.startswith("blend: ") else text


# The exit code of a command stopped at its timeout (as timeout(1) gives).
TIMEOUT_EXIT = 124


def timeout_text(seconds):
    return f"timeout after {seconds:g} s"


def run_command(cmd, timeout):
    """subprocess.run of cmd (output captured), killed after timeout seconds
    (None: no limit): a CompletedProcess whose timed_out says whether it was
    (exit code TIMEOUT_EXIT then)."""
    try:
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
        r.timed_out = False
    except subprocess.TimeoutExpired as e:
        def text(b):
            return b.decode(errors="replace") if isinstance(b, bytes) else (b or "")
        r = subprocess.CompletedProcess(cmd, TIMEOUT_EXIT, text(e.stdout),
                                        text(e.stderr) + "\n" + timeout_text(timeout) + "\n")
        r.timed_out = True
    return r


def exit_if_stopped(r):
    """Exits (code 1) when the command was stopped from outside (SIGINT,
    SIGTERM, SIGHUP: Ctrl-C, a cancelled job): that is no outcome of the
    case, so the job writes nothing, fails and runs again."""
    if -r.returncode in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        raise SystemExit(f"{r.args[0]} stopped by {signal.Signals(-r.returncode).name}; "
                         "nothing written")


def run(cmd, log_path, timeout=None):
    t0 = time.monotonic()
    r = run_command(cmd, timeout)
    seconds = time.monotonic() - t0
    st.write_atomic(log_path, "$ " + " ".join(cmd) + "\n" + r.stdout + r.stderr)
    return r, seconds


def scene_case(spec, args):
    split = spec["options"].get("segment.split", "whole")
    cmd = [args.blend, "figures", "--only", "table_results", "--case",
           f"{spec['base']}/{spec['patch']}/{spec['method']}/{split}",
           "--out", os.path.join(args.work, "figures"), "--threads", str(args.threads),
           "--data", spec["data_root"]]
    if spec.get("quick"):
        cmd.append("--quick")
    r, seconds = run(cmd, os.path.join(args.work, "log.txt"), args.timeout)
    row = None
    if r.returncode == 0:
        with open(os.path.join(args.work, "figures", "table_results", "results.csv"),
                  newline="") as f:
            rows = list(csv.reader(f))
        if rows[0] != st.TABLE_COLUMNS or len(rows) != 2:
            raise SystemExit("run_case: blend figures wrote an unexpected table")
        row = dict(zip(rows[0], rows[1]))
    return cmd, r, seconds, row, {}


def transfer_case(spec, args):
    options = os.path.join(args.work, "options.json")
    st.write_atomic(options, json.dumps(st.option_patch(spec["options"]), sort_keys=True) + "\n")
    report = os.path.join(args.work, "report.json")
    if os.path.exists(report):
        os.unlink(report)
    cmd = [args.blend, "transfer", "--patch", args.patch, "--base", args.base,
           "--out", os.path.join(args.work, "blended.ply"), "--report", report,
           "--method", spec["method"], "--options", options, "--threads", str(args.threads)]
    if args.refs:
        cmd += ["--refs", args.refs]
    r, seconds = run(cmd, os.path.join(args.work, "log.txt"), args.timeout)
    row, stages = None, {}
    if r.returncode == 0:
        with open(report) as f:
            rep = json.load(f)
        row = report_row(spec, rep, st.count_vertices(args.patch), st.count_vertices(args.base))
        stages = stage_seconds(rep.get("seconds", {}))
    return cmd, r, seconds, row, stages


def stage_seconds(seconds, prefix=""):
    """The report's "seconds" as {stage: seconds}, nested stages as
    "stage.part"."""
    out = {}
    if isinstance(seconds, (int, float)) and not isinstance(seconds, bool):
        return {prefix or "total": float(seconds)}
    if isinstance(seconds, dict):
        for k, v in seconds.items():
            out.update(stage_seconds(v, f"{prefix}.{k}" if prefix else k))
    return out


def failed_input(status_files):
    """The first prepared input whose command failed, or None."""
    for path in status_files:
        with open(path) as f:
            status = json.load(f)
        if status["exit_code"] != 0:
            return status
    return None


def parse_args():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--spec", required=True, help="the case: a JSON file (a spec or a record)")
    ap.add_argument("--blend", required=True)
    ap.add_argument("--work", required=True, help="the case's directory")
    ap.add_argument("--out", required=True, help="the case's record (JSON)")
    ap.add_argument("--patch")
    ap.add_argument("--base")
    ap.add_argument("--refs")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--timeout", type=float, help="seconds the blend command may run")
    ap.add_argument("--inputs", nargs="*", default=[],
                    help="status files of the prepared inputs (prepare.py)")
    args = ap.parse_args()
    with open(args.spec) as f:
        spec = json.load(f)
    args.spec = spec.get("spec", spec)
    return args


def main(args):
    spec = args.spec
    os.makedirs(args.work, exist_ok=True)
    failed = failed_input(args.inputs)
    stages, timed_out = {}, False
    if failed:
        cmd, rc, seconds, row = failed["command"], failed["exit_code"], 0.0, None
        message = "preparing " + os.path.basename(failed["mesh"]) + ": " + failed["message"]
    else:
        cmd, r, seconds, row, stages = (scene_case if spec["scene"] else transfer_case)(spec, args)
        exit_if_stopped(r)
        rc, timed_out = r.returncode, r.timed_out
        message = timeout_text(args.timeout) if timed_out else \
            "" if rc == 0 else last_error(r.stderr, rc)
    if row is None:
        row = {c: "" for c in st.TABLE_COLUMNS}
        row.update(base=spec["base"], patch=spec["patch"], method=spec["method"],
                   split=spec["options"].get("segment.split", "whole"),
                   status=f"failed ({message})" if not failed and timed_out
                   else f"failed (exit {rc}): {message}")
    for k in spec["option_columns"]:
        row[k] = json.dumps(spec["options"][k]) if not isinstance(spec["options"][k], str) \
            else spec["options"][k]
    record = {"id": spec["id"], "spec": spec, "command": cmd, "exit_code": rc,
              "message": message, "seconds": round(seconds, 3), "stage_seconds": stages,
              "row": row}
    st.write_atomic(args.out, json.dumps(record, indent=1, sort_keys=True) + "\n")


if __name__ == "__main__":
    main(parse_args())
