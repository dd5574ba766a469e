"""Meshes that fold over themselves (native/src/folds.rs): two cells sharing a face on the
same side of it overlap, no picture of them is right, and every ray through them is marked
failed; valid meshes, whatever the orientation their cells are written in, have no fold."""

import numpy as np
import pytest

import cellcast_core as cc
from fixtures import meshgen
from fixtures import stress_meshes as sm
from fixtures.methods import methods_that
from fixtures.stress_cases import CASES
from fixtures.cameras import look_at
from fixtures.volume_files import folded_tets, grid_points

RAMP = cc.TransferFunction(np.array([[0.1, 0.2, 0.9, 0.0], [1.0, 0.5, 0.1, 2.0]]), (0.0, 1.0))


def squeezed_block(n=6, seed=0):
    """A jittered n^3 block of five tetrahedra a cube (interior points moved by up to 0.3)
    with the points of lattice layer x = 3 moved to 1e-5 past those of layer x = 2: the
    cells of that layer whose points the jitter had put the other way round turn over."""
    points, cells, _ = meshgen.block(n, "five")
    points = sm.jitter_interior(points, n, 0.3, seed)
    index = meshgen.lattice(n).astype(int)
    inner = (index[:, 1] > 0) & (index[:, 1] < n) & (index[:, 2] > 0) & (index[:, 2] < n)
    layer2, layer3 = (np.flatnonzero(inner & (index[:, 0] == i)) for i in (2, 3))
    points[layer3, 0] = points[layer2, 0] + 1e-5
    return points, cells.astype(np.uint32)


def views(n, projection):
    """Three views of the block from random directions, 40 x 40 pixels."""
    rng = np.random.default_rng(7)
    for _ in range(3):
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        cam = look_at(n / 2 + 15 * d, [n / 2] * 3)
        frame = (-0.25, 0.25, -0.25, 0.25) if projection == "perspective" else (-5.0, 5.0, -5.0, 5.0)
        yield cc.Camera(cam, projection, 40, 40, frame)


@pytest.mark.parametrize("method", methods_that(lambda c: c["marks_folds"] and c["robust"]))
@pytest.mark.parametrize("projection", ["perspective", "orthographic"])
def test_every_pixel_through_a_fold_is_marked_failed(projection, method):
    """A cell field (each cell its own value, as a finite-volume solver writes) tells which of
    two overlapping cells a ray is given: off the reference's pick by up to 0.03 before the
    folds were found, unmarked (the robust methods that mark folds: EME, ME). Now every pixel that differs from the reference (by more than
    the integration's 1e-3) is marked failed, and the rays that cross no fold are not."""
    points, cells = squeezed_block()
    values = points[cells].mean(axis=1)[:, 1].astype(np.float32) / 6
    mesh = cc.Mesh(points, cells, cell_scalars=values)
    assert mesh.info()["folded_cells"] > 0
    for camera in views(6, projection):
        ours = cc.render(mesh, camera, RAMP, method=method, opacity_threshold=1.0)
        reference = cc.render(mesh, camera, RAMP, method="reference", opacity_threshold=1.0)
        off = np.abs(ours.rgba - reference.rgba).max(axis=-1) > 1e-3
        assert not (off & ~ours.failed & ~reference.failed).any()
        assert 0 < ours.failed.sum() < (ours.rgba[..., 3] > 0).sum()


def test_a_writer_of_the_other_orientation_finds_the_same_folds():
    """The same folded block with every cell written the other way round (mirrored on load):
    the cells given positive are now the few, and the same cells are found folded."""
    points, cells = squeezed_block()
    folded = cc.Mesh(points, cells).info()
    mirrored = cc.Mesh(points, np.ascontiguousarray(cells[:, [0, 2, 1, 3]])).info()
    assert mirrored["inverted_cells"] == len(cells) - folded["inverted_cells"]
    assert mirrored["folded_cells"] == folded["folded_cells"] > 0


@pytest.mark.parametrize(
    "name, points, cells",
    [
        # five tetrahedra a cube in two mirror-image patterns: a tenth of them come inverted
        ("five", *meshgen.block(6, "five")[:2]),
        ("five mirrored", meshgen.block(6, "five")[0], meshgen.block(6, "five")[1][:, [0, 2, 1, 3]]),
        ("six", *meshgen.block(6, "six")[:2]),
        ("delaunay", *CASES["delaunay cloud"].mesh_arrays),  # Qhull orients its cells at random
        ("graded", *CASES["graded cubes"].mesh_arrays),  # cells a millionth of the mesh thin
    ],
)
def test_a_valid_mesh_has_no_fold_whatever_its_cells_orientation(name, points, cells):
    info = cc.Mesh(points, np.ascontiguousarray(cells, dtype=np.uint32), flat_cells="keep").info()
    assert info["folded_cells"] == 0, (name, info["inverted_cells"])


def test_the_cells_around_a_point_moved_past_the_layer_above_fold():
    """fixtures' folded_tets: the cube of 4^3 hexahedra, six tetrahedra each, with the point
    (0.5, 0, 0) moved up to z = 0.75, past the layer above (z = 0.5). Some of the tetrahedra
    around the point turn over (given inverted: the cells are written in VTK's orientation),
    and they and the neighbours they overlap fold; none before the move."""
    points, tets = folded_tets()
    tets = tets.astype(np.uint32)
    assert cc.Mesh(grid_points(4), tets).info()["folded_cells"] == 0
    info = cc.Mesh(points, tets).info()
    assert info["inverted_cells"] > 0 and info["folded_cells"] > info["inverted_cells"]
    # Every cell that folds lies in the 2 x 2 x 2 hexahedra around the moved point.
    assert info["folded_cells"] <= 2 * 2 * 2 * 6
