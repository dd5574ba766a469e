"""Volumes inside scenes (issue 12), the core's part: opaque surfaces end rays
(`stop_depth`, found by `surface_depth`), and several volumes render together exactly
(`render_scene`), against closed forms computed from the rays and the boxes alone
(fixtures.scene_media, fixtures.constant_medium)."""

import itertools

import numpy as np
import pytest

import cellcast_core as cc
from fixtures.cameras import axis_view, look_at, pixel_rays
from fixtures.constant_medium import TAU, constant_mesh, constant_tf, snapped_views
from fixtures.methods import SCENE_METHODS, methods_that
from fixtures.scene_media import (
    Volume,
    affine,
    aligned_quad,
    ambiguous,
    box_interval,
    constant_block,
    expected_image,
    plane_depth,
    plane_quad,
    triangle_depth,
)

TOLERANCE = 1e-5


def chord_in_front(origins, dirs, boxes, t_stop):
    """Length of each ray inside the unit cubes `boxes` (each cube's part added), from 0 to t_stop."""
    lows = np.asarray(boxes, dtype=np.float64).reshape(-1, 3)
    t0, t1 = box_interval(origins[..., None, :], dirs[..., None, :], lows, lows + 1.0)
    t0, t1 = np.maximum(t0, 0.0), np.minimum(t1, t_stop[..., None])
    inside = np.where(t1 > t0, t1 - t0, 0.0)
    out = np.zeros(origins.shape[:2])
    for box in np.moveaxis(inside, -1, 0):  # added box by box, as pixel_intervals lists them
        out += box
    return out


# --- opaque surfaces in one volume ---------------------------------------------------

PLANES = {
    # Aligned with the lattice: through a layer of vertices, and between layers.
    "aligned_on_vertices": dict(point=(0.0, 0.0, 1.0), normal=(0.0, 0.0, 1.0), quad=aligned_quad(2, 1.0)),
    "aligned_between": dict(point=(1.5, 0.0, 0.0), normal=(1.0, 0.0, 0.0), quad=aligned_quad(0, 1.5)),
    "oblique": dict(point=(1.5, 1.5, 1.5), normal=(1.0, 2.0, 3.0), quad=plane_quad((1.5, 1.5, 1.5), (1.0, 2.0, 3.0))),
}


def check_plane_render(mesh, boxes, cam, projection, size, frame, plane, method="eme"):
    camera = cc.Camera(cam, projection, size, size, frame)
    origins, dirs = pixel_rays(cam, projection, size, size, frame)
    points, triangles = plane["quad"]
    analytic, edge = triangle_depth(origins, dirs, cam, points, triangles)
    found = cc.surface_depth(points, triangles, camera)
    assert found.dtype == np.float32 and found.shape == (size, size)
    # Rays that lie in the plane see no surface; every other pixel sees it where the
    # quad is in front. A pixel centre on the quad's shared diagonal is seen (no crack);
    # on its outer edges either answer is right.
    plane_t = plane_depth(origins, dirs, cam, plane["point"], plane["normal"])
    assert np.all(np.isfinite(found[edge & np.isfinite(plane_t) & (np.abs(plane_t) < 15.0)]))
    seen = np.isfinite(analytic)
    # A plane through a ray's origin: depth 0 or just behind, rounding decides.
    sure = ~edge & ~(np.abs(plane_t) < 1e-9)
    assert np.array_equal(np.isfinite(found)[sure], seen[sure]), (
        f"{(np.isfinite(found) != seen)[sure].sum()} pixels disagree"
    )
    both = seen & np.isfinite(found)
    assert np.allclose(found[both], analytic[both], rtol=1e-6, atol=1e-6)
    depth_per_t = dirs @ -cam[:3, 2]
    for stop in (found, analytic.astype(np.float32)):
        result = cc.render(mesh, camera, constant_tf(), method=method, opacity_threshold=1.0, stop_depth=stop)
        t_stop = np.where(np.isfinite(stop), stop.astype(np.float64) / depth_per_t, np.inf)
        expected = 1.0 - np.exp(-TAU * chord_in_front(origins, dirs, boxes, t_stop))
        # The silhouette: a ray grazing the mesh may count the grazed cells or not.
        moved = [1.0 - np.exp(-TAU * chord_in_front(origins + s, dirs, boxes, t_stop)) for s in np.eye(3) * 1e-7]
        moved += [1.0 - np.exp(-TAU * chord_in_front(origins - s, dirs, boxes, t_stop)) for s in np.eye(3) * 1e-7]
        clear = np.all([np.abs(m - expected) < 1e-6 for m in moved], axis=0)
        alpha = result.rgba[..., 3].astype(np.float64)
        assert not result.failed.any()
        err = np.abs(alpha - expected)[clear]
        assert err.max() < TOLERANCE, f"max error {err.max():.3g}"
        assert clear.sum() > 0.5 * clear.size
        # Nothing behind the stop: the Depth pass never lies behind it, and a pixel whose
        # first volume point is behind it is empty.
        drawn = np.isfinite(result.depth)
        assert np.all(result.depth[drawn] <= stop[drawn])
        empty = alpha == 0
        assert np.all(np.isinf(result.depth[empty]))


@pytest.mark.parametrize("kind", ["five", "hexahedra"])
@pytest.mark.parametrize("plane", list(PLANES))
def test_snapped_orthographic_views_stop_at_the_plane(kind, plane):
    mesh, boxes = constant_mesh(kind)
    for name, cam, count, frame in snapped_views(3.0):
        check_plane_render(mesh, boxes, cam, "orthographic", count, frame, PLANES[plane])


@pytest.mark.parametrize("method", ["eme", "me", "zsweep", "reference"])
@pytest.mark.parametrize("plane", list(PLANES))
def test_perspective_views_stop_at_the_plane(method, plane):
    mesh, boxes = constant_mesh("five")
    size = 17 if method == "reference" else 33
    for eye in [(5.3, -4.1, 6.2), (-3.0, 1.5, 1.5), (1.0, 1.0, 8.0)]:
        target = (1.0, 1.0, 0.0) if eye == (1.0, 1.0, 8.0) else (1.5, 0.5, 1.0)
        cam = look_at(eye, target, up=(0.0, 1.0, 0.0) if eye[0] == eye[1] == 1.0 else (0.0, 0.0, 1.0))
        check_plane_render(mesh, boxes, cam, "perspective", size, (-0.45, 0.45, -0.45, 0.45), PLANES[plane], method)


def test_stop_depth_composes_with_the_clip_range_and_ends_early():
    mesh, boxes = constant_mesh("five")
    cam = look_at((5.3, -4.1, 6.2), (1.5, 1.5, 1.5))
    camera = cc.Camera(cam, "perspective", 24, 24, (-0.3, 0.3, -0.3, 0.3), clip=(0.1, 8.5))
    full = cc.render(mesh, camera, constant_tf(), opacity_threshold=1.0)
    everywhere = np.full((24, 24), np.inf, np.float32)
    same = cc.render(mesh, camera, constant_tf(), opacity_threshold=1.0, stop_depth=everywhere)
    assert np.array_equal(full.rgba, same.rgba) and np.array_equal(full.depth, same.depth)
    # A stop beyond the clip end changes nothing; one in front of the volume empties it.
    far = cc.render(mesh, camera, constant_tf(), opacity_threshold=1.0, stop_depth=np.full((24, 24), 50.0, np.float32))
    assert np.array_equal(full.rgba, far.rgba)
    near = cc.render(mesh, camera, constant_tf(), opacity_threshold=1.0, stop_depth=np.full((24, 24), 2.0, np.float32))
    assert not near.rgba.any() and np.isinf(near.depth).all()
    assert near.stats["cell_steps"] < full.stats["cell_steps"] / 3


@pytest.mark.parametrize("method", cc.METHODS)
def test_a_surface_at_the_eye_hides_its_pixels_untraced(method):
    # Depth 0: the ray ends where it starts (an adaptive sample pass so ends the pixels it
    # does not refine). The first tile row (16 pixels) is skipped whole, the left columns
    # pixel by pixel: empty, and no cell counted, where the volume lies behind them.
    mesh, _ = constant_mesh("five")
    cam = look_at((5.3, -4.1, 6.2), (1.5, 1.5, 1.5))
    camera = cc.Camera(cam, "perspective", 24, 24, (-0.3, 0.3, -0.3, 0.3))
    full = cc.render(mesh, camera, constant_tf(), method=method, opacity_threshold=1.0)
    stop = np.full((24, 24), np.inf, np.float32)
    stop[:16], stop[:, :10] = 0.0, 0.0
    hidden = stop == 0.0
    result = cc.render(mesh, camera, constant_tf(), method=method, opacity_threshold=1.0, stop_depth=stop)
    assert full.rgba[hidden].any() and full.rgba[16:, :10].any()
    assert not result.rgba[hidden].any() and np.isinf(result.depth[hidden]).all()
    assert not result.cells[hidden].any() and not result.failed.any()
    for output in ("rgba", "depth", "cells"):
        assert np.array_equal(getattr(result, output)[~hidden], getattr(full, output)[~hidden])


def test_stop_depth_follows_the_camera_region():
    mesh, _ = constant_mesh("five")
    cam = look_at((5.3, -4.1, 6.2), (1.5, 1.5, 1.5))
    whole = cc.Camera(cam, "perspective", 40, 30, (-0.4, 0.4, -0.3, 0.3))
    part = cc.Camera(cam, "perspective", 40, 30, (-0.4, 0.4, -0.3, 0.3), region=(5, 3, 29, 21))
    points, triangles = PLANES["oblique"]["quad"]
    depth = cc.surface_depth(points, triangles, whole)
    sub = cc.surface_depth(points, triangles, part)
    assert sub.shape == (18, 24)
    assert np.array_equal(sub, depth[3:21, 5:29])
    a = cc.render(mesh, whole, constant_tf(), stop_depth=depth)
    b = cc.render(mesh, part, constant_tf(), stop_depth=sub)
    assert np.array_equal(b.rgba, a.rgba[3:21, 5:29])


# --- several volumes -------------------------------------------------------------------

RED, GREEN, BLUE = (1.0, 0.1, 0.1), (0.1, 1.0, 0.2), (0.2, 0.3, 1.0)


def three_boxes(kind="five"):
    mesh, boxes = constant_block(2, kind)
    return [
        Volume(mesh, boxes, affine(translation=(0.0, 0.0, 0.0)), 0.9, RED),
        Volume(mesh, boxes, affine((1.0, 1.0, 0.0), 0.6, 0.8, (1.1, 0.7, 0.4)), 1.3, GREEN),
        Volume(mesh, boxes, affine((0.2, -1.0, 0.5), -0.4, (1.4, 0.9, 1.2), (-0.5, 1.2, 1.0)), 0.6, BLUE),
    ]


def scene_views():
    yield look_at((6.0, -5.0, 5.0), (1.2, 1.2, 1.2)), "perspective", (-0.32, 0.32, -0.32, 0.32)
    yield look_at((-4.0, 6.5, 3.0), (1.2, 1.0, 1.4)), "orthographic", (-2.6, 2.6, -2.6, 2.6)


def check_scene(volumes, method, size, stop=None, views=None):
    for cam, projection, frame in views or scene_views():
        camera = cc.Camera(cam, projection, size, size, frame)
        origins, dirs = pixel_rays(cam, projection, size, size, frame)
        t_max = None
        if stop is not None:
            depth = stop(origins, dirs, cam, camera)
            t_max = np.where(np.isfinite(depth), depth.astype(np.float64) / (dirs @ -cam[:3, 2]), np.inf)
        expected, unsure = ambiguous(origins, dirs, volumes, projection, t_max)
        assert (expected[..., 3] > 0.05).sum() > size
        results = []
        for order in itertools.permutations(range(len(volumes))):
            entries = [volumes[i].entry() for i in order]
            kwargs = dict(method=method, opacity_threshold=1.0)
            if stop is not None:
                kwargs["stop_depth"] = depth
            result = cc.render_scene(entries, camera, **kwargs)
            assert not result.failed.any(), f"{method}: {result.failed.sum()} failed pixels"
            err = np.abs(result.rgba.astype(np.float64) - expected).max(axis=-1)[~unsure]
            assert err.max() < TOLERANCE, f"{method} order {order}: max error {err.max():.3g}"
            assert len(result.stats["volumes"]) == len(volumes)
            if method != "reference":
                steps = [v["cell_steps"] for v in result.stats["volumes"]]
                assert sum(steps) == result.stats["cell_steps"] == result.cells.sum()
            if stop is not None:
                drawn = np.isfinite(result.depth)
                assert np.all(result.depth[drawn] <= depth[drawn])
            results.append(result)
        assert (~unsure).sum() > 0.8 * unsure.size


@pytest.mark.parametrize("method", SCENE_METHODS)
def test_two_overlapping_boxes_mix_exactly_in_every_order(method):
    volumes = three_boxes()[:2]
    check_scene(volumes, method, 12 if method == "reference" else 28)


@pytest.mark.parametrize("method", SCENE_METHODS)
def test_three_overlapping_boxes_mix_exactly_in_every_order(method):
    volumes = three_boxes()
    check_scene(volumes, method, 10 if method == "reference" else 24)


@pytest.mark.parametrize("integration", cc.INTEGRATIONS)
def test_overlap_is_exact_with_every_integration_rule_and_hexahedra(integration):
    volumes = three_boxes("hexahedra")
    for cam, projection, frame in scene_views():
        camera = cc.Camera(cam, projection, 20, 20, frame)
        origins, dirs = pixel_rays(cam, projection, 20, 20, frame)
        expected, unsure = ambiguous(origins, dirs, volumes, projection)
        result = cc.render_scene([v.entry() for v in volumes], camera, integration=integration, opacity_threshold=1.0)
        err = np.abs(result.rgba.astype(np.float64) - expected).max(axis=-1)[~unsure]
        assert err.max() < TOLERANCE


def test_two_boxes_sharing_a_ray_give_the_exact_mix():
    # The case: two unit-density boxes sharing 1.5 units of the ray, red then blue.
    mesh, boxes = constant_block(2, "hexahedra")
    red = Volume(mesh, boxes, affine(scale=(1.0, 1.0, 1.25)), 1.0, (1.0, 0.0, 0.0))
    blue = Volume(mesh, boxes, affine(scale=(1.0, 1.0, 1.25), translation=(0.0, 0.0, -1.0)), 1.0, (0.0, 0.0, 1.0))
    cam = axis_view(2, 1.0, 10.0, np.array([0.7, 1.3, 0.0]))
    frame = (-0.1, 0.1, -0.1, 0.1)
    camera = cc.Camera(cam, "orthographic", 1, 1, frame)
    expected = expected_image(*pixel_rays(cam, "orthographic", 1, 1, frame), [red, blue])[0, 0]
    for entries in ([red.entry(), blue.entry()], [blue.entry(), red.entry()]):
        for method in SCENE_METHODS[:2] + ["reference"]:
            rgba = cc.render_scene(entries, camera, method=method, opacity_threshold=1.0).rgba[0, 0]
            assert np.abs(rgba - expected).max() < TOLERANCE, method


@pytest.mark.parametrize("method", ["eme", "me", "reference"])
def test_non_convex_volume_overlapping_a_box(method):
    from fixtures.constant_medium import hole_and_notch

    holed, holed_boxes = constant_block(3, "hexahedra" if method != "bunyk" else "five", keep=hole_and_notch)
    box, box_boxes = constant_block(1, "five")
    volumes = [
        Volume(holed, holed_boxes, affine(), 0.8, RED),
        # A rotated, stretched box through the tunnel and out of the notch.
        Volume(box, box_boxes, affine((1.0, 0.3, 0.2), 0.5, (0.8, 0.8, 3.5), (1.3, 1.1, -0.3)), 1.4, BLUE),
    ]
    views = [
        (look_at((6.5, -5.0, 7.0), (1.5, 1.5, 1.5)), "perspective", (-0.4, 0.4, -0.4, 0.4)),
        (axis_view(2, 1.0, 9.0, np.zeros(3)), "orthographic", (-0.6, 3.6, -0.6, 3.6)),
    ]
    check_scene(volumes, method, 12 if method == "reference" else 30, views=views)


@pytest.mark.parametrize("method", SCENE_METHODS)
def test_stop_depth_with_several_volumes(method):
    volumes = three_boxes()[:2] if method == "reference" else three_boxes()
    points, triangles = plane_quad((1.2, 1.0, 1.3), (0.3, -1.0, 2.0))

    def stop(origins, dirs, cam, camera):
        return cc.surface_depth(points, triangles, camera)

    check_scene(volumes, method, 10 if method == "reference" else 24, stop=stop)


@pytest.mark.parametrize("method", cc.METHODS)
def test_one_volume_through_render_scene_is_render(method):
    mesh, boxes = constant_mesh("five")
    s = np.linspace(0.0, 1.0, 64)
    tf = cc.TransferFunction(np.stack([s, 1 - s, 0.5 + 0 * s, 0.5 + s], axis=1), (0.0, 1.0), 1.5)
    field = cc.Mesh(*meshgen_points_cells(), point_scalars=np.sin(meshgen_points_cells()[0]).sum(axis=1) * 0.3 + 0.5)
    for m in (mesh, field):
        for cam, projection, frame in scene_views():
            camera = cc.Camera(cam, projection, 20, 20, frame)
            stop = cc.surface_depth(*plane_quad((1.5, 1.5, 1.5), (1.0, 2.0, 3.0)), camera)
            for kwargs in ({}, dict(stop_depth=stop), dict(opacity_threshold=0.5)):
                a = cc.render(m, camera, tf, method=method, **kwargs)
                b = cc.render_scene([(m, tf, np.eye(4))], camera, method=method, **kwargs)
                for name in ("rgba", "depth", "cells", "failed"):
                    assert np.array_equal(getattr(a, name), getattr(b, name)), name
                assert b.stats["cell_steps"] == a.stats["cell_steps"]
                assert b.stats["volumes"][0]["cell_steps"] == a.stats["cell_steps"]
                assert b.stats["bytes"] == a.stats["bytes"]


def meshgen_points_cells():
    from fixtures import meshgen

    points, cells, _ = meshgen.block(3, "five")
    return points, cells


def test_a_mesh_listed_twice_and_stats_per_volume():
    volumes = three_boxes()
    camera = cc.Camera(*next(iter([(v[0], v[1], 16, 16, v[2]) for v in scene_views()])))
    result = cc.render_scene([v.entry() for v in volumes], camera, method="me")
    stats = result.stats
    assert [set(v) >= {"cell_steps", "bytes", "bytes_total", "failed_pixels"} for v in stats["volumes"]] == [True] * 3
    assert stats["bytes"]["entry_lists"] == sum(v["bytes"]["entry_lists"] for v in stats["volumes"])
    # The same mesh seen from three places builds three views of its faces.
    assert all(v["faces_created"] > 0 for v in stats["volumes"])


@pytest.mark.parametrize("method", methods_that(lambda c: not c["several_volumes"]))
def test_zsweep_renders_one_volume_at_a_time(method):
    volumes = three_boxes()
    camera = cc.Camera(look_at((6.0, -5.0, 5.0), (1.2, 1.2, 1.2)), "perspective", 8, 8, (-0.3, 0.3, -0.3, 0.3))
    with pytest.raises(ValueError, match=method):
        cc.render_scene([v.entry() for v in volumes], camera, method=method)
    cc.render_scene([volumes[0].entry()], camera, method=method)


def test_early_termination_with_several_volumes():
    volumes = three_boxes()
    cam, projection, frame = next(scene_views())
    camera = cc.Camera(cam, projection, 24, 24, frame)
    entries = [v.entry() for v in volumes]
    full = cc.render_scene(entries, camera, opacity_threshold=1.0)
    early = cc.render_scene(entries, camera, opacity_threshold=0.3)
    alpha = full.rgba[..., 3]
    assert np.all(early.rgba[..., 3] >= np.minimum(alpha, 0.3) - 1e-6)
    assert early.stats["cell_steps"] < full.stats["cell_steps"]


# --- bad input -------------------------------------------------------------------------


def _scene():
    mesh, _ = constant_mesh("five")
    camera = cc.Camera(look_at((5.3, -4.1, 6.2), (1.5, 1.5, 1.5)), "perspective", 12, 10, (-0.3, 0.3, -0.25, 0.25))
    return mesh, camera


@pytest.mark.parametrize(
    "stop",
    [
        np.zeros((12, 10), np.float32),  # transposed
        np.zeros((10, 12, 1), np.float32),
        np.zeros((10, 12), np.float64),
        np.zeros((10, 12), np.int32),
        np.full((10, 12), np.nan, np.float32),
        np.full((10, 12), -1.0, np.float32),
        "deep",
    ],
)
def test_bad_stop_depth_is_refused_naming_it(stop):
    mesh, camera = _scene()
    with pytest.raises(ValueError, match="stop_depth"):
        cc.render(mesh, camera, constant_tf(), stop_depth=stop)
    with pytest.raises(ValueError, match="stop_depth"):
        cc.render_scene([(mesh, constant_tf(), np.eye(4))], camera, stop_depth=stop)


def test_bad_volumes_are_refused_naming_the_entry():
    mesh, camera = _scene()
    tf = constant_tf()
    good = (mesh, tf, np.eye(4))
    singular = np.eye(4)
    singular[2, 2] = 0.0
    projective = np.eye(4)
    projective[3, 0] = 0.5
    cases = [
        ([good, (mesh, tf)], ValueError, r"volumes\[1\]"),
        ([good, (mesh, tf, np.eye(4), 1)], ValueError, r"volumes\[1\]"),
        ([good, mesh], ValueError, r"volumes\[1\]"),
        ([(mesh, tf, np.eye(3))], ValueError, r"volumes\[0\]"),
        ([good, (mesh, tf, singular)], ValueError, r"volumes\[1\].*singular"),
        ([(mesh, tf, projective)], ValueError, r"volumes\[0\].*affine"),
        ([(mesh, tf, np.full((4, 4), np.nan))], ValueError, r"volumes\[0\]"),
        ([("not a mesh", tf, np.eye(4))], TypeError, r"volumes\[0\]\[0\].*Mesh"),
        ([(mesh, "not a tf", np.eye(4))], TypeError, r"volumes\[0\]\[1\]"),
        ([], ValueError, "volumes"),
    ]
    for volumes, error, message in cases:
        with pytest.raises(error, match=message):
            cc.render_scene(volumes, camera)
    with pytest.raises(TypeError, match="volumes"):
        cc.render_scene(3, camera)


def test_bad_surface_depth_input_is_refused_naming_it():
    _, camera = _scene()
    points, triangles = plane_quad((0.0, 0.0, 0.0), (0.0, 0.0, 1.0))
    with pytest.raises(ValueError, match="triangles"):
        cc.surface_depth(points, np.array([[0, 1, 4]]), camera)
    with pytest.raises(ValueError, match="triangles"):
        cc.surface_depth(points, np.array([[0, -1, 2]]), camera)
    with pytest.raises(ValueError, match="triangles"):
        cc.surface_depth(points, np.array([[0.0, 1.0, 2.0]]), camera)
    with pytest.raises(ValueError, match="triangles"):
        cc.surface_depth(points, np.array([0, 1, 2, 3]), camera)
    bad = points.copy()
    bad[1, 2] = np.inf
    with pytest.raises(ValueError, match="points"):
        cc.surface_depth(bad, triangles, camera)
    with pytest.raises(ValueError, match="points"):
        cc.surface_depth(points[:, :2], triangles, camera)
    # int32 triangles work; empty and degenerate triangles see nothing.
    assert np.isfinite(cc.surface_depth(points, triangles.astype(np.int32), camera)).any()
    assert np.isinf(cc.surface_depth(points, np.zeros((0, 3), np.int64), camera)).all()
    assert np.isinf(cc.surface_depth(points, [], camera)).all()
    assert np.isinf(cc.surface_depth(points, np.array([[0, 1, 1], [2, 2, 2]]), camera)).all()
    collinear = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0], [2.0, 2.0, 2.0]])
    assert np.isinf(cc.surface_depth(collinear, np.array([[0, 1, 2]]), camera)).all()


# --- overlapping volumes with varying fields, against the reference ---------------------


def linear_field_block(n, gradient, offset):
    """An n^3 block of tetrahedra whose field is linear (so every method interpolates it
    exactly): `gradient` . (point / n) + offset."""
    from fixtures import meshgen

    points, tets, _ = meshgen.tetrahedra(n, "five")
    return cc.Mesh(points, tets, point_scalars=(points / n) @ np.asarray(gradient) + offset)


def linear_ramp(colour_from, colour_to, density):
    """A 16-entry ramp over [0, 1]: colour from one end to the other, alpha 0.1 to 0.9."""
    s = np.linspace(0.0, 1.0, 16)
    table = np.column_stack([np.outer(1 - s, colour_from) + np.outer(s, colour_to), 0.1 + 0.8 * s])
    return cc.TransferFunction(table, (0.0, 1.0), density=density)


def smooth_overlap(n):
    """Two blocks 2 units across of n^3 cells, overlapping, with linear fields and ramps."""
    s = 2.0 / n
    return [
        (
            linear_field_block(n, (0.6, 0.3, 0.1), 0.0),
            linear_ramp((1.0, 0.2, 0.0), (0.8, 0.9, 0.1), 1.2),
            affine(scale=s),
        ),
        (
            linear_field_block(n, (-0.2, 0.5, 0.4), 0.1),
            linear_ramp((0.0, 0.3, 1.0), (0.6, 0.1, 0.9), 1.5),
            affine((1.0, 0.5, 0.2), 0.7, (1.3 * s, 0.9 * s, 1.1 * s), (0.8, 0.6, 0.4)),
        ),
    ]


SMOOTH_VIEWS = [
    (look_at((5.0, -4.0, 4.0), (1.2, 1.0, 1.0)), "perspective", (-0.3, 0.3, -0.3, 0.3)),
    (look_at((-3.5, 5.0, 2.5), (1.2, 1.0, 1.0)), "orthographic", (-1.9, 1.9, -1.9, 1.9)),
]

# Pre-integration of a 16-entry ramp agrees with the reference to about 2e-3 for one of
# these volumes alone with cells 0.5 across, 1e-3 with cells 0.25 across (measured, 20x20:
# 1.4e-3 and 2.2e-3 in the two views, then 2.2e-4 and 1.2e-3). Where the volumes overlap,
# the sub-pieces taken constant are second order for linear media: the scene must stay at
# the level of one volume alone (measured: 2.0e-3 then 7.5e-4 in the overlap, never above
# the single-volume error), and fall with the cell size (measured 0.38 of it at half size).
SMOOTH_TOLERANCE = 3e-3


@pytest.mark.parametrize("method", ["eme", "me"])
def test_overlapping_volumes_with_linear_fields_agree_with_the_reference(method):
    size = 20
    overlap_error = {}
    for n in (4, 8):
        volumes = smooth_overlap(n)
        for cam, projection, frame in SMOOTH_VIEWS:
            camera = cc.Camera(cam, projection, size, size, frame)

            def run(entries, m, camera=camera):
                return cc.render_scene(entries, camera, method=m, opacity_threshold=1.0)

            reference = run(volumes, "reference")
            alone = [run([v], "reference") for v in volumes]
            assert not reference.failed.any() and not any(a.failed.any() for a in alone)
            both = (alone[0].rgba[..., 3] > 0.05) & (alone[1].rgba[..., 3] > 0.05)
            assert both.sum() > size, "the volumes must overlap on screen"
            single = max(
                np.abs(run([v], method).rgba.astype(np.float64) - a.rgba).max() for v, a in zip(volumes, alone)
            )
            result = run(volumes, method)
            assert not result.failed.any(), f"{method}: {result.failed.sum()} failed pixels"
            err = np.abs(result.rgba.astype(np.float64) - reference.rgba).max(axis=-1)
            assert err.max() < SMOOTH_TOLERANCE, (
                f"{method} n={n} {projection}: {err.max():.3g} (one volume alone: {single:.3g})"
            )
            assert err.max() <= 1.5 * single + 1e-4, (
                f"{method} n={n} {projection}: {err.max():.3g}, one alone {single:.3g}"
            )
            overlap_error[n] = max(overlap_error.get(n, 0.0), err[both].max())
    assert overlap_error[8] < 0.6 * overlap_error[4], overlap_error
