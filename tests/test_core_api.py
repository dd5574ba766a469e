"""The core's Python API: determinism across threads, the memory the paper counts,
progress and cancel, and the errors bad input gets."""

import numpy as np
import pytest

import cellcast_core as cc
from fixtures import meshgen
from fixtures.cameras import look_at
from fixtures.smooth_field import ramp, smooth_mesh


def oblique_camera(n, size):
    cam = look_at((2.2 * n, -1.6 * n, 1.9 * n), (n / 2, n / 2, n / 2))
    return cc.Camera(cam, "perspective", size, size, (-0.32, 0.32, -0.32, 0.32))


@pytest.mark.parametrize("method", ["eme", "me"])
def test_images_are_identical_whatever_the_thread_count(method):
    mesh, n = smooth_mesh()
    camera = oblique_camera(n, 96)
    images = [cc.render(mesh, camera, ramp(), method=method, threads=t) for t in (1, 2, 3)]
    assert [r.stats["threads"] for r in images] == [1, 2, 3]
    for r in images[1:]:
        assert np.array_equal(r.rgba, images[0].rgba)
        assert np.array_equal(r.depth, images[0].depth)
        assert np.array_equal(r.cells, images[0].cells)


def test_me_and_eme_give_identical_images_and_me_reuses_its_faces():
    mesh, n = smooth_mesh()
    first = oblique_camera(n, 64)
    eme = cc.render(mesh, first, ramp(), method="eme")
    me = cc.render(mesh, first, ramp(), method="me")
    assert np.array_equal(eme.rgba, me.rgba) and np.array_equal(eme.cells, me.cells)
    assert eme.rgba[..., 3].max() > 0.5
    created = me.stats["faces_created"]
    # Another view: the faces already met are kept (their parameters recomputed), and
    # the picture still matches EME's exactly.
    other = cc.Camera(
        look_at((-1.5 * n, 2.5 * n, 1.2 * n), (n / 2, n / 2, n / 2)), "perspective", 64, 64, (-0.3, 0.3, -0.3, 0.3)
    )
    me2 = cc.render(mesh, other, ramp(), method="me")
    assert me2.stats["faces_created"] >= created
    assert np.array_equal(me2.rgba, cc.render(mesh, other, ramp(), method="eme").rgba)
    # The same view again creates nothing new.
    me3 = cc.render(mesh, other, ramp(), method="me")
    assert me3.stats["faces_created"] == me2.stats["faces_created"]


def test_memory_eme_flat_me_faces_vec_grows():
    """Paper section 5: EME's memory stays almost constant with image size, while ME's
    Faces_VEC grows with the faces the rays meet."""
    n = 24
    points, tets, _ = meshgen.tetrahedra(n, "five")
    field = points[:, 0] / n
    totals, faces_vec = {}, {}
    cam = look_at((2.2 * n, -1.6 * n, 1.9 * n), (n / 2, n / 2, n / 2))
    for size in (128, 1024):
        # A distant view: at 128^2 the rays are sparser than the cells, as for the
        # paper's datasets, so they meet only some of the faces.
        camera = cc.Camera(cam, "perspective", size, size, (-2.5, 2.5, -2.5, 2.5))
        eme = cc.render(cc.Mesh(points, tets, point_scalars=field), camera, ramp(0.2), method="eme")
        me = cc.render(cc.Mesh(points, tets, point_scalars=field), camera, ramp(0.2), method="me")
        assert "faces_vec" not in eme.stats["bytes"] and "triangular_faces" not in eme.stats["bytes"]
        totals[size] = eme.stats["bytes_total"]
        faces_vec[size] = me.stats["bytes"]["faces_vec"]
        assert eme.stats["bytes_total"] == sum(v for k, v in eme.stats["bytes"].items() if k != "image")
        assert eme.stats["bytes"]["image"] == size * size * (16 + 4 + 4 + 1)  # rgba, depth, cells, failed
    assert abs(totals[1024] - totals[128]) / totals[128] < 0.05, totals
    assert faces_vec[1024] > 2 * faces_vec[128], faces_vec


def test_mesh_info_counts_faces_like_table_1():
    points, tets, _ = meshgen.tetrahedra(3, "five")
    info = cc.Mesh(points, tets).info()
    # 27 cubes x 5 tets; every boundary square is two triangles.
    assert info["cells"] == 135 and info["cells_by_type"] == {"tetra": 135}
    assert info["boundary_faces"] == 6 * 9 * 2
    assert info["faces"] == (4 * 135 + info["boundary_faces"]) // 2
    assert set(info["bytes"]) == {"points_vec", "cells_vec", "scalars", "use_set", "face_neighbors", "boundary_faces"}
    # The Use_Set is built when a render first needs it (ZSweep always does).
    assert info["bytes"]["use_set"] == 0
    mesh = cc.Mesh(points, tets)
    cc.render(
        mesh,
        cc.Camera(look_at((5, 4, 3), (1.5, 1.5, 1.5)), "perspective", 8, 8, (-1, 1, -1, 1)),
        ramp(),
        method="zsweep",
    )
    assert mesh.info()["bytes"]["use_set"] == 4 * (len(points) + 1) + 4 * 4 * 135
    points, conn, types, offsets, _ = meshgen.mixed()
    mixed = cc.Mesh(points, conn, types, offsets).info()
    assert mixed["cells_by_type"] == {"tetra": 6, "hexahedron": 1, "wedge": 2, "pyramid": 6}


def test_progress_is_reported_and_can_cancel():
    mesh, n = smooth_mesh(16)
    seen = []
    done = cc.render(mesh, oblique_camera(n, 512), ramp(), progress=lambda f: seen.append(f))
    assert seen[-1] == 1.0 and not done.stats["cancelled"]
    assert all(0.0 <= f <= 1.0 for f in seen) and seen == sorted(seen)

    calls = []

    def stop(fraction):
        calls.append(fraction)
        return False

    cancelled = cc.render(mesh, oblique_camera(n, 1024), ramp(), threads=1, progress=stop)
    assert cancelled.stats["cancelled"] and len(calls) == 1
    assert cancelled.rgba[..., 3].sum() < done.rgba[..., 3].sum() * 4  # most tiles never ran

    def fail(fraction):
        raise KeyError("stop here")

    with pytest.raises(KeyError, match="stop here"):
        cc.render(mesh, oblique_camera(n, 1024), ramp(), threads=1, progress=fail)


TET = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(points=TET[:, :2], cells=[[0, 1, 2, 3]]), r"points must have shape \(N, 3\)"),
        (dict(points=[["a", "b", "c"]] * 4, cells=[[0, 1, 2, 3]]), "points must be an array of numbers"),
        (dict(points=TET[:3], cells=[[0, 1, 2, 2]]), "at least 4 points"),
        (dict(points=TET, cells=[[0, 1, 2, 7]]), "cell 0 refers to vertex 7"),
        (dict(points=TET, cells=[[0, 1, 2, -1]]), "cell 0 refers to vertex -1"),
        (dict(points=TET, cells=[[0.0, 1, 2, 3]]), "cells must be an array of integers"),
        (dict(points=TET, cells=[[0, 1, 2]]), r"cells must have shape \(M, 4\)"),
        (dict(points=np.vstack([TET[:3], [np.nan, 0, 1]]), cells=[[0, 1, 2, 3]]), r"points\[3\] is not finite"),
        (dict(points=np.vstack([TET, [0.5, 0.5, 0]]), cells=[[0, 1, 2, 3], [0, 1, 2, 4]]), "cell 1 .* has zero volume"),
        (dict(points=TET, cells=[[0, 1, 1, 3]]), "cell 0 uses vertex 1 twice"),
        (
            dict(points=TET, cells=[0, 1, 2, 3], cell_types=[5], offsets=[0, 4]),
            "cell 0 has unsupported VTK cell type 5",
        ),
        (dict(points=TET, cells=[0, 1, 2, 3], cell_types=[10], offsets=[0, 3]), "offsets must start at 0 and end"),
        (
            dict(points=TET, cells=[0, 1, 2, 3], cell_types=[12], offsets=[0, 4]),
            "cell 0 is a hexahedron with 4 vertices",
        ),
        (dict(points=TET, cells=[0, 1, 2, 3], cell_types=[10]), "need offsets"),
        (
            dict(points=TET, cells=[[0, 1, 2, 3]], point_scalars=[1.0, 2.0]),
            "point_scalars has 2 values but the mesh has 4 points",
        ),
        (
            dict(points=TET, cells=[[0, 1, 2, 3]], cell_scalars=[1.0, 2.0]),
            "cell_scalars has 2 values but the mesh has 1 cells",
        ),
        (dict(points=TET, cells=[[0, 1, 2, 3]], point_scalars=[0.0] * 4, cell_scalars=[0.0]), "not both"),
    ],
)
def test_bad_meshes_get_a_value_error_naming_the_problem(kwargs, message):
    with pytest.raises(ValueError, match=message):
        cc.Mesh(**kwargs)


def test_flat_cells_are_refused_or_kept_on_request():
    """Structured CFD grids collapse rows of points (the paper's Blunt Fin has 77 flat
    tetrahedra once split): with flat_cells="keep" they are counted and rays cross them."""
    points, tets, boxes = meshgen.tetrahedra(2, "six")
    # A flat tetrahedron lying in the top face z = 2, glued onto two top triangles' vertices.
    top = np.flatnonzero(points[:, 2] == 2.0)[:4]
    flat = np.vstack([tets, top])
    with pytest.raises(ValueError, match=r"cell 48 .* has zero volume; pass flat_cells=\"keep\""):
        cc.Mesh(points, flat)
    kept = cc.Mesh(points, flat, point_scalars=np.full(len(points), 0.5), flat_cells="keep")
    assert kept.info()["flat_cells"] == 1
    plain = cc.Mesh(points, tets, point_scalars=np.full(len(points), 0.5))
    camera = oblique_camera(2, 24)
    a, b = cc.render(plain, camera, ramp()), cc.render(kept, camera, ramp())
    assert not b.failed.any()
    np.testing.assert_allclose(a.rgba, b.rgba, atol=1e-6)
    with pytest.raises(ValueError, match="flat_cells must be"):
        cc.Mesh(points, tets, flat_cells="drop")


def test_a_mesh_over_the_memory_budget_is_refused_before_it_is_built():
    points, tets, _ = meshgen.tetrahedra(6, "five")
    info = cc.Mesh(points, tets).info()
    needed = sum(info["bytes"][k] for k in ("points_vec", "cells_vec", "use_set", "face_neighbors"))
    with pytest.raises(ValueError, match=r"needs about 0\.\d+ GiB .* more than the memory budget of 0\.00 GiB"):
        cc.Mesh(points, tets, memory_budget=needed // 2)
    cc.Mesh(points, tets, memory_budget=2 * needed)  # enough


def test_an_image_too_large_for_memory_is_refused_before_rendering():
    camera = cc.Camera(look_at((2, 2, 2), (0, 0, 0)), "perspective", 65536, 65536, (-1, 1, -1, 1))
    with pytest.raises(ValueError, match=r"a 65536x65536 image needs 100\.0 GiB"):
        cc.render(cc.Mesh(TET, [[0, 1, 2, 3]]), camera, ramp())


def test_nonfinite_scalars_render_transparent_and_are_counted():
    points, tets, _ = meshgen.tetrahedra(2, "six")
    field = np.full(len(points), 0.5)
    field[:3] = [np.nan, np.inf, -np.inf]
    mesh = cc.Mesh(points, tets, point_scalars=field)
    assert mesh.info()["nonfinite_scalars"] == 3
    result = cc.render(mesh, oblique_camera(2, 16), ramp())
    assert np.isfinite(result.rgba).all() and not result.failed.any()


@pytest.mark.parametrize(
    "args, message",
    [
        ((np.eye(3), "perspective", 4, 4, (-1, 1, -1, 1)), "4x4"),
        ((np.zeros((4, 4)), "perspective", 4, 4, (-1, 1, -1, 1)), "affine|singular"),
        ((np.diag([1.0, 0.0, 1.0, 1.0]), "perspective", 4, 4, (-1, 1, -1, 1)), "singular"),
        ((np.full((4, 4), np.nan), "perspective", 4, 4, (-1, 1, -1, 1)), "not finite"),
        ((np.eye(4), "fisheye", 4, 4, (-1, 1, -1, 1)), "projection must be"),
        ((np.eye(4), "perspective", 0, 4, (-1, 1, -1, 1)), "at least one pixel"),
        ((np.eye(4), "perspective", 4, 4, (1, -1, -1, 1)), "left < right"),
        ((np.eye(4), "perspective", 4, 4, (-1, 1, -1, 1), (0, 0, 5, 4)), "region"),
        ((np.eye(4), "perspective", 4, 4, (-1, 1, -1, 1), (2, 2, 2, 4)), "region"),
    ],
)
def test_bad_cameras_get_a_value_error(args, message):
    with pytest.raises(ValueError, match=message):
        cc.Camera(*args)


def test_bad_render_settings_get_a_value_error():
    mesh = cc.Mesh(TET, [[0, 1, 2, 3]])
    camera = cc.Camera(look_at((2, 2, 2), (0, 0, 0)), "perspective", 8, 8, (-1, 1, -1, 1))
    tf = ramp()
    with pytest.raises(ValueError, match='unknown method "bunyk2"'):
        cc.render(mesh, camera, tf, method="bunyk2")
    with pytest.raises(ValueError, match="opacity_threshold"):
        cc.render(mesh, camera, tf, opacity_threshold=0.0)
    with pytest.raises(ValueError, match="low < high"):
        cc.TransferFunction([[1, 1, 1, 1]], (1.0, 1.0))
    with pytest.raises(ValueError, match=r"shape \(K, 4\)"):
        cc.TransferFunction([[1, 1, 1]], (0.0, 1.0))
    with pytest.raises(ValueError, match="density"):
        cc.TransferFunction([[1, 1, 1, 1]], (0.0, 1.0), density=np.nan)


def test_camera_inside_the_mesh_does_not_fail():
    """A camera inside the volume sees from its eye on (the start cell is located), and
    no traversal is lost (tests/test_stress.py checks the values)."""
    mesh, n = smooth_mesh(6)
    camera = cc.Camera(look_at((3.1, 2.9, 3.05), (0.0, 0.0, 0.0)), "perspective", 32, 32, (-1, 1, -1, 1))
    result = cc.render(mesh, camera, ramp())
    assert not result.failed.any() and (result.rgba[..., 3] > 0).all()


@pytest.mark.parametrize("method", cc.METHODS)
def test_each_method_does_what_its_capabilities_say(method):
    """cellcast_core.METHOD_CAPABILITIES, which the add-on's menus, the fixtures and the
    benchmarks read, against what a render does: the interpolations taken (the others
    refused, naming those that take them), the default, the rules and the cell types."""
    can = cc.METHOD_CAPABILITIES[method]
    points, conn, types, offsets, _ = meshgen.mixed()
    mixed = cc.Mesh(points, conn, types, offsets, point_scalars=points[:, 0])
    tets, n = smooth_mesh()
    camera = oblique_camera(n, 8)
    assert cc.render(tets, camera, ramp(), method=method).stats["interpolation"] == can["default_interpolation"]
    for interpolation in ("faces", "cell"):
        if interpolation in can["interpolations"]:
            assert (
                cc.render(tets, camera, ramp(), method=method, interpolation=interpolation).stats["interpolation"]
                == interpolation
            )
        else:
            takers = [m for m in cc.METHODS if interpolation in cc.METHOD_CAPABILITIES[m]["interpolations"]]
            with pytest.raises(
                ValueError, match=f'interpolation="{interpolation}" is for the ray casters "{takers[0]}"'
            ):
                cc.render(tets, camera, ramp(), method=method, interpolation=interpolation)
    for integration in can["integrations"]:
        assert (
            cc.render(tets, camera, ramp(), method=method, integration=integration).stats["integration"] == integration
        )
    every_type = set(mixed.info()["cells_by_type"])
    assert set(can["cell_types"]) <= every_type
    if set(can["cell_types"]) == every_type:
        assert not cc.render(mixed, oblique_camera(1, 8), ramp(), method=method).failed.all()
    else:
        with pytest.raises(ValueError, match=f'"{method}" handles tetrahedral grids only'):
            cc.render(mixed, oblique_camera(1, 8), ramp(), method=method)
