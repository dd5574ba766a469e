"""Zero-volume cells on the boundary (issue 13, `flat_cells="keep"`): a ray entering the
volume through a flat cell must go on into the real cells behind it. A flat cell has no
orientation of its own, so its external faces looked out of the volume on the side of
the real cells (or not, by the luck of the vertex order): EME and ME then drew nothing
there, with no pixel marked failed.
"""

import numpy as np
import pytest

import cellcast_core as cc
from fixtures import meshgen
from fixtures.cameras import axis_view, look_at, pixel_rays
from fixtures.constant_medium import TAU, ambiguous_pixels, check_alpha, constant_field_mesh, constant_tf

INTEGRATIONS = ["average", "preintegrated", "exact"]
CASTERS = ["eme", "me"]
REFERENCE_ATOL = {"average": 0.03, "preintegrated": 2e-3, "exact": 2e-3}

# A square pyramid of two tetrahedra, and the flat tetrahedron on its base (both vertex
# orders: the flat cell's faces point either way).
PYRAMID_POINTS = np.array([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0.5, 0.5, 1)], dtype=np.float64)
PYRAMID_CELLS = [[0, 1, 2, 4], [0, 2, 3, 4]]
FLAT_BASES = [[0, 1, 2, 3], [0, 2, 1, 3]]
BELOW = axis_view(2, -1.0, 5.0, (0.5, 0.5, 0.5))
FRAME = (-0.6, 0.6, -0.6, 0.6)


def pyramid_height(origins):
    """The pyramid's chord along +z through each ray's (x, y)."""
    x, y = origins[..., 0], origins[..., 1]
    return np.clip(1.0 - 2.0 * np.maximum(np.abs(x - 0.5), np.abs(y - 0.5)), 0.0, None)


def linear_field(points):
    f = points[:, 0] + 0.5 * points[:, 1] + 0.25 * points[:, 2]
    return (f - f.min()) / np.ptp(f)


@pytest.mark.parametrize("flat", FLAT_BASES)
@pytest.mark.parametrize("integration", INTEGRATIONS)
def test_pyramid_seen_through_its_flat_base_matches_the_reference(flat, integration):
    mesh = cc.Mesh(
        PYRAMID_POINTS, np.array(PYRAMID_CELLS + [flat]), point_scalars=linear_field(PYRAMID_POINTS), flat_cells="keep"
    )
    # The same pyramid without its flat cell: the rays enter the same real cells.
    bare = cc.Mesh(PYRAMID_POINTS, np.array(PYRAMID_CELLS), point_scalars=linear_field(PYRAMID_POINTS))
    tf = cc.TransferFunction(table=[(1.0, 0.2, 0.1, 1.0), (0.1, 0.3, 1.0, 1.0)], scalar_range=(0.0, 1.0), density=2.0)
    views = [
        (BELOW, "orthographic", FRAME),
        (look_at((0.2, 0.3, -3.0), (0.5, 0.5, 0.3)), "perspective", (-0.25, 0.25, -0.25, 0.25)),
    ]
    for cam, projection, frame in views:
        camera = cc.Camera(cam, projection, 24, 24, frame)
        ref = cc.render(mesh, camera, tf, method="reference", opacity_threshold=1.0, integration=integration)
        assert ref.rgba[..., 3].max() > 0.5
        for method in CASTERS:
            r = cc.render(mesh, camera, tf, method=method, opacity_threshold=1.0, integration=integration)
            assert not r.failed.any(), method
            # The rules differ from the reference's by their own error on one big cell.
            np.testing.assert_allclose(
                r.rgba, ref.rgba, atol=REFERENCE_ATOL[integration], err_msg=f"{method} {projection}"
            )
            without = cc.render(bare, camera, tf, method=method, opacity_threshold=1.0, integration=integration)
            np.testing.assert_allclose(r.rgba, without.rgba, atol=1e-6, err_msg=f"{method} {projection}")
            seen = ref.rgba[..., 3] > 1e-3
            assert (r.cells[seen] > 0).all(), method
            assert np.isfinite(r.depth[seen]).all(), method


@pytest.mark.parametrize("flat", FLAT_BASES)
@pytest.mark.parametrize("method", CASTERS + ["reference"])
def test_pyramid_through_its_flat_base_matches_the_chord(flat, method):
    mesh = constant_field_mesh(PYRAMID_POINTS, np.array(PYRAMID_CELLS + [flat]), flat_cells="keep")
    camera = cc.Camera(BELOW, "orthographic", 24, 24, FRAME)
    r = cc.render(mesh, camera, constant_tf(), method=method, opacity_threshold=1.0)
    origins, _ = pixel_rays(BELOW, "orthographic", 24, 24, FRAME)
    expected = 1.0 - np.exp(-TAU * pyramid_height(origins))
    assert not r.failed.any()
    np.testing.assert_allclose(r.rgba[..., 3], expected, atol=1e-5)


def block_with_flat_skin(n=2):
    """meshgen's n^3 block of six tetrahedra per cube, with a flat tetrahedron glued on
    some of its external triangles (on the bottom, z=0, and on the side x=0): the
    triangle and a new point at its centroid, in both vertex orders."""
    points, tets, boxes = meshgen.tetrahedra(n, "six")
    points = list(map(tuple, points))
    faces = {}
    for t in tets:
        for skip in range(4):
            tri = tuple(sorted(v for i, v in enumerate(t) if i != skip))
            faces[tri] = faces.get(tri, 0) + 1
    outside = [tri for tri, count in faces.items() if count == 1]
    on = lambda axis: [tri for tri in outside if all(points[v][axis] == 0.0 for v in tri)]
    flats = []
    for i, tri in enumerate(on(2)[::2] + on(0)[::3]):
        centroid = tuple(np.mean([points[v] for v in tri], axis=0))
        points.append(centroid)
        a, b, c = tri
        flats.append([a, b, c, len(points) - 1] if i % 2 == 0 else [b, a, c, len(points) - 1])
    return np.array(points), np.vstack([tets, flats]), boxes, len(flats)


BLOCK_VIEWS = [
    (axis_view(2, -1.0, 8.0, (1.0, 1.0, 1.0)), "orthographic", (-1.3, 1.3, -1.3, 1.3)),
    (axis_view(0, -1.0, 8.0, (1.0, 1.0, 1.0)), "orthographic", (-1.3, 1.3, -1.3, 1.3)),
    (look_at((-1.5, -2.0, -4.0), (1.0, 1.0, 1.0)), "perspective", (-0.45, 0.45, -0.45, 0.45)),
    (look_at((-4.0, 0.7, 0.4), (1.0, 1.0, 1.0)), "perspective", (-0.45, 0.45, -0.45, 0.45)),
    (look_at((3.0, 4.0, 6.0), (1.0, 1.0, 1.0)), "perspective", (-0.45, 0.45, -0.45, 0.45)),
]


@pytest.mark.parametrize("method", CASTERS + ["zsweep"])
def test_block_with_flat_boundary_cells_matches_the_chord(method):
    points, cells, boxes, count = block_with_flat_skin()
    mesh = constant_field_mesh(points, cells, flat_cells="keep")
    assert mesh.info()["flat_cells"] == count > 4
    for cam, projection, frame in BLOCK_VIEWS:
        camera = cc.Camera(cam, projection, 36, 36, frame)
        r = cc.render(mesh, camera, constant_tf(), method=method, opacity_threshold=1.0)
        origins, dirs = pixel_rays(cam, projection, 36, 36, frame)
        expected, ambiguous = ambiguous_pixels(origins, dirs, boxes, projection)
        check_alpha(r, expected, ambiguous)


@pytest.mark.parametrize("integration", INTEGRATIONS)
def test_block_with_flat_boundary_cells_matches_the_reference(integration):
    points, cells, _, _ = block_with_flat_skin()
    mesh = cc.Mesh(points, cells, point_scalars=linear_field(points), flat_cells="keep")
    tf = cc.TransferFunction(table=[(1.0, 0.2, 0.1, 1.0), (0.1, 0.3, 1.0, 1.0)], scalar_range=(0.0, 1.0), density=1.0)
    for cam, projection, frame in BLOCK_VIEWS:
        camera = cc.Camera(cam, projection, 30, 30, frame)
        ref = cc.render(mesh, camera, tf, method="reference", opacity_threshold=1.0, integration=integration)
        images = [
            cc.render(mesh, camera, tf, method=m, opacity_threshold=1.0, integration=integration) for m in CASTERS
        ]
        for method, r in zip(CASTERS, images):
            assert not r.failed.any(), method
            np.testing.assert_allclose(
                r.rgba, ref.rgba, atol=REFERENCE_ATOL[integration], err_msg=f"{method} {projection}"
            )
        # ME and EME make the same decisions with the same arithmetic.
        assert np.array_equal(images[0].rgba, images[1].rgba)
