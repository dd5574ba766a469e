"""The paper's baselines in the same core: Bunyk et al. and ZSweep, like for like with
ME and EME (same inputs, outputs, optical model and cameras)."""

import numpy as np
import pytest

import cellcast_core as cc
import meshgen
from cameras import look_at, pixel_rays
from test_core_analytic import ambiguous_pixels, constant_mesh, constant_tf, snapped_views
from test_core_api import ramp, smooth_mesh

ALL_METHODS = ["eme", "me", "bunyk", "zsweep"]


def random_oblique_cameras(n, count, size, seed):
    """Perspective cameras around the block from random directions, framing it."""
    rng = np.random.default_rng(seed)
    centre = np.full(3, n / 2)
    for _ in range(count):
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        eye = centre + d * n * rng.uniform(1.8, 2.6)
        yield cc.Camera(look_at(eye, centre + rng.uniform(-0.1, 0.1, 3) * n), "perspective", size, size, (-0.35, 0.35, -0.35, 0.35))


def test_all_methods_agree_on_oblique_views():
    """Away from vertices and edges the four methods composite the same segments; Bunyk
    may still lose a ray in single precision (counted as failed), nowhere else differs."""
    mesh, n = smooth_mesh(10)
    for camera in random_oblique_cameras(n, 4, 80, seed=3):
        images = {m: cc.render(mesh, camera, ramp(), method=m) for m in ALL_METHODS}
        reference = images["eme"].rgba
        assert reference[..., 3].max() > 0.3
        for method, result in images.items():
            ok = ~result.failed
            assert result.failed.sum() <= 0.002 * ok.size, method
            assert np.abs(result.rgba - reference)[ok].max() < 1e-4, method
            if method != "bunyk":
                assert not result.failed.any()
                np.testing.assert_allclose(result.depth[ok], images["eme"].depth[ok], rtol=1e-6)


def test_bunyk_fails_on_degenerate_rays_where_the_others_do_not():
    """Axis views of the 5-tets-per-cube block, scaled so its coordinates are not exact
    binary fractions, put pixel centres on vertices and edges: Bunyk's single-precision
    faces disagree there and it loses pixels and gets values wrong (the paper's Table 2);
    ME, EME and ZSweep stay on the analytic answer."""
    scale = 0.1
    points, tets, boxes = meshgen.tetrahedra(3, "five")
    mesh = cc.Mesh(points * scale, tets, point_scalars=np.full(len(points), 0.5))
    tf = cc.TransferFunction([[1.0, 1.0, 1.0, 1.0]], (0.0, 1.0), density=7.0)
    failed = wrong = 0
    for name, cam, count, frame in snapped_views(3.0):
        cam = cam.copy()
        cam[:3, 3] *= scale
        frame = tuple(scale * f for f in frame)
        camera = cc.Camera(cam, "orthographic", count, count, frame)
        origins, dirs = pixel_rays(cam, "orthographic", count, count, frame)
        chord = meshgen.box_chord(origins, dirs, boxes, scale)
        expected = 1.0 - np.exp(-7.0 * chord)
        interior = chord > 0.05  # away from the silhouette, where either answer is right
        for method in ("eme", "me", "zsweep"):
            robust = cc.render(mesh, camera, tf, method=method, opacity_threshold=1.0)
            assert not robust.failed.any()
            assert np.abs(robust.rgba[..., 3] - expected)[interior].max() < 1e-5, (method, name)
        bunyk = cc.render(mesh, camera, tf, method="bunyk", opacity_threshold=1.0)
        failed += int(bunyk.failed.sum())
        wrong += int((np.abs(bunyk.rgba[..., 3] - expected)[interior] > 1e-3).sum())
    assert failed > 0 and wrong > 0, (failed, wrong)


def test_bunyk_refuses_other_cells_than_tetrahedra():
    points, conn, types, offsets, _ = meshgen.mixed()
    mesh = cc.Mesh(points, conn, types, offsets)
    camera = cc.Camera(look_at((6.0, -4.0, 5.0), (1.5, 0.5, 1.0)), "perspective", 8, 8, (-0.5, 0.5, -0.5, 0.5))
    with pytest.raises(ValueError, match=r'"bunyk" handles tetrahedral grids only .* 1 hexahedron, 2 wedge, 6 pyramid'):
        cc.render(mesh, camera, ramp(), method="bunyk")
    # ZSweep takes every cell type: faces are faces.
    assert not cc.render(mesh, camera, ramp(), method="zsweep").failed.any()


@pytest.mark.parametrize("method", ["bunyk", "zsweep"])
def test_baselines_are_identical_whatever_the_thread_count(method):
    mesh, n = smooth_mesh(8)
    camera = next(random_oblique_cameras(n, 1, 64, seed=5))
    one, three = (cc.render(mesh, camera, ramp(), method=method, threads=t) for t in (1, 3))
    assert np.array_equal(one.rgba, three.rgba) and np.array_equal(one.failed, three.failed)


def test_memory_is_counted_for_what_each_method_keeps():
    mesh, n = smooth_mesh(10)
    bytes_at = {}
    for size in (64, 256):
        camera = next(random_oblique_cameras(n, 1, size, seed=9))
        bytes_at[size] = {m: cc.render(mesh, camera, ramp(), method=m).stats["bytes"] for m in ALL_METHODS}
    bunyk = bytes_at[64]["bunyk"]
    # Bunyk keeps every face, its parameters and referredBy, and no Use_Set.
    assert {"faces", "face_params", "referred_by", "cell_faces"} <= set(bunyk) and "use_set" not in bunyk
    assert bunyk["faces"] == mesh.info()["faces"] * 20
    # ZSweep's pixel lists grow with the image; EME's structures do not.
    assert bytes_at[256]["zsweep"]["pixel_lists"] > 8 * bytes_at[64]["zsweep"]["pixel_lists"]
    assert "faces_vec" not in bytes_at[64]["eme"]
