"""The library's errors as Python exceptions; bad arrays rejected before any work."""
import numpy as np
import pytest
import scipy.sparse as sp

import libblend


@pytest.fixture(scope="module")
def patch():
    return libblend.generate("bump", count=2, patch={"resolution": 33})


def test_exception_hierarchy():
    assert issubclass(libblend.InvalidInput, ValueError)
    assert issubclass(libblend.InvalidInput, libblend.Error)
    assert issubclass(libblend.InvalidOption, libblend.InvalidInput)
    assert issubclass(libblend.FileError, OSError)
    assert issubclass(libblend.CannotFit, libblend.TopologyError)
    for e in (libblend.TopologyError, libblend.SolverError, libblend.FileError):
        assert issubclass(e, libblend.Error)


@pytest.mark.parametrize(
    "V, F, message",
    [
        (np.zeros((4, 2)), np.array([[0, 1, 2]]), r"shape \(n, 3\)"),
        (np.zeros((4, 3), dtype=np.float32), np.array([[0, 1, 2]]), "float64"),
        ([[0, 0, 0]] * 4, np.array([[0, 1, 2]]), "numpy array"),
        (np.array([[0, 0, 0], [1, 0, 0], [np.nan, 1, 0]]), np.array([[0, 1, 2]]), "vertex 2 has a non-finite"),
        (np.eye(3), np.array([[0, 1, 3]]), "index 3, outside"),
        (np.eye(3), np.array([[0, 1, -1]]), "index -1"),
        (np.eye(3), np.array([[0, 1, 2]], dtype=np.float64), "int32 or int64"),
        (np.eye(3), np.array([0, 1, 2]), r"shape \(m, 3\)"),
    ],
)
def test_bad_arrays_are_rejected_with_a_clear_message(V, F, message):
    with pytest.raises(libblend.InvalidInput, match=message):
        libblend.Mesh(V, F)
    # The same checks guard every function that takes (V, F).
    with pytest.raises(libblend.InvalidInput, match=message):
        libblend.segment((V, F))


def test_bad_array_is_named_by_its_argument(patch):
    base = libblend.generate("plane")
    bad = (np.asarray(base.V, dtype=np.float32), base.F)
    with pytest.raises(libblend.InvalidInput, match="^base V"):
        libblend.transfer(patch.mesh, bad)


def test_unknown_option_names_the_option(patch):
    with pytest.raises(libblend.InvalidOption) as e:
        libblend.segment(patch.mesh, thresold=0.1)
    assert e.value.option == "thresold"
    assert "threshold" in str(e.value)  # lists the known names


def test_bad_option_value_names_its_path(patch):
    base = libblend.generate("plane")
    with pytest.raises(libblend.InvalidOption) as e:
        libblend.transfer(patch.mesh, base, reconstruct={"arap": {"tolerance": -1.0}})
    assert e.value.option == "reconstruct.arap.tolerance"
    with pytest.raises(libblend.InvalidOption, match="segment.split"):
        libblend.TransferOptions(segment={"split": "nonsense"})
    with pytest.raises(libblend.InvalidOption, match="expected an integer"):
        libblend.SegmentOptions(erode=1.5)


def test_unknown_method_and_solver_list_the_registered_ones(patch):
    base = libblend.generate("plane")
    with pytest.raises(libblend.InvalidInput, match="biharmonic"):
        libblend.transfer(patch.mesh, base, reconstruct={"method": "nope"})
    # An unknown backend is the solver factory's error (the names it knows follow).
    with pytest.raises(libblend.SolverError, match="known: cholmod"):
        libblend.solve(sp.identity(3, format="csc"), np.ones(3), solver="nope")


def test_missing_file_is_a_file_error(tmp_path):
    with pytest.raises(libblend.FileError, match="missing.obj") as e:
        libblend.read(tmp_path / "missing.obj")
    assert isinstance(e.value, OSError)
    with pytest.raises(libblend.FileError):
        libblend.write(tmp_path / "no" / "dir" / "m.ply", libblend.generate("plane"))


def test_a_failed_write_leaves_no_file(tmp_path):
    with pytest.raises(libblend.FileError):
        libblend.write(tmp_path / "m.xyz", libblend.generate("plane"))
    assert list(tmp_path.iterdir()) == []


def test_topology_error_for_a_patch_that_is_no_disk():
    tube = libblend.generate("cylinder")  # two boundary loops
    with pytest.raises(libblend.TopologyError):
        libblend.segment(tube, require_disk=True)


def test_cannot_fit_says_how_large_a_patch_fits():
    patch = libblend.generate("bump", count=1, patch={"size": 4.0, "resolution": 33})
    base = libblend.generate("sphere", radius=0.3, subdivisions=3)
    placed = libblend.place_patch(patch.mesh, [0, 0, 0.3], [0, 0, 1], size=6.0, lift=0.0)
    with pytest.raises(libblend.CannotFit) as e:
        libblend.transfer(placed, base)
    assert 0.0 <= e.value.largest_size < 6.0


def test_solver_error_for_a_matrix_that_is_not_positive_definite():
    A = sp.diags([1.0, -1.0, 1.0], format="csc")
    with pytest.raises(libblend.SolverError):
        libblend.solve(A, np.ones(3), solver="cholmod")


def test_bad_sparse_input():
    with pytest.raises(libblend.InvalidInput, match="scipy.sparse"):
        libblend.solve(np.eye(3), np.ones(3))
    with pytest.raises(libblend.InvalidInput, match="square"):
        libblend.solve(sp.csc_matrix(np.ones((2, 3))), np.ones(2))
    with pytest.raises(libblend.InvalidInput, match="b: expected"):
        libblend.solve(sp.identity(3, format="csc"), np.ones(4))
    # The backends read one triangle: a non-symmetric matrix would be solved wrongly.
    upper = sp.csc_matrix(np.triu(np.ones((5, 5))) + 4 * np.eye(5))
    with pytest.raises(libblend.InvalidInput, match="not symmetric"):
        libblend.solve(upper, np.ones(5))


def test_a_raising_progress_callback_stops_the_transfer(patch):
    base = libblend.generate("plane", size_x=3, size_y=3, nx=65, ny=65)
    placed = libblend.place_patch(patch.mesh, [0, 0, 0], [0, 0, 1], size=1.0, lift=0.01)
    lines = []

    def progress(line):
        lines.append(line)
        if len(lines) == 2:
            raise KeyError("stop here")

    with pytest.raises(KeyError, match="stop here"):
        libblend.transfer(placed, base, progress=progress)
    assert len(lines) == 2  # nothing was called after the callback raised
    with pytest.raises(libblend.InvalidInput, match="callable"):
        libblend.transfer(placed, base, progress=3)


def test_bad_mask_and_indices(patch):
    with pytest.raises(libblend.InvalidInput, match="outside"):
        libblend.thin_plate(patch.mesh, np.array([0, 10**6]))
    with pytest.raises(libblend.InvalidInput, match="mask"):
        libblend.export_map(patch.mesh, patch.mesh, mask=np.ones(3))


def test_bad_render_items_and_images(patch, tmp_path):
    with pytest.raises(libblend.InvalidInput, match="unknown key 'colour'"):
        libblend.render({"mesh": patch.mesh, "colour": [1, 2, 3]})
    with pytest.raises(libblend.InvalidInput, match="needs 'mesh'"):
        libblend.render({"scalar": np.zeros(3)})
    with pytest.raises(libblend.InvalidInput, match="scalar"):
        libblend.render({"mesh": patch.mesh, "scalar": np.zeros(3)})
    with pytest.raises(libblend.InvalidInput, match="outside"):
        libblend.render({"mesh": patch.mesh, "vertex_colors": np.full((patch.mesh.n_vertices, 3), 300)})
    with pytest.raises(libblend.InvalidInput, match="no mesh"):
        libblend.render([])
    with pytest.raises(libblend.InvalidInput, match="uint8"):
        libblend.write_png(tmp_path / "a.png", np.zeros((4, 4, 3)))
    assert not (tmp_path / "a.png").exists()


def test_other_bad_arguments(patch):
    with pytest.raises(libblend.InvalidInput, match="float64"):
        libblend.validate(np.zeros((3, 2)), [[0, 1, 2]])
    with pytest.raises(libblend.InvalidInput, match="libblend.Reference"):
        libblend.transfer(patch.mesh, libblend.generate("plane"), references=[{"patch_vertex": 0}])
    with pytest.raises(libblend.InvalidInput, match="not JSON"):
        libblend.SegmentOptions.from_json("{threshold: ")
    with pytest.raises(libblend.InvalidInput, match="rows"):
        patch.mesh.with_points(np.zeros((3, 3)))
    with pytest.raises(libblend.InvalidInput, match="compute"):
        libblend.LinearSolver("cholmod").solve(np.ones(3))
    with pytest.raises(libblend.InvalidInput, match="DisplacementMap"):
        libblend.write_displacement_exr("a.exr", "b.exr")


def test_a_missing_font_is_a_file_error(blend, tmp_path, monkeypatch):
    monkeypatch.setenv("BLEND_FONT_DIR", str(tmp_path / "no-fonts"))
    blend("figures", "--quick", "--only", "fig04_biharmonic", "--out", tmp_path / "figs", expect=5)
    assert not (tmp_path / "figs" / "fig04_biharmonic" / "fig04_biharmonic.png").exists()
