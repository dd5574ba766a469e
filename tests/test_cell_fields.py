"""Cell-centred fields (issue 30): constant inside each cell, jumping at its faces, under
every method, integration rule and interpolation, against the closed form of
fixtures/cell_fields.py (a constant medium per cell, composited in the order the ray meets
the cells). Finite-volume solvers write such fields; before, the ray casters integrated a
ramp from the value of the cell just left, silently."""

import numpy as np
import pytest

import cellcast_core as cc
from fixtures import cell_fields as cf
from fixtures.cameras import axis_view, look_at, pixel_rays
from fixtures.constant_medium import snapped_views
from fixtures.meshgen import FIVE_TETS_EVEN, FIVE_TETS_ODD
from fixtures.methods import other_interpolations, takes_cells

# The ray casters cut each segment at the cell's faces: double precision throughout. The
# reference's step control sees a jump only through its stages, and may step over the
# sliver of a cell a ray clips between two of them (a few 1e-4 there): within 1e-3.
TOLERANCES = {"eme": 1e-5, "me": 1e-5, "bunyk": 1e-5, "zsweep": 1e-5, "reference": 1e-3}
KINDS = ["tetra", "hexahedron", "wedge", "pyramid", "mixed"]
# Each method with the interpolations it takes (None: its default).
CASES = [(m, i) for m in cc.METHODS for i in [None] + other_interpolations(m)]
# Eyes placed from the mesh's centre, off every lattice plane.
EYES = [(4.1, -4.7, 5.3), (-4.4, 0.9, 0.7)]


def typical_cell_size(points, n_cells):
    """The core's `Mesh::typical_cell_size`: the edge of a cube of the mean cell volume
    within the bounding box."""
    return np.linalg.norm(np.ptp(points, axis=0)) / np.sqrt(3) / np.cbrt(n_cells)


def check(result, expected, ambiguous, method):
    """Every pixel off the faces between values is the closed form's, colour and alpha,
    or (Bunyk et al. alone) its ray is counted failed."""
    if method != "bunyk":
        assert not result.failed.any(), f"{result.failed.sum()} failed pixels"
    error = np.abs(result.rgba.astype(np.float64) - expected).max(axis=-1)
    wrong = (error >= TOLERANCES[method]) & ~ambiguous & ~result.failed
    assert not wrong.any(), (
        f"{wrong.sum()} wrong pixels, max error {error[wrong].max():.3g} at {np.argwhere(wrong)[:5]}"
    )
    assert (expected[..., 3] > 0.1).sum() >= 9, "the view must see the mesh"


@pytest.mark.parametrize("integration", cc.INTEGRATIONS)
@pytest.mark.parametrize(("method", "interpolation"), CASES)
@pytest.mark.parametrize("kind", KINDS)
def test_cell_fields_are_constant_in_each_cell(kind, method, interpolation, integration):
    points, conn, types, offsets = cf.mesh_of(kind)
    cells = cf.cell_list(conn, types, offsets)
    values = cf.cell_values(len(cells))
    mesh = cc.Mesh(points, conn, types, offsets, cell_scalars=values)
    if not takes_cells(method, mesh):
        pytest.skip("Bunyk et al. take tetrahedra only")
    tf = cf.transfer_function()
    frame = (-0.35, 0.35, -0.35, 0.35)
    centre = 0.5 * (points[conn].min(axis=0) + points[conn].max(axis=0))
    views = [(look_at(centre + eye, centre), "perspective", 33, frame) for eye in EYES]
    # Axis views put pixel centres on vertices, edges and the faces between values.
    views += [(cam, "orthographic", count, f) for _, cam, count, f in list(snapped_views(3.0))[::3]]
    medium = cf.CellMedium(points, cells, values)
    for cam, projection, size, f in views:
        camera = cc.Camera(cam, projection, size, size, f)
        result = cc.render(
            mesh, camera, tf, method=method, opacity_threshold=1.0, integration=integration, interpolation=interpolation
        )
        rays = pixel_rays(cam, projection, size, size, f)
        expected, ambiguous = medium.answer(*rays, projection)
        if method == "reference":
            # Its steps are at most 1/32 of the typical cell: a shorter chord, where a ray
            # clips a corner of the mesh, may fall between two of its stages unseen.
            ambiguous |= medium.short_chords(*rays, below=typical_cell_size(points[conn], len(cells)) / 32)
        check(result, expected, ambiguous, method)


# Two unit cubes side by side along x, cell values 1 (x in [0, 1]) and 0 (x in [1, 2]),
# the transfer function red with extinction 0.2 at 0 and blue with extinction 1 at 1.
# Seen along the x axis, every ray crosses one unit of each: by hand,
#   alpha = 1 - exp(-(1 + 0.2)) = 0.698806,
# and looking down -x (the cube of value 0 first, then the cube of value 1 behind it)
#   red  = (1 - exp(-0.2)) = 0.181269,   blue = exp(-0.2) (1 - exp(-1)) = 0.517537.
# The ramp the ray casters integrated before (from the value of the cell left) gave 0.7509.
TWO_CUBES_TABLE = [[1.0, 0.0, 0.0, 0.2], [0.0, 0.0, 1.0, 1.0]]
TWO_CUBES_RGBA = [0.181269, 0.0, 0.517537, 0.698806]


@pytest.mark.parametrize("split", ["hexahedra", "five"])
@pytest.mark.parametrize(("method", "interpolation"), CASES)
def test_two_cubes_of_cell_values_seen_along_the_axis(split, method, interpolation):
    xs = np.arange(3.0)
    z, y, x = np.meshgrid([0.0, 1.0], [0.0, 1.0], xs, indexing="ij")
    points = np.column_stack([x.ravel(), y.ravel(), z.ravel()])
    # Point (i, j, k) is i + 3 (j + 2 k); the cubes' corners in VTK order.
    hexes = np.array(
        [
            [
                i + 3 * (j + 2 * k)
                for i, j, k in [
                    (c, 0, 0),
                    (c + 1, 0, 0),
                    (c + 1, 1, 0),
                    (c, 1, 0),
                    (c, 0, 1),
                    (c + 1, 0, 1),
                    (c + 1, 1, 1),
                    (c, 1, 1),
                ]
            ]
            for c in (0, 1)
        ]
    )
    values = np.array([1.0, 0.0])
    if split == "five":
        cells = np.array(
            [[h[a] for a in t] for c, h in enumerate(hexes) for t in (FIVE_TETS_EVEN if c % 2 == 0 else FIVE_TETS_ODD)]
        )
        values = np.repeat(values, 5)
    else:
        cells = hexes
    mesh = cc.Mesh(points, cells, cell_scalars=values)
    if not takes_cells(method, mesh):
        pytest.skip("Bunyk et al. take tetrahedra only")
    tf = cc.TransferFunction(TWO_CUBES_TABLE, (0.0, 1.0))
    # Looking down -x from x = 7, 8 x 8 pixels over the cubes' square section, off its edges.
    camera = cc.Camera(
        axis_view(0, 1.0, 5.0, np.array([2.0, 0.0, 0.0])), "orthographic", 8, 8, (0.05, 0.95, 0.05, 0.95)
    )
    result = cc.render(mesh, camera, tf, method=method, interpolation=interpolation, opacity_threshold=1.0)
    # Bunyk et al. lose the rays along the tetrahedra's face diagonals, and say so.
    done = ~result.failed
    assert done.all() or method == "bunyk"
    assert done.sum() >= 32
    np.testing.assert_allclose(result.rgba[done], np.tile(TWO_CUBES_RGBA, (done.sum(), 1)), atol=2e-6)
