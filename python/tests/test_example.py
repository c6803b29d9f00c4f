"""The method comparison of examples/python/compare_methods.py on its generated cases."""
import importlib.util

import pytest

from conftest import ROOT


@pytest.fixture(scope="module")
def example():
    spec = importlib.util.spec_from_file_location(
        "compare_methods", ROOT / "examples" / "python" / "compare_methods.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_arap_keeps_features_better_than_biharmonic(example, tmp_path):
    rows = example.compare(example.generated_cases(), ["arap", "biharmonic"])
    cases = {r["case"] for r in rows}
    assert len(cases) == 2 and len(rows) == 4
    for case in cases:
        arap, bih = (next(r for r in rows if r["case"] == case and r["method"] == m)
                     for m in ("arap", "biharmonic"))
        # docs/metrics.md: ARAP holds the feature rigid on the curved base, the
        # biharmonic deformation bends it with the base.
        assert arap["shape_rms"] < 0.5 * bih["shape_rms"], case
        assert arap["tilt_change_max"] < bih["tilt_change_max"], case
    example.plot(rows, ["arap", "biharmonic"], tmp_path / "fig.png")
    assert (tmp_path / "fig.png").stat().st_size > 10000
