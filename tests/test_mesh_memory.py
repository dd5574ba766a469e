"""A mesh reads the caller's arrays in place where they have the core's layout (issue #14):
the images are those of a converted copy, the caller's array is never written (not even
to mirror an inverted cell), and `info()["adopted"]` names what was read in place."""

import numpy as np
import pytest

import cellcast_core as cc
from fixtures import meshgen
from fixtures.cameras import look_at
from fixtures.smooth_field import ramp

N = 6
METHODS = [m for m in cc.METHODS if m != "reference"]


def block():
    """A block of positively oriented tetrahedra (the generator's are of either sign)."""
    points, tets, _ = meshgen.tetrahedra(N, "five")
    p = points[tets]
    negative = np.einsum("ij,ij->i", np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), p[:, 3] - p[:, 0]) < 0
    tets[negative] = tets[negative][:, [1, 0, 2, 3]]
    return np.ascontiguousarray(points, dtype=np.float64), tets.astype(np.int64), (points[:, 0] / N).astype(np.float32)


def camera():
    return cc.Camera(
        look_at((2.2 * N, -1.6 * N, 1.9 * N), (N / 2, N / 2, N / 2)), "perspective", 48, 48, (-0.32, 0.32, -0.32, 0.32)
    )


def images(mesh):
    out = {}
    for method in METHODS:
        r = cc.render(mesh, camera(), ramp(), method=method)
        out[method] = (r.rgba, r.depth, r.cells, r.stats["failed_pixels"])
    return out


def assert_same_images(a, b):
    for method in METHODS:
        for x, y in zip(a[method], b[method]):
            assert np.array_equal(x, y), method


def test_uint32_and_int32_cells_render_as_int64_and_are_read_in_place():
    points, tets, field = block()
    reference = cc.Mesh(points.copy(), tets, point_scalars=field.astype(np.float64))
    assert reference.info()["inverted_cells"] == 0
    assert reference.info()["adopted"] == ["points_vec"]
    built_bytes = reference.info()["bytes"]
    expected = images(reference)
    for dtype in (np.uint32, np.int32):
        cells = tets.astype(dtype)
        mesh = cc.Mesh(points.copy(), cells, point_scalars=field.copy())
        info = mesh.info()
        assert info["adopted"] == ["points_vec", "cells_vec", "scalars"], dtype
        # The adopted arrays are still counted: the mesh reads them.
        assert info["bytes"] == built_bytes
        assert_same_images(images(mesh), expected)
        # Read-only while the mesh reads it, so nothing changes it under a render.
        assert not cells.flags.writeable
        with pytest.raises(ValueError):
            cells[0, 0] = 1
        del mesh
        assert cells.flags.writeable and field.flags.writeable


def test_inverted_cells_are_mirrored_without_writing_the_callers_array():
    points, tets, field = block()
    flipped = tets.copy()
    flipped[::3, [0, 1]] = flipped[::3, [1, 0]]  # a third of the cells inverted
    cells = flipped.astype(np.uint32)
    before = cells.copy()
    mesh = cc.Mesh(points, cells, point_scalars=field)
    info = mesh.info()
    assert info["inverted_cells"] == len(tets[::3])
    assert np.array_equal(cells, before)
    # Mirroring copied the connectivity (copy-on-write); the points and field are still the caller's.
    assert info["adopted"] == ["points_vec", "scalars"]
    assert cells.flags.writeable and not points.flags.writeable
    assert_same_images(images(mesh), images(cc.Mesh(points.copy(), tets, point_scalars=field.copy())))


def test_a_failed_build_leaves_the_callers_arrays_writeable_and_names_the_cell():
    points, tets, field = block()
    cells = tets.astype(np.int32)
    cells[7, 2] = -1  # a negative int32 goes the int64 way, for the same error
    with pytest.raises(ValueError, match=r"cell 7 refers to vertex -1, but vertex indices run from 0 to"):
        cc.Mesh(points, cells, point_scalars=field)
    cells = tets.astype(np.uint32)
    cells[5, 1] = len(points)
    with pytest.raises(ValueError, match=rf"cell 5 refers to vertex {len(points)}, but"):
        cc.Mesh(points, cells, point_scalars=field)
    assert points.flags.writeable and cells.flags.writeable and field.flags.writeable


def test_arrays_not_in_the_core_layout_are_converted_not_adopted():
    points, tets, field = block()
    view = tets.astype(np.uint32)[:, :]  # a view: another array of the caller's could write it
    strided = np.asfortranarray(points)
    mesh = cc.Mesh(strided, view, point_scalars=field.astype(">f4"))
    assert mesh.info()["adopted"] == []
    assert view.flags.writeable and strided.flags.writeable
