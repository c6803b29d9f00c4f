"""Meshes as numpy arrays and mesh files through the project's IO."""
import numpy as np
import pytest

import libblend
from conftest import data_file


def square():
    V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=np.float64)
    F = np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int64)
    return V, F


def test_mesh_round_trips_arrays_exactly():
    rng = np.random.default_rng(3)
    V = rng.standard_normal((4, 3))
    F = np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int32)
    m = libblend.Mesh(V, F)
    assert m.n_vertices == 4 and m.n_faces == 2
    assert np.array_equal(m.V, V)
    assert m.F.dtype == np.int32 and np.array_equal(m.F, F)
    W, G = m  # a Mesh unpacks as (V, F)
    assert np.array_equal(W, V) and np.array_equal(G, F)


def test_points_are_a_read_only_view_of_the_mesh():
    m = libblend.Mesh(*square())
    a, b = m.V, m.V
    assert np.shares_memory(a, b)  # both views of the mesh's own points
    assert not a.flags.writeable
    with pytest.raises(ValueError):
        a[0, 0] = 5.0
    del m  # the view keeps the mesh alive
    assert a[1, 0] == 1.0


def test_result_arrays_are_views_without_copies():
    patch = libblend.generate("bump", count=1, patch={"resolution": 17})
    s1, s2 = patch.height, patch.height
    assert np.shares_memory(s1, s2)
    seg = libblend.segment(patch.mesh)
    assert np.shares_memory(seg.score, seg.score)
    assert seg.score.shape == (patch.mesh.n_vertices,)


def test_int64_and_int32_faces_give_the_same_mesh():
    V, F = square()
    a = libblend.Mesh(V, F.astype(np.int64))
    b = libblend.Mesh(V, F.astype(np.int32))
    assert np.array_equal(a.F, b.F)


def test_with_points_keeps_the_connectivity():
    m = libblend.Mesh(*square())
    V2 = m.V * 2.0
    m2 = m.with_points(V2)
    assert np.array_equal(m2.V, V2) and np.array_equal(m2.F, m.F)


@pytest.mark.parametrize("ext", ["obj", "off", "ply"])
def test_files_round_trip_positions_exactly(tmp_path, ext):
    rng = np.random.default_rng(7)
    patch = libblend.generate("noise", patch={"resolution": 9})
    V = patch.V + 1e-3 * rng.standard_normal(patch.V.shape)  # digits no short decimal has
    path = tmp_path / f"m.{ext}"
    libblend.write(path, V, patch.F)
    W, G = libblend.read(path)
    assert np.array_equal(W, V)
    assert np.array_equal(G, patch.F)


def test_write_accepts_a_mesh_and_a_ply_scalar(tmp_path):
    patch = libblend.generate("bump", count=1, patch={"resolution": 9})
    path = tmp_path / "s.ply"
    libblend.write(path, patch.mesh, scalar=np.asarray(patch.height), scalar_name="height")
    assert np.array_equal(libblend.read_vertex_scalar(path, "height"), patch.height)
    assert libblend.read_vertex_scalar(path, "nothing") is None
    assert np.array_equal(libblend.read(path)[0], patch.V)


def test_read_of_a_real_mesh_matches_its_file(tmp_path):
    path = data_file("decimated-knight.off")
    V, F = libblend.read(path)
    assert V.shape == (502, 3) and F.shape == (1000, 3)
    # Written back and read again: the same arrays.
    libblend.write(tmp_path / "k.ply", V, F)
    W, G = libblend.read(tmp_path / "k.ply")
    assert np.array_equal(V, W) and np.array_equal(F, G)


def test_skipped_faces_warn(tmp_path):
    # Three triangles on one edge: the third cannot be added.
    path = tmp_path / "nm.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nf 1 2 3\nf 2 1 4\nf 1 2 5\n")
    with pytest.warns(UserWarning, match="skipped"):
        mesh = libblend.read_mesh(path)
    assert mesh.n_faces == 2
    with pytest.raises(libblend.FileError):
        libblend.read_mesh(path, allow_skipped_faces=False)
