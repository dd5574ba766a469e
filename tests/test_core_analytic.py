"""The ray casters against closed-form answers: constant media over unions of unit cubes
(fixtures.constant_medium), whose every pixel has alpha = 1 - exp(-tau * L) with L the
exact chord. Orthographic views along the grid axes put pixel centres exactly on vertices,
edges and faces: the degenerate rays of section 3.3 of the paper.
"""

import numpy as np
import pytest

import cellcast_core as cc
from fixtures import meshgen
from fixtures.cameras import axis_view, look_at, pixel_rays
from fixtures.constant_medium import (
    TAU,
    ambiguous_pixels,
    check_alpha,
    constant_field_mesh,
    constant_mesh,
    constant_tf,
    hole_and_notch,
    snapped_views,
)
from fixtures.methods import ROBUST_METHODS


@pytest.mark.parametrize("kind", ["five", "six", "hexahedra", "mixed"])
@pytest.mark.parametrize("method", ROBUST_METHODS)
def test_snapped_orthographic_views_match_chord_lengths(kind, method):
    mesh, boxes = constant_mesh(kind)
    extent = 3.0
    for name, cam, count, frame in snapped_views(extent):
        camera = cc.Camera(cam, "orthographic", count, count, frame)
        result = cc.render(mesh, camera, constant_tf(), method=method, opacity_threshold=1.0)
        origins, dirs = pixel_rays(cam, "orthographic", count, count, frame)
        expected, ambiguous = ambiguous_pixels(origins, dirs, boxes, "orthographic")
        assert (expected > 0.1).sum() > 10, name
        check_alpha(result, expected, ambiguous)
        if method != "zsweep":
            assert result.stats["degenerate_events"] > 0, "the snapped views must exercise section 3.3"


PERSPECTIVE_EYES = [(1.0, 1.0, 8.0), (5.3, -4.1, 6.2), (-3.0, 1.5, 1.5), (1.5, 1.5, -6.0)]


@pytest.mark.parametrize("kind", ["five", "six", "hexahedra", "mixed"])
@pytest.mark.parametrize("method", ROBUST_METHODS)
def test_perspective_views_match_chord_lengths(kind, method):
    mesh, boxes = constant_mesh(kind)
    size, frame = 33, (-0.45, 0.45, -0.45, 0.45)
    for eye in PERSPECTIVE_EYES:
        # The first eye sits straight above the vertical edge x=y=1: the centre pixel's ray
        # runs exactly along that line of edges.
        target = (1.0, 1.0, 0.0) if eye == (1.0, 1.0, 8.0) else (1.5, 0.5, 1.0)
        cam = look_at(eye, target, up=(0.0, 1.0, 0.0) if eye[0] == eye[1] == 1.0 else (0.0, 0.0, 1.0))
        camera = cc.Camera(cam, "perspective", size, size, frame)
        result = cc.render(mesh, camera, constant_tf(), method=method, opacity_threshold=1.0)
        origins, dirs = pixel_rays(cam, "perspective", size, size, frame)
        expected, ambiguous = ambiguous_pixels(origins, dirs, boxes, "perspective")
        assert (expected > 0.1).sum() > 20
        check_alpha(result, expected, ambiguous)


@pytest.mark.parametrize("kind", ["five", "hexahedra"])
def test_non_convex_mesh_sums_chords_and_methods_agree(kind):
    mesh, boxes = constant_mesh(kind, keep=hole_and_notch)
    views = [
        (look_at((6.5, -5.0, 7.0), (1.5, 1.5, 1.5)), "perspective", (-0.4, 0.4, -0.4, 0.4)),
        (look_at((-6.0, 1.4, 1.6), (1.5, 1.45, 1.55)), "perspective", (-0.5, 0.5, -0.5, 0.5)),
        (axis_view(0, 1.0, 8.0, np.zeros(3)), "orthographic", (-0.6, 3.6, -0.6, 3.6)),
    ]
    reentries = 0
    for cam, projection, frame in views:
        camera = cc.Camera(cam, projection, 40, 40, frame)
        images = [cc.render(mesh, camera, constant_tf(), method=m, opacity_threshold=1.0) for m in ROBUST_METHODS]
        origins, dirs = pixel_rays(cam, projection, 40, 40, frame)
        expected, ambiguous = ambiguous_pixels(origins, dirs, boxes, projection)
        for result in images:
            check_alpha(result, expected, ambiguous)
        # ME and EME make the same decisions with the same arithmetic: the same bits.
        assert np.array_equal(images[0].rgba, images[1].rgba)
        assert np.array_equal(images[0].cells, images[1].cells)
        # Rays through the tunnel cross four walls of cells: they re-enter the mesh.
        reentries += int((images[0].cells > 0).sum())
    assert reentries > 0


def test_warped_hexahedra_leave_no_crack():
    """Interior vertices moved at random make non-planar quads; the outside stays the
    cube, so every chord is still the cube's: a crack between cells would lose length."""
    points, cells, _ = meshgen.hexahedra(4)
    rng = np.random.default_rng(7)
    interior = np.all((points > 0) & (points < 4), axis=1)
    points[interior] += rng.uniform(-0.2, 0.2, size=(interior.sum(), 3))
    mesh = constant_field_mesh(points, cells)
    cam = look_at((9.0, -7.0, 8.0), (2.0, 2.0, 2.0))
    frame = (-0.35, 0.35, -0.35, 0.35)
    camera = cc.Camera(cam, "perspective", 48, 48, frame)
    origins, dirs = pixel_rays(cam, "perspective", 48, 48, frame)
    boxes = [(i, j, k) for i in range(4) for j in range(4) for k in range(4)]
    expected, ambiguous = ambiguous_pixels(origins, dirs, boxes, "perspective")
    for method in ROBUST_METHODS:
        check_alpha(cc.render(mesh, camera, constant_tf(), method=method, opacity_threshold=1.0), expected, ambiguous)


def test_inverted_cells_are_reoriented_and_counted():
    points, tets, boxes = meshgen.tetrahedra(2, "six")
    mirrored = tets[:, [0, 2, 1, 3]]
    upright = constant_field_mesh(points, tets)
    flipped = constant_field_mesh(points, mirrored)
    assert upright.info()["inverted_cells"] + flipped.info()["inverted_cells"] == len(tets)
    cam = look_at((4.0, -3.0, 5.0), (1.0, 1.0, 1.0))
    camera = cc.Camera(cam, "perspective", 24, 24, (-0.4, 0.4, -0.4, 0.4))
    a = cc.render(upright, camera, constant_tf())
    b = cc.render(flipped, camera, constant_tf())
    np.testing.assert_allclose(a.rgba, b.rgba, atol=1e-6)


def test_depth_is_distance_to_first_entry_along_the_view_axis():
    mesh, _ = constant_mesh("hexahedra")
    cam = axis_view(2, 1.0, 10.0, np.zeros(3))  # looking down from z = 10 onto the top at z = 3
    camera = cc.Camera(cam, "orthographic", 10, 10, (-1.0, 4.0, -1.0, 4.0))
    result = cc.render(mesh, camera, constant_tf())
    inside = result.rgba[..., 3] > 0
    np.testing.assert_allclose(result.depth[inside], 7.0, atol=1e-6)
    assert np.isinf(result.depth[~inside]).all()
    # Perspective: depth along the axis, not distance along the ray.
    persp = cc.render(mesh, cc.Camera(cam, "perspective", 11, 11, (-0.2, 0.2, -0.2, 0.2)), constant_tf())
    np.testing.assert_allclose(persp.depth[persp.rgba[..., 3] > 0], 7.0, atol=1e-6)


def test_early_termination_threshold():
    mesh, _ = constant_mesh("five", n=3)
    cam = axis_view(0, 1.0, 8.0, np.zeros(3))
    camera = cc.Camera(cam, "orthographic", 8, 8, (0.1, 2.9, 0.1, 2.9))
    dense = cc.TransferFunction([[1.0, 1.0, 1.0, 1.0]], (0.0, 1.0), density=2.0)
    full = cc.render(mesh, camera, dense, opacity_threshold=1.0)
    np.testing.assert_allclose(full.rgba[..., 3], 1 - np.exp(-6.0), atol=1e-6)
    early = cc.render(mesh, camera, dense, opacity_threshold=0.9)
    alpha = early.rgba[..., 3]
    assert (alpha >= 0.9).all() and (alpha < full.rgba[..., 3]).all()
    assert early.stats["cell_steps"] < full.stats["cell_steps"]


def test_object_scale_keeps_density_per_camera_unit():
    """A mesh scaled by 2 seen through a camera whose matrix carries the inverse scale
    (what the add-on passes for a scaled object) renders chords in camera units."""
    mesh, _ = constant_mesh("hexahedra", n=2)
    cam = axis_view(2, 1.0, 10.0, np.zeros(3))
    world = cc.Camera(cam, "orthographic", 4, 4, (0.1, 1.9, 0.1, 1.9))
    scale = np.diag([0.5, 0.5, 0.5, 1.0])  # world -> mesh space of an object scaled by 2
    scaled = cc.Camera(scale @ cam, "orthographic", 4, 4, (0.2, 3.8, 0.2, 3.8))
    a = cc.render(mesh, world, constant_tf(), opacity_threshold=1.0).rgba[..., 3]
    b = cc.render(mesh, scaled, constant_tf(), opacity_threshold=1.0).rgba[..., 3]
    np.testing.assert_allclose(a, 1 - np.exp(-TAU * 2.0), atol=1e-6)
    np.testing.assert_allclose(b, 1 - np.exp(-TAU * 4.0), atol=1e-6)


@pytest.mark.parametrize("method", ROBUST_METHODS + ["bunyk"])
@pytest.mark.parametrize("projection", ["orthographic", "perspective"])
def test_clip_range_cuts_the_volume(method, projection):
    """Only what lies between clip start and clip end (camera-space depth) is seen, as
    Blender's camera clipping does: looking down at the block's top (depth 7), a clip range
    of [7.5, 9] sees 1.5 units of its 3."""
    mesh, _ = constant_mesh("five")
    cam = axis_view(2, 1.0, 10.0, np.zeros(3))
    # Rows off the columns' values: no ray lies in the plane of the split's diagonals,
    # where Bunyk et al. cannot tell the way on (its rays there are failed).
    frame = (0.3, 2.7, 0.35, 2.75) if projection == "orthographic" else (-0.03, 0.03, -0.03, 0.03)
    if projection == "perspective":
        cam[:3, 3] = (1.5, 1.55, 10.0)  # the eye off the diagonal planes, for the same reason
    camera = cc.Camera(cam, projection, 6, 6, frame, clip=(7.5, 9.0))
    result = cc.render(mesh, camera, constant_tf(), method=method, opacity_threshold=1.0)
    origins, dirs = pixel_rays(cam, projection, 6, 6, frame)
    cosine = -dirs[..., 2]  # camera-space depth per unit of ray parameter
    np.testing.assert_allclose(result.rgba[..., 3], 1 - np.exp(-TAU * 1.5 / cosine), atol=1e-5)
    np.testing.assert_allclose(result.depth, 7.5, atol=1e-5)
    with pytest.raises(ValueError, match="clip"):
        cc.Camera(cam, projection, 6, 6, frame, clip=(5.0, 5.0))


def test_cell_scalars_colour_each_cell():
    points, cells, boxes = meshgen.hexahedra(2)
    values = np.array([0.0 if i == 0 else 1.0 for i, j, k in boxes])
    tf = cc.TransferFunction([[0.0, 0.0, 1.0, 1.0], [1.0, 0.0, 0.0, 1.0]], (0.0, 1.0), density=TAU)
    mesh = cc.Mesh(points, cells, cell_scalars=values)
    cam = axis_view(2, 1.0, 10.0, np.zeros(3))
    result = cc.render(mesh, cc.Camera(cam, "orthographic", 4, 4, (0.0, 2.0, 0.0, 2.0)), tf, opacity_threshold=1.0)
    alpha = 1 - np.exp(-TAU * 2.0)
    # Columns 0-1 see the x < 1 cells (blue), columns 2-3 the others (red).
    np.testing.assert_allclose(result.rgba[:, :2, 2], alpha, atol=1e-6)
    np.testing.assert_allclose(result.rgba[:, 2:, 0], alpha, atol=1e-6)
    np.testing.assert_allclose(result.rgba[:, :2, 0], 0.0, atol=1e-6)


def test_region_renders_the_same_pixels_as_the_full_image():
    mesh, _ = constant_mesh("five")
    cam = look_at((5.0, -4.0, 6.0), (1.5, 1.5, 1.5))
    frame = (-0.4, 0.4, -0.3, 0.3)
    full = cc.render(mesh, cc.Camera(cam, "perspective", 40, 30, frame), constant_tf())
    part = cc.render(mesh, cc.Camera(cam, "perspective", 40, 30, frame, region=(7, 5, 29, 21)), constant_tf())
    assert part.rgba.shape == (16, 22, 4)
    np.testing.assert_array_equal(part.rgba, full.rgba[5:21, 7:29])
