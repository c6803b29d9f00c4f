"""Every stage through Python equals the blend program's result on the same inputs, bit for bit."""
import json

import numpy as np
import pytest

import libblend
from conftest import data_file, read_json


@pytest.fixture(scope="module")
def demo_meshes(demo):
    return libblend.read_mesh(demo / "patch.ply"), libblend.read_mesh(demo / "base.ply")


GENERATORS = [
    ("bump", ["-r", 33, "--count", 2, "--amplitude", 0.04, "--feature-size", 0.06, "--seed", 5],
     dict(count=2, amplitude=0.04, sigma=0.06, patch={"resolution": 33, "seed": 5})),
    ("scratch", ["-r", 41, "--count", 1, "--feature-size", 0.04, "--support", "cylinder"],
     dict(count=1, width=0.04, patch={"resolution": 41, "support": "cylinder"})),
    ("cage", ["-r", 33, "--count", 1, "--amplitude", 0.08, "--shape", "square"],
     dict(count=1, height=0.08, patch={"resolution": 33})),
    ("noise", ["-r", 25, "--feature-size", 0.3, "--support", "sphere"],
     dict(wavelength=0.3, patch={"resolution": 25, "support": "sphere"})),
    ("blade", ["-r", 40], dict(n_around=40, n_span=20)),
    ("cylinder", ["-r", 24, "--capped"], dict(n_around=24, n_along=12, capped=True)),
    ("sphere", ["--subdivisions", 2], dict(subdivisions=2)),
    ("plane", ["-r", 9, "--size", 2], dict(nx=9, ny=9, size_x=2, size_y=2)),
]


@pytest.mark.parametrize("kind, cli, kwargs", GENERATORS, ids=[g[0] for g in GENERATORS])
def test_generate(blend, tmp_path, kind, cli, kwargs):
    out = tmp_path / f"{kind}.ply"
    args = ["generate", kind, "-o", out, *cli]
    if kind in ("bump", "scratch", "cage", "noise"):
        args += ["--truth", tmp_path / "truth.json"]
    blend(*args)
    got = libblend.generate(kind, **kwargs)
    V, F = libblend.read(out)
    gV, gF = got
    assert np.array_equal(V, gV) and np.array_equal(F, gF)
    if kind == "bump":
        truth = read_json(tmp_path / "truth.json")
        assert len(truth["features"]) == len(got.features) == 2
        assert np.array_equal(truth["feature_id"], got.feature_id)


def test_segment(blend, demo, demo_meshes, tmp_path):
    patch, _ = demo_meshes
    blend("segment", "--patch", demo / "patch.ply", "-o", tmp_path / "seg.ply",
          "--report", tmp_path / "seg.json")
    seg = libblend.segment(patch)
    assert np.array_equal(libblend.read_vertex_scalar(tmp_path / "seg.ply", "R"), seg.score)
    report = read_json(tmp_path / "seg.json")
    assert report["segmentation"]["score_quantiles"] == seg.diagnostics["score_quantiles"]
    assert report["segmentation"]["feature_vertices"] == len(seg.feature)
    assert len(seg.feature) > 0 and len(seg.feature) + len(seg.smooth) == patch.n_vertices


def test_thin_plate_and_fit(blend, demo, demo_meshes, tmp_path):
    patch, base = demo_meshes
    blend("thinplate", "--patch", demo / "patch.ply", "-o", tmp_path / "tp.ply")
    tp = libblend.thin_plate(patch, libblend.segment(patch))
    assert np.array_equal(libblend.read(tmp_path / "tp.ply")[0], tp.positions)
    assert np.array_equal(tp.mesh.V, tp.positions)
    blend("fit", "--patch", tmp_path / "tp.ply", "--base", demo / "base.ply", "-o", tmp_path / "fit.ply")
    fit = libblend.fit(tp.mesh, base)
    V, F = libblend.read(tmp_path / "fit.ply")
    assert np.array_equal(V, fit.fitted.V) and np.array_equal(F, fit.fitted.F)
    # A result that holds a mesh stands for it.
    assert np.array_equal(libblend.fit(tp, base).fitted.V, V)
    assert fit.auto_references and len(fit.references) > 0


METHODS = ["arap", "biharmonic", "lattice", "laplacian-coords"]


@pytest.fixture(scope="module")
def cli_transfers(blend, demo, tmp_path_factory):
    out = tmp_path_factory.mktemp("transfers")
    for method in METHODS:
        blend("transfer", "--patch", demo / "patch.ply", "--base", demo / "base.ply",
              "--method", method, "-o", out / f"{method}.ply", "--report", out / f"{method}.json")
    return out


@pytest.mark.parametrize("method", METHODS)
def test_transfer_equals_the_cli(cli_transfers, demo_meshes, method):
    patch, base = demo_meshes
    r = libblend.transfer(patch, base, reconstruct={"method": method})
    V, F = libblend.read(cli_transfers / f"{method}.ply")
    assert np.array_equal(V, r.blended.V)
    assert np.array_equal(F, r.blended.F)
    report = read_json(cli_transfers / f"{method}.json")
    # The report's options are the library's JSON form, as TransferOptions writes it.
    opts = libblend.TransferOptions(reconstruct={"method": method})
    assert report["options"] == json.loads(opts.to_json())
    assert r.reconstruction.method == method


def test_staged_transfer_equals_the_one_call(cli_transfers, demo_meshes):
    patch, base = demo_meshes
    prepared = libblend.prepare_transfer(patch, base)
    for method in METHODS:
        r = libblend.reconstruct(prepared, method)
        V, _ = libblend.read(cli_transfers / f"{method}.ply")
        assert np.array_equal(V, r.blended.V), method
    # The stage on its own inputs gives the same positions.
    r = libblend.reconstruct(prepared.patch, prepared.thin_plate.mesh, prepared.fit.fitted,
                             prepared.segmentation.smooth, segmentation=prepared.segmentation,
                             thin_plate_uv=prepared.fit.patch_uv)
    assert np.array_equal(r.positions, libblend.read(cli_transfers / "arap.ply")[0])


def test_transfer_from_arrays_with_references(blend, demo, demo_meshes, tmp_path):
    patch, base = demo_meshes
    refs = libblend.auto_references(patch, base, k=6)
    assert len(refs) == 6
    libblend.write_references(tmp_path / "refs.json", refs)
    assert libblend.read_references(tmp_path / "refs.json") == refs
    blend("transfer", "--patch", demo / "patch.ply", "--base", demo / "base.ply",
          "--refs", tmp_path / "refs.json", "-o", tmp_path / "out.ply")
    r = libblend.transfer(tuple(patch), tuple(base), references=refs)
    assert np.array_equal(libblend.read(tmp_path / "out.ply")[0], r.blended.V)


@pytest.mark.parametrize("how, cli", [("stitch", ["--merge", "stitch"]),
                                      ("morph", ["--merge", "morph", "--refine", "patch"])])
def test_merge(blend, demo, demo_meshes, tmp_path, how, cli):
    patch, base = demo_meshes
    blend("transfer", "--patch", demo / "patch.ply", "--base", demo / "base.ply", *cli,
          "-o", tmp_path / "merged.ply")
    r = libblend.transfer(patch, base)
    m = libblend.merge(base, r, method=how, refine_to_patch=how == "morph")
    V, F = libblend.read(tmp_path / "merged.ply")
    assert np.array_equal(V, m.mesh.V) and np.array_equal(F, m.mesh.F)
    assert m.mesh.n_vertices > base.n_vertices


def test_quality_and_info(blend, demo):
    for path in [demo / "patch.ply", data_file("fandisk.obj")]:
        cli = json.loads(blend("quality", path, "--json"))
        py = libblend.quality(libblend.read_mesh(path))
        assert {k: cli[k] for k in py} == py
        cli = json.loads(blend("info", path, "--json"))
        py = libblend.info(str(path))
        for key in ("vertices", "faces", "edges", "boundary_loops", "connected_components",
                    "euler_characteristic", "genus", "manifold", "valid", "non_manifold_edges",
                    "degenerate_faces", "isolated_vertices", "bounding_box_diagonal",
                    "mean_edge_length", "surface_area"):
            assert cli[key] == py[key], key


def test_repair_of_a_real_mesh(blend, tmp_path):
    path = data_file("beast.obj")
    blend("repair", path, "--out", tmp_path / "fixed.ply", "--report", tmp_path / "r.json")
    mesh, report = libblend.repair(libblend.read_mesh(path))
    W, G = libblend.read(tmp_path / "fixed.ply")
    assert np.array_equal(W, mesh.V) and np.array_equal(G, mesh.F)
    assert report == read_json(tmp_path / "r.json")["repair"]
    assert libblend.validate(mesh.V, mesh.F)["valid"]


def test_export_and_apply_map(blend, demo, demo_meshes, tmp_path):
    patch, _ = demo_meshes
    blend("export-map", "--patch", demo / "patch.ply", "-o", tmp_path / "m.exr")
    seg = libblend.segment(patch)
    tp = libblend.thin_plate(patch, seg)
    made = libblend.export_map(patch, tp.mesh, mask=seg.is_feature,
                               parameterization={"what": "thin-plate"})
    cli_map = libblend.read_displacement_exr(tmp_path / "m.exr")
    assert (cli_map.width, cli_map.height) == (made.map.width, made.map.height)
    for channel in ("dx", "dy", "dz", "height_channel", "mask"):
        assert np.array_equal(getattr(cli_map, channel), getattr(made.map, channel)), channel
    # The map written by Python reads back as the program's.
    libblend.write_displacement_exr(made.map, tmp_path / "py.exr")
    libblend.write_displacement_exr(tmp_path / "py2.exr", made.map)  # write()'s order works too
    for name in ("py.exr", "py2.exr"):
        again = libblend.read_displacement_exr(tmp_path / name)
        assert np.array_equal(again.dz, cli_map.dz)

    base = libblend.generate("plane", size_x=2, size_y=2, nx=41, ny=41)
    libblend.write(tmp_path / "plane.ply", base)
    centre = 20 * 41 + 20
    blend("apply-map", "--base", tmp_path / "plane.ply", "--map", tmp_path / "m.exr",
          "--at", centre, "--refine", "-o", tmp_path / "applied.ply")
    applied = libblend.apply_map(base, cli_map, at_vertex=centre, refine=True)
    V, F = libblend.read(tmp_path / "applied.ply")
    assert np.array_equal(V, applied.mesh.V) and np.array_equal(F, applied.mesh.F)
    assert applied.diagnostics["vertices_added"] > 0
    assert applied.diagnostics["max_displacement"] > 0


def test_render(blend, demo, demo_meshes, tmp_path):
    patch, _ = demo_meshes
    blend("render", demo / "patch.ply", "--out", tmp_path / "cli.png", "--width", 160,
          "--height", 120, "--view", "40,30", "--wireframe")
    img = libblend.render({"mesh": patch, "wireframe": True}, path=tmp_path / "py.png",
                          width=160, height=120, view={"azimuth_deg": 40, "elevation_deg": 30})
    assert img.shape == (120, 160, 3) and img.dtype == np.uint8
    assert np.array_equal(libblend.read_png(tmp_path / "cli.png"), img)
    assert np.array_equal(libblend.read_png(tmp_path / "py.png"), img)
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 10  # a shaded mesh, not a blank image


def test_distortion_metrics_of_methods(demo_meshes):
    patch, base = demo_meshes
    prepared = libblend.prepare_transfer(patch, base)
    arap = libblend.measure_distortion(patch, libblend.reconstruct(prepared, "arap"), base)
    bih = libblend.measure_distortion(patch, libblend.reconstruct(prepared, "biharmonic"), base)
    # The demo's bump on the blade's leading edge: ARAP keeps the shape, the
    # biharmonic deformation bends it with the base (docs/metrics.md).
    assert arap["shape_rms"] < bih["shape_rms"]
    assert len(arap["components"]) == len(prepared.segmentation.components)
    assert arap["base_distance"]["max_relative"] < 0.01


def test_solvers_agree_with_scipy():
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    n = 200
    rng = np.random.default_rng(1)
    L = sp.diags([-1.0, 2.0, -1.0], [-1, 0, 1], shape=(n, n), format="csc")
    A = (L + sp.identity(n, format="csc") * 0.1).tocsc()
    b = rng.standard_normal((n, 2))
    x_ref = spla.spsolve(A, b)
    for name in libblend.list_solvers():
        x = libblend.solve(A, b, solver=name, tolerance=1e-12)
        assert np.abs(x - x_ref).max() < 1e-8 * np.abs(x_ref).max(), name
    s = libblend.LinearSolver("cholmod")
    s.compute(A.tocoo())  # any scipy.sparse format is read through its CSC form
    assert s.size == n
    x = s.solve(b[:, 0])
    assert x.shape == (n,) and np.abs(x - x_ref[:, 0]).max() < 1e-10
    assert s.report["converged"]


def test_options_json_round_trip():
    o = libblend.TransferOptions(solver="cholmod", segment={"threshold": 0.2})
    o.reconstruct = {"method": "biharmonic"}
    assert o.segment["threshold"] == 0.2 and o.reconstruct["method"] == "biharmonic"
    assert o.reconstruct["tail_anchor_fraction"] == 0.8  # the other fields keep their defaults
    again = libblend.TransferOptions.from_json(o.to_json())
    assert again == o and again.to_dict() == o.to_dict()
    assert libblend.TransferOptions() != o
    with pytest.raises(AttributeError):
        o.nothing
    # RenderOptions' NaN range is null in JSON and reads back as NaN.
    r = libblend.RenderOptions.from_json(libblend.RenderOptions().to_json())
    assert np.isnan(r.scalar_min)
    assert "threshold" in libblend.SegmentOptions.__doc__  # the docstring lists the fields
