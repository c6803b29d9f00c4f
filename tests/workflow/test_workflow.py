"""The study workflow (experiments/workflow/Snakefile, docs/studies.md) run by
Snakemake on tiny studies: failure rows (failed transfers, failed inputs,
timeouts) and identical tables, a malformed study stopped before any job, the
memory estimates' vertex counts against generated meshes, a resumed study running only what is missing, the shipped slurm-sbatch profile
through local stand-ins for sbatch, sacct and scancel, and rows of `blend
figures`' results table reproduced byte for byte.

Needs snakemake and the blend program ($BLEND_CLI). A test that lacks its
data skips; with $WORKFLOW_SKIP_RETURN_CODE set (ctest's SKIP_RETURN_CODE)
it ends the session with that exit code instead, so that ctest reports the
test as skipped."""

import base64
import collections
import csv
import json
import math
import os
import re
import signal
import subprocess
import sys
import textwrap
import time

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", ".."))
SNAKEFILE = os.path.join(ROOT, "experiments", "workflow", "Snakefile")
TINY = os.path.join(HERE, "tiny.yaml")
PROFILE = os.path.join(ROOT, "experiments", "workflow", "profiles", "slurm-sbatch")
STAND_INS = os.path.join(HERE, "slurm")  # sbatch, sacct, scancel
BLEND = os.environ.get("BLEND_CLI", os.path.join(ROOT, "build", "experiments", "blend"))
sys.path.insert(0, os.path.join(ROOT, "experiments", "workflow"))
import study as st  # noqa: E402

# 1 patch x 1 base x 2 methods: 2 cases.
SMALL = """\
study: small
patches:
  - name: bump
    generate: {kind: bump, resolution: 17, count: 1, size: 0.5}
bases:
  - name: plane
    generate: {kind: plane, resolution: 21}
methods: [arap, biharmonic]
metrics: [shape_rms]
"""


def env(**extra):
    return dict(os.environ, BLEND=BLEND, PYTHONDONTWRITEBYTECODE="1", **extra)


def snakemake(cwd, study, *extra, check=True, environment=None, **kw):
    cmd = ["snakemake", "-s", SNAKEFILE, "--configfile", study, "--cores", "2", "-q",
           "--nocolor"] + list(extra)
    r = subprocess.run(cmd, cwd=cwd, env=environment or env(), capture_output=True, text=True,
                       **kw)
    if check and r.returncode != 0:
        raise AssertionError(f"snakemake failed ({r.returncode}):\n{r.stdout}\n{r.stderr}")
    return r


def write(path, text):
    with open(path, "w") as f:
        f.write(textwrap.dedent(text))
    return str(path)


def read(path):
    with open(path, "rb") as f:
        return f.read()


def out_dir(cwd, name):
    return os.path.join(cwd, "out", "studies", name)


def skip(reason):
    code = os.environ.get("WORKFLOW_SKIP_RETURN_CODE")
    if code:
        pytest.exit(reason, returncode=int(code))
    pytest.skip(reason)


@pytest.fixture(scope="module")
def tiny_reference(tmp_path_factory):
    """The tiny study run once, uninterrupted."""
    cwd = str(tmp_path_factory.mktemp("reference"))
    snakemake(cwd, TINY)
    return out_dir(cwd, "tiny")


def test_failed_cases_are_rows_and_tables_repeat(tiny_reference, tmp_path):
    lines = read(os.path.join(tiny_reference, "results.csv")).decode().splitlines()
    assert lines[0] == ",".join(st.TABLE_COLUMNS + ["segment.threshold"])
    rows = lines[1:]
    assert len(rows) == 12
    failed = [r for r in rows if "too-large" in r]
    assert len(failed) == 4 and all("failed (exit 4)" in r and "does not fit" in r for r in failed)
    # The input that could not be made: its cases are rows, the study went on.
    unmade = [r for r in rows if "too-curved" in r]
    assert len(unmade) == 4 and all("failed (exit 3): preparing too-curved.ply: " in r
                                    for r in unmade), unmade
    assert all(",ok," in r for r in rows if "too-large" not in r and "too-curved" not in r)
    cases = read(os.path.join(tiny_reference, "cases.csv")).decode()
    assert cases.count(",4,") == 4 and cases.count(",3,") == 4
    for name in ("results.md", "manifest.json", "timings.csv", "plots/shape_rms.png",
                 "plots/success.png", "plots/timings.png"):
        assert os.path.getsize(os.path.join(tiny_reference, name)) > 0
    timings = read(os.path.join(tiny_reference, "timings.csv")).decode().splitlines()
    assert timings[0].startswith("base,patch,method,status,seconds,") and "fit" in timings[0]
    assert len(timings) == 13
    # The same study again, elsewhere: the same table, byte for byte.
    snakemake(str(tmp_path), TINY)
    assert read(os.path.join(out_dir(str(tmp_path), "tiny"), "results.csv")) == \
        read(os.path.join(tiny_reference, "results.csv"))
    m = json.loads(read(os.path.join(tiny_reference, "manifest.json")))
    assert m["versions"]["blend"] and m["versions"]["snakemake"] and m["versions"]["python"]
    assert m["git"]["commit"]
    made = [i for i in m["inputs"] if not i.get("missing")]
    assert len(made) == 3 and all(len(i["sha256"]) == 64 for i in made)
    assert [i["path"] for i in m["inputs"] if i.get("missing")] == \
        ["out/studies/tiny/inputs/patches/too-curved.ply"]
    assert [c["options"] for c in m["cases"][:2]] == [{"segment.threshold": 0.3}] * 2
    assert m["succeeded"] == 4 and m["cases_total"] == 12


def test_failed_cases_at_their_timeout(tmp_path):
    # A timeout no transfer can meet: every case is a timeout row, exit 0.
    study = write(tmp_path / "slow.yaml", SMALL + "resources: {timeout_s: 0.01}\n")
    snakemake(str(tmp_path), study)
    out = out_dir(str(tmp_path), "small")
    rows = read(os.path.join(out, "results.csv")).decode().splitlines()[1:]
    assert len(rows) == 2 and all(",failed (timeout after 0.01 s)," in r for r in rows), rows
    cases = read(os.path.join(out, "cases.csv")).decode().splitlines()[1:]
    assert all(",124," in c and c.endswith(",timeout after 0.01 s") for c in cases), cases


@pytest.mark.parametrize("old,new,key", [
    ("metrics:", "methodz: [arap]\nmetrics:", "'methodz'"),
    ("resolution: 17", "resolutoin: 17", "'patches[0].generate.resolutoin'"),
    ("metrics:", "options:\n  segment.thresholdx: [0.3]\nmetrics:", "'options.segment.thresholdx'"),
    ("[arap, biharmonic]", "[arap, arapp]", "'methods[1]'"),
    ("size: 0.5}", "size: 0.5}\n    repair: true", "'patches[0].repair'"),
])
def test_malformed_study_fails_before_any_job(tmp_path, old, new, key):
    assert old in SMALL
    r = snakemake(str(tmp_path), write(tmp_path / "bad.yaml", SMALL.replace(old, new, 1)),
                  check=False)
    # One line naming the key, exit code 3, nothing run.
    assert r.returncode == 3, r.stderr
    lines = (r.stdout + r.stderr).strip().splitlines()
    assert len(lines) == 1 and f"study key {key}: " in lines[0], lines
    assert not os.path.exists(tmp_path / "out")


@pytest.mark.parametrize("kind,params", [
    ("sphere", {"subdivisions": 6}), ("sphere", {}), ("blade", {}), ("blade", {"resolution": 33}),
    ("cylinder", {}), ("cylinder", {"resolution": 20, "capped": True}), ("plane", {}),
    ("bump", {}), ("noise", {"resolution": 17, "shape": "disk"}),
])
def test_estimates_match_generated_meshes(tmp_path, kind, params):
    # The memory estimates' vertex counts are the generators' own.
    out = str(tmp_path / "mesh.ply")
    cmd = [BLEND, "--quiet", "generate", kind, "--out", out]
    for k, v in params.items():
        cmd += ["--" + k] + ([] if v is True else [str(v)])
    subprocess.run(cmd, check=True)
    assert st.count_vertices(out) == st.generated_vertices(kind, params)


def incomplete_outputs(cwd):
    """Absolute paths of the outputs Snakemake marked incomplete: the jobs
    that were running when it stopped (.snakemake/incomplete holds one file
    per output, its path in URL-safe base64, long names split into folders
    starting with '@')."""
    top = os.path.join(cwd, ".snakemake", "incomplete")
    found = set()
    for d, _, files in os.walk(top):
        for f in files:
            rel = os.path.relpath(os.path.join(d, f), top)
            if rel == "migration_underway":
                continue
            name = "".join(part.lstrip("@") for part in rel.split(os.sep))
            try:
                path = base64.urlsafe_b64decode(name).decode()
            except ValueError:
                continue
            found.add(os.path.normpath(os.path.join(cwd, path)))
    return found


def test_resume_runs_only_missing_cases(tiny_reference, tmp_path):
    cwd = str(tmp_path)
    cases = os.path.join(out_dir(cwd, "tiny"), "cases")
    cmd = ["snakemake", "-s", SNAKEFILE, "--configfile", TINY, "--cores", "1", "-q"]

    def done():
        if not os.path.isdir(cases):
            return {}
        return {c: os.stat(os.path.join(cases, c, "case.json")).st_mtime_ns
                for c in os.listdir(cases) if os.path.exists(os.path.join(cases, c, "case.json"))}

    def stop(extra, count, sig):
        """Runs the study until `count` cases have records, then sends sig
        to Snakemake and its jobs; the cases that finished (records of jobs
        that were still running, Snakemake not yet told, are incomplete and
        run again)."""
        p = subprocess.Popen(cmd + extra, cwd=cwd, env=env(), stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL, start_new_session=True)
        deadline = time.monotonic() + 120
        while len(done()) < count and p.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        os.killpg(p.pid, sig)
        p.wait(timeout=60)
        running = incomplete_outputs(cwd)
        return {c: t for c, t in done().items() if os.path.join(cases, c, "case.json") not in running}

    # Ctrl-C in the study's terminal (SIGINT to Snakemake and its jobs):
    # Snakemake stops and removes its lock.
    first = stop([], 3, signal.SIGINT)
    assert 2 <= len(first) < 12, f"stopped after {len(first)} of 12 cases"
    # The command again, then a crash (SIGKILL) a few cases later.
    second = stop(["--rerun-incomplete"], len(first) + 3, signal.SIGKILL)
    assert {c: second[c] for c in first} == first  # finished cases did not run again
    assert len(first) < len(second) < 12, f"killed after {len(second)} of 12 cases"
    # A killed Snakemake leaves its lock: unlock, then start the study again.
    snakemake(cwd, TINY, "--unlock")
    snakemake(cwd, TINY, "--rerun-incomplete")
    after = done()
    assert len(after) == 12
    assert {c: after[c] for c in second} == second
    assert read(os.path.join(out_dir(cwd, "tiny"), "results.csv")) == \
        read(os.path.join(tiny_reference, "results.csv"))


def test_cluster_submission_through_the_shipped_profile(tmp_path):
    cwd = str(tmp_path)
    slurm = str(tmp_path / "slurm")
    study = write(tmp_path / "small.yaml", SMALL)
    # The profile as users run it, with the stand-ins first on PATH. CI=true:
    # Snakemake 7 polls cluster jobs every second instead of every 10.
    environment = env(CI="true", STAND_IN_SLURM=slurm,
                      PATH=STAND_INS + os.pathsep + os.environ["PATH"])
    snakemake(cwd, study, "--profile", PROFILE, "--jobs", "2", environment=environment,
              timeout=240)
    with open(os.path.join(slurm, "submitted.log")) as f:
        submitted = [line.split(" ", 2) for line in f]
    # Every job but the local 'all' went through sbatch: the two inputs, the
    # two cases, the table and the plots, each with its rule's resources.
    assert collections.Counter(rule for _, rule, _ in submitted) == \
        {"prepare_patch": 1, "prepare_base": 1, "case": 2, "collect": 1, "plot": 1}
    for job, rule, args in submitted:
        assert re.search(rf"--job-name=blend-{rule} --cpus-per-task=1 --mem=\d+ --time=30 ", args)
        assert os.path.isfile(os.path.join(cwd, "slurm-logs", f"{job}.out"))
    # Their states came from the profile's sacct-based status command.
    with open(os.path.join(slurm, "sacct.log")) as f:
        assert {line.strip() for line in f} == {job for job, _, _ in submitted}
    lines = read(os.path.join(out_dir(cwd, "small"), "results.csv")).decode().splitlines()
    assert len(lines) == 3 and all(",ok," in l for l in lines[1:])


def test_figures_rows_byte_for_byte(tmp_path):
    cwd = str(tmp_path)
    study = write(tmp_path / "rows.yaml", """\
        study: rows
        scenes: {quick: true}
        patches: [{name: bumps, scene: bumps}]
        bases: [{name: plane, scene: plane}]
        methods: [arap]
        options: {segment.split: [whole, paper]}
        """)
    snakemake(cwd, study)
    figs = str(tmp_path / "figs")
    cmd = [BLEND, "--quiet", "figures", "--quick", "--only", "table_results", "--out", figs]
    for split in ("whole", "paper"):
        cmd += ["--case", f"plane/bumps/arap/{split}"]
    subprocess.run(cmd, check=True, capture_output=True)
    expected = read(os.path.join(figs, "table_results", "results.csv"))
    assert expected.count(b"\n") == 3
    assert read(os.path.join(out_dir(cwd, "rows"), "results.csv")) == expected


def test_figures_rows_read_their_data_file(tmp_path):
    # fandisk's scene cases read data_root/fandisk.obj: with the file it is
    # an input of their jobs (a changed file reruns them); without it the
    # study warns and its rows are blend figures' "skipped" rows. Dry runs:
    # the jobs and their inputs only.
    data = tmp_path / "data"
    data.mkdir()
    text = """\
        study: rows
        data_root: {data}
        patches: [{{name: bumps, scene: bumps}}]
        bases: [{{name: fandisk, scene: fandisk}}]
        methods: [arap]
        """
    study = write(tmp_path / "rows.yaml", text.format(data=data))
    r = snakemake(str(tmp_path), study, "-n")
    assert f"warning: study rows: no {data}/fandisk.obj: scene fandisk's cases (1) are rows " \
        "'skipped: fandisk.obj not found'" in r.stderr
    (data / "fandisk.obj").write_text("v 0 0 0\n")
    r = subprocess.run(["snakemake", "-s", SNAKEFILE, "--configfile", study, "-n", "--nocolor",
                        "--cores", "1"], cwd=str(tmp_path), env=env(), capture_output=True,
                       text=True, check=True)
    assert "warning" not in r.stderr
    assert re.search(r"rule case:\n\s+input: [^\n]*" + re.escape(f"{data}/fandisk.obj"),
                     r.stdout), r.stdout


def data_root():
    """$BLEND_DATA, else ../shared/data next to the checkout; None when absent."""
    for d in (os.environ.get("BLEND_DATA"), os.path.join(ROOT, "..", "shared", "data")):
        if d and os.path.isfile(os.path.join(d, "beast.obj")):
            return os.path.abspath(d)
    return None


def test_disks_at_random_positions(tmp_path):
    cwd = str(tmp_path)
    source = str(tmp_path / "source.ply")  # a detail source to cut a disk from
    subprocess.run([BLEND, "--quiet", "generate", "noise", "--resolution", "33", "--out", source],
                   check=True)
    study = write(tmp_path / "placed.yaml", f"""\
        study: placed
        patches:
          - name: bumps
            generate: {{kind: bump, resolution: 33, count: 2}}
          - name: disk
            disk: {{file: {source}, center: interior, rings: 6}}
          - name: off-source
            disk: {{file: {source}, center: 999999, rings: 6}}
        bases:
          - name: sphere
            generate: {{kind: sphere, subdivisions: 3}}
        placements:
          - name: random
            random: {{positions: 2, seed: 3, size: 0.25}}
            patches: [disk]
          - name: at
            vertex: {{vertex: 7, size: 0.3}}
            patches: [bumps, off-source]
        methods: [arap]
        """)
    snakemake(cwd, study)
    out = out_dir(cwd, "placed")
    lines = read(os.path.join(out, "results.csv")).decode().splitlines()
    assert lines[0].endswith(",placement")
    assert [l.split(",")[1] + "/" + l.split(",")[-1] for l in lines[1:]] == \
        ["bumps/at", "disk/random-0", "disk/random-1", "off-source/at"]
    # A disk around a vertex the source does not have: the row of its failed
    # input, through the cut and the placement.
    assert f",failed (exit 3): preparing off-source.ply: invalid input: --center 999999 is not " \
        f"a vertex of {source}," in lines[4]
    infos = [json.loads(read(os.path.join(out, "inputs", "placed", f"disk__sphere__random-{k}.ply"
                                          ".info.json"))) for k in (0, 1)]
    assert infos[0]["placement"]["base_vertex"] != infos[1]["placement"]["base_vertex"]
    assert json.loads(read(os.path.join(out, "inputs", "patches", "disk.ply.info.json"))
                      )["cut"]["rings"] == 6


def test_real_data_robustness_cases(tmp_path):
    root = data_root()
    if root is None:
        skip("no beast.obj in $BLEND_DATA or ../shared/data")
    cwd = str(tmp_path)
    # beast's relief disk succeeds at every position of the placement sweep
    # (docs/performance.md); a disk of the flat alligator has no detail.
    study = write(tmp_path / "real.yaml", f"""\
        study: real
        data_root: {root}
        patches:
          - name: beast
            disk: {{file: beast.obj, center: relief, radius: 0.08}}
          - name: alligator
            disk: {{file: alligator.obj, center: interior, radius: 0.08}}
        bases:
          - {{name: fandisk, file: fandisk.obj}}
        placements:
          - name: random
            random: {{positions: 2, seed: 1, size: 0.2}}
            patches: [beast]
          - name: at
            vertex: {{vertex: 100, size: 0.2}}
            patches: [alligator]
        methods: [arap]
        metrics: [shape_rms, rigid_residual_max, base_distance_max_rel]
        """)
    snakemake(cwd, study)
    out = out_dir(cwd, "real")
    with open(os.path.join(out, "results.csv"), newline="") as f:
        rows = list(csv.DictReader(f))
    assert [(r["patch"], r["placement"], r["status"][:2]) for r in rows] == \
        [("beast", "random-0", "ok"), ("beast", "random-1", "ok"), ("alligator", "at", "fa")]
    assert rows[2]["status"].startswith("failed (exit 3): invalid input: segment: ") and \
        "no detail" in rows[2]["status"], rows[2]["status"]
    for r in rows[:2]:
        for m in ("shape_rms", "rigid_residual_max", "base_distance_max_rel"):
            assert math.isfinite(float(r[m])), (m, r[m])
        assert int(r["patch_vertices"]) > 100 and int(r["base_vertices"]) == 6475
    m = json.loads(read(os.path.join(out, "manifest.json")))
    assert m["succeeded"] == 2 and m["cases_total"] == 3
    assert {os.path.basename(i["path"]) for i in m["inputs"] if i.get("sha256")} >= \
        {"beast.obj", "alligator.obj", "fandisk.obj"}
