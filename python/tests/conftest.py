"""Fixtures of the Python module's tests.

ctest runs them with PYTHONPATH at the built module, BLEND_CLI at the blend
program (the C++ results every stage is compared with) and BLEND_DATA at the
real meshes; run by hand from the repository root they find build/.
"""
import json
import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


def _cli():
    path = os.environ.get("BLEND_CLI") or str(ROOT / "build" / "experiments" / "blend")
    if not pathlib.Path(path).is_file():
        pytest.fail(f"the blend program is not at {path} (set BLEND_CLI)")
    return path


@pytest.fixture(scope="session")
def blend():
    """Runs the blend program; returns its stdout. Fails on a non-zero exit."""
    exe = _cli()

    def run(*args, expect=0):
        env = dict(os.environ)
        r = subprocess.run([exe, "-q", *map(str, args)], capture_output=True, text=True, env=env)
        assert r.returncode == expect, f"blend {' '.join(map(str, args))}: {r.stderr}"
        return r.stdout

    return run


@pytest.fixture(scope="session")
def demo(blend, tmp_path_factory):
    """The demo's inputs (a blade and a bump patch near its leading edge)."""
    out = tmp_path_factory.mktemp("demo")
    blend("demo", "-o", out, "--no-scratch")
    return out


def data_file(name):
    """A real mesh of the shared data, or a skip when it is absent."""
    for folder in (os.environ.get("BLEND_DATA"), ROOT.parent / "shared" / "data"):
        if folder and (pathlib.Path(folder) / name).is_file():
            return pathlib.Path(folder) / name
    pytest.skip(f"{name} not found (set BLEND_DATA)")


def read_json(path):
    with open(path) as f:
        return json.load(f)
