"""The study workflow (experiments/workflow/Snakefile, docs/studies.md) run by
Snakemake on tiny studies: failure rows and identical tables, a malformed
study stopped before any job, a resumed study running only what is missing,
the generic cluster submission through a stand-in submit script, and rows
of `blend figures`' results table reproduced byte for byte.

Needs snakemake and the blend program ($BLEND_CLI)."""

import base64
import collections
import os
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
    assert len(rows) == 8
    failed = [r for r in rows if "too-large" in r]
    assert len(failed) == 4 and all("failed (exit 4)" in r and "does not fit" in r for r in failed)
    assert all(",ok," in r for r in rows if "too-large" not in r)
    cases = read(os.path.join(tiny_reference, "cases.csv")).decode()
    assert cases.count(",4,") == 4
    for name in ("results.md", "manifest.json", "plots/shape_rms.png", "plots/success.png"):
        assert os.path.getsize(os.path.join(tiny_reference, name)) > 0
    # The same study again, elsewhere: the same table, byte for byte.
    snakemake(str(tmp_path), TINY)
    assert read(os.path.join(out_dir(str(tmp_path), "tiny"), "results.csv")) == \
        read(os.path.join(tiny_reference, "results.csv"))
    import json
    m = json.loads(read(os.path.join(tiny_reference, "manifest.json")))
    assert m["versions"]["blend"] and m["versions"]["snakemake"] and m["versions"]["python"]
    assert m["git"]["commit"]
    assert all(len(i["sha256"]) == 64 for i in m["inputs"]) and len(m["inputs"]) == 3
    assert [c["options"] for c in m["cases"][:2]] == [{"segment.threshold": 0.3}] * 2


@pytest.mark.parametrize("edit,key", [
    ("methodz: [arap]\n", "'methodz'"),
    ("", "patches[0].generate.resolutoin"),
    ("", "options.segment.thresholdx"),
])
def test_malformed_study_fails_before_any_job(tmp_path, edit, key):
    text = SMALL + edit
    if key.startswith("patches"):
        text = text.replace("resolution: 17", "resolutoin: 17")
    if key.startswith("options"):
        text += "options:\n  segment.thresholdx: [0.3]\n"
    r = snakemake(str(tmp_path), write(tmp_path / "bad.yaml", text), check=False)
    assert r.returncode != 0
    assert key in r.stderr + r.stdout
    assert not os.path.exists(tmp_path / "out")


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
    p = subprocess.Popen(cmd, cwd=cwd, env=env(), stdout=subprocess.DEVNULL,
                         stderr=subprocess.DEVNULL, start_new_session=True)

    def done():
        if not os.path.isdir(cases):
            return {}
        return {c: os.stat(os.path.join(cases, c, "case.json")).st_mtime_ns
                for c in os.listdir(cases) if os.path.exists(os.path.join(cases, c, "case.json"))}

    deadline = time.monotonic() + 120
    while len(done()) < 3 and p.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    os.killpg(p.pid, signal.SIGKILL)  # the study dies half-way, as on a crash
    p.wait()
    # Cases whose job was still running (its record written, Snakemake not
    # yet told) are incomplete and run again; the finished ones must not.
    running = incomplete_outputs(cwd)
    before = {c: t for c, t in done().items()
              if os.path.join(out_dir(cwd, "tiny"), "cases", c, "case.json") not in running}
    assert 2 <= len(before) < 8, f"killed after {len(before)} of 8 cases"
    # A killed Snakemake leaves its lock: unlock, then start the study again.
    snakemake(cwd, TINY, "--unlock")
    snakemake(cwd, TINY, "--rerun-incomplete")
    after = done()
    assert len(after) == 8
    assert {c: after[c] for c in before} == before  # finished cases did not run again
    assert len([c for c in after if c not in before]) == 8 - len(before)
    assert read(os.path.join(out_dir(cwd, "tiny"), "results.csv")) == \
        read(os.path.join(tiny_reference, "results.csv"))


def test_cluster_submission_through_a_stand_in(tmp_path):
    cwd = str(tmp_path)
    log = str(tmp_path / "submitted.log")
    study = write(tmp_path / "small.yaml", SMALL)
    submit = os.path.join(HERE, "stand_in_submit.sh") + " " + log
    # CI=true: Snakemake 7 polls cluster jobs every second instead of every 10.
    snakemake(cwd, study, "--cluster", submit, "--jobs", "2", "--latency-wait", "30",
              environment=env(CI="true"), timeout=240)
    with open(log) as f:
        rules = collections.Counter(line.split()[0] for line in f)
    # Every job but the local 'all' went through the submitter: the two
    # inputs, the two cases, the table and the plots.
    assert rules == {"prepare_patch": 1, "prepare_base": 1, "case": 2, "collect": 1, "plot": 1}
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
        bases:
          - name: sphere
            generate: {{kind: sphere, subdivisions: 3}}
        placements:
          - name: random
            random: {{positions: 2, seed: 3, size: 0.25}}
            patches: [disk]
          - name: at
            vertex: {{vertex: 7, size: 0.3}}
            patches: [bumps]
        methods: [arap]
        """)
    snakemake(cwd, study)
    out = out_dir(cwd, "placed")
    lines = read(os.path.join(out, "results.csv")).decode().splitlines()
    assert lines[0].endswith(",placement")
    assert [l.split(",")[1] + "/" + l.split(",")[-1] for l in lines[1:]] == \
        ["bumps/at", "disk/random-0", "disk/random-1"]
    import json
    infos = [json.loads(read(os.path.join(out, "inputs", "placed", f"disk__sphere__random-{k}.ply"
                                          ".info.json"))) for k in (0, 1)]
    assert infos[0]["placement"]["base_vertex"] != infos[1]["placement"]["base_vertex"]
    assert json.loads(read(os.path.join(out, "inputs", "patches", "disk.ply.info.json"))
                      )["cut"]["rings"] == 6


def test_real_data_robustness_cases(tmp_path):
    root = data_root()
    if root is None:
        pytest.skip("no beast.obj in $BLEND_DATA or ../shared/data")
    cwd = str(tmp_path)
    study = write(tmp_path / "real.yaml", f"""\
        study: real
        data_root: {root}
        patches:
          - name: beast
            disk: {{file: beast.obj, center: relief, radius: 0.08}}
        bases:
          - {{name: fandisk, file: fandisk.obj}}
        placements:
          - name: random
            random: {{positions: 2, seed: 1, size: 0.2}}
        methods: [arap]
        """)
    snakemake(cwd, study)
    lines = read(os.path.join(out_dir(cwd, "real"), "results.csv")).decode().splitlines()
    assert len(lines) == 3
    # Every case is a row: a transfer or a failure with its exit code.
    assert all(",ok," in l or "failed (exit " in l for l in lines[1:])
