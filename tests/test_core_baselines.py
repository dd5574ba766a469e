"""The paper's baselines in the same core: Bunyk et al. and ZSweep, like for like with
ME and EME (same inputs, outputs, optical model and cameras)."""

import numpy as np
import pytest

import cellcast_core as cc
from fixtures import meshgen
from fixtures.cameras import look_at, pixel_rays
from fixtures.constant_medium import snapped_views
from fixtures.data import data_file
from fixtures.methods import ROBUST_METHODS
from fixtures.smooth_field import ramp, smooth_mesh
from volume_data import read_volume

RAY_CASTERS = [m for m in cc.METHODS if m != "reference"]


def random_oblique_cameras(n, count, size, seed):
    """Perspective cameras around the block from random directions, framing it."""
    rng = np.random.default_rng(seed)
    centre = np.full(3, n / 2)
    for _ in range(count):
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        eye = centre + d * n * rng.uniform(1.8, 2.6)
        yield cc.Camera(
            look_at(eye, centre + rng.uniform(-0.1, 0.1, 3) * n), "perspective", size, size, (-0.35, 0.35, -0.35, 0.35)
        )


def test_all_methods_agree_on_oblique_views():
    """Away from vertices and edges the four methods composite the same segments; Bunyk
    may still lose a ray in single precision (counted as failed), nowhere else differs."""
    mesh, n = smooth_mesh(10)
    failed, compared = agree_on_oblique_views(mesh, random_oblique_cameras(n, 4, 80, seed=3), ramp())
    assert failed <= 0.002 * compared


def agree_on_oblique_views(mesh, cameras, tf):
    """The four methods on each camera: Bunyk's failed pixels counted, every other pixel
    within 1e-4 of EME's; returns Bunyk's failed pixels and the pixels compared."""
    failed = compared = 0
    for camera in cameras:
        images = {m: cc.render(mesh, camera, tf, method=m) for m in RAY_CASTERS}
        reference = images["eme"].rgba
        assert reference[..., 3].max() > 0.1
        for method, result in images.items():
            ok = ~result.failed
            if method in ROBUST_METHODS:
                assert not result.failed.any(), method
                np.testing.assert_allclose(result.depth, images["eme"].depth, rtol=1e-6)
            assert np.abs(result.rgba - reference)[ok].max() < 1e-4, method
        failed += int(images["bunyk"].failed.sum())
        compared += reference[..., 3].size
    return failed, compared


@pytest.mark.parametrize("grid", ["bluntfin", "comb"])
def test_all_methods_agree_on_the_paper_datasets(grid):
    path = data_file(f"paper/{grid}xyz.bin")

    volume = read_volume(path, tets=True)
    density, _ = volume.field("density")
    mesh = cc.Mesh(volume.points, volume.cells, point_scalars=density, flat_cells="keep")
    lo, hi = volume.points.min(0), volume.points.max(0)
    centre, radius = (lo + hi) / 2, np.linalg.norm(hi - lo) / 2
    rng = np.random.default_rng(11)
    cameras = []
    for _ in range(2):
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        cameras.append(
            cc.Camera(look_at(centre + 4 * radius * d, centre), "perspective", 96, 96, (-0.27, 0.27, -0.27, 0.27))
        )
    table = np.column_stack(
        [np.linspace(0, 1, 32), np.linspace(0.3, 0.8, 32), np.linspace(1, 0, 32), np.linspace(0, 1, 32)]
    )
    tf = cc.TransferFunction(table, (float(density.min()), float(density.max())), density=1.5 / radius)
    failed, compared = agree_on_oblique_views(mesh, cameras, tf)
    # Bunyk loses some rays in single precision (the paper's Table 2), few of them.
    assert failed < 0.01 * compared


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
        for method in ROBUST_METHODS:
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
        bytes_at[size] = {m: cc.render(mesh, camera, ramp(), method=m).stats["bytes"] for m in RAY_CASTERS}
    bunyk = bytes_at[64]["bunyk"]
    # Bunyk keeps every face, its parameters and referredBy, and no Use_Set.
    assert {"faces", "face_params", "referred_by", "cell_faces"} <= set(bunyk) and "use_set" not in bunyk
    assert bunyk["faces"] == mesh.info()["faces"] * 20
    # ZSweep's pixel lists grow with the image; EME's structures do not.
    assert bytes_at[256]["zsweep"]["pixel_lists"] > 8 * bytes_at[64]["zsweep"]["pixel_lists"]
    assert "faces_vec" not in bytes_at[64]["eme"]
