"""View culling (issue 28): a Mesh built for views (`Mesh(views=...)`) drops the cells no ray
of theirs reaches, and renders those views bit for bit as the whole mesh does: colour,
depth, the Cells pass and failed rays, under every method, on the stress cases and on
random cameras (perspective and orthographic, inside the mesh, border regions, clip
ranges, a camera path over several frames, a placed volume)."""

import numpy as np
import pytest

import cellcast_core as cc
from fixtures import meshgen
from fixtures.cameras import look_at
from fixtures.constant_medium import constant_field_mesh, constant_tf
from fixtures.stress_cases import CASES

METHODS = ["eme", "me", "bunyk", "zsweep", "reference"]


def same_images(a, b):
    """Whether two results are the same to the bit: colour, depth, cells traversed, failed."""
    return all(
        np.array_equal(x, y)
        for x, y in [
            (a.rgba.view(np.uint32), b.rgba.view(np.uint32)),
            (a.depth.view(np.uint32), b.depth.view(np.uint32)),
            (a.cells, b.cells),
            (a.failed, b.failed),
        ]
    )


def camera(args):
    cam, projection, width, height, frame, *rest = args
    region, clip = (rest + [None, None])[:2]
    return cc.Camera(cam, projection, width, height, frame, region=region, clip=clip)


def methods_for(tetrahedral):
    return [m for m in METHODS if tetrahedral or m != "bunyk"]


@pytest.mark.parametrize("name", CASES)
def test_stress_cases_render_the_same_culled(name):
    """Every view of every stress case (rays through vertices, along edges, in face planes,
    most of them 3x3-pixel close-ups that keep a few cells): the mesh culled to that view
    renders it as the whole mesh, under every method; the reference on a sixth of them
    (it is slow)."""
    case = CASES[name]
    whole, tf = case.make_mesh(), constant_tf(case.tau)
    arrays, options = case.mesh_arrays, case.mesh_options
    kept = []
    for i, view in enumerate(case.views):
        cam = camera(view)
        culled = constant_field_mesh(*arrays, **options, views=[cam])
        kept.append(culled.info()["cells"])
        for method in methods_for(case.tetrahedral):
            if method == "reference" and i % 6:
                continue
            a = cc.render(whole, cam, tf, method=method, opacity_threshold=1.0)
            b = cc.render(culled, cam, tf, method=method, opacity_threshold=1.0)
            assert same_images(a, b), f"view {i}, {method}: culled render differs"
    total = whole.info()["cells"]
    # (The overlap case's two cells are both in every view.)
    assert min(kept) < total or total == 2, "no view culled a cell: the test tests nothing"


def smooth_mesh(kind="five", cell_field=False):
    """A 6-cube block of mildly warped cells with a smooth field: colour varies everywhere."""
    if kind == "mixed":
        points, conn, types, offsets, _ = meshgen.mixed()
        arrays = (points, conn, types, offsets)
    else:
        points, cells, _ = meshgen.block(6, kind)
        arrays = (points + 0.03 * np.sin(3.0 * points[:, [1, 2, 0]]), cells, None, None)
    points = arrays[0]
    if cell_field:
        n_cells = len(arrays[2]) if arrays[2] is not None else len(arrays[1])
        return arrays, {"cell_scalars": np.linspace(0.0, 1.0, n_cells) ** 2}
    return arrays, {"point_scalars": meshgen.smooth_field(points)}


def colour_tf(field, density=1.5):
    values = next(iter(field.values()))
    table = np.array([[1.0, 0.2, 0.1, 0.3], [0.1, 0.9, 0.3, 1.5], [0.2, 0.3, 1.0, 0.6]])
    return cc.TransferFunction(table, (float(values.min()), float(values.max())), density=density)


def random_view(rng, centre, size):
    """A random camera looking at the block: near or far, perspective or orthographic,
    sometimes inside the mesh, sometimes with a border region or a clip range."""
    projection = "orthographic" if rng.random() < 0.3 else "perspective"
    inside = rng.random() < 0.25
    distance = rng.uniform(0.1, 0.4) * size if inside else rng.uniform(0.8, 3.0) * size
    direction = rng.normal(size=3)
    eye = centre + distance * direction / np.linalg.norm(direction)
    target = centre + rng.uniform(-0.4, 0.4, 3) * size
    half = rng.uniform(0.03, 0.5) if projection == "perspective" else rng.uniform(0.05, 0.6) * size
    width, height = int(rng.integers(8, 25)), int(rng.integers(8, 25))
    aspect = height / width
    frame = (-half, half, -half * aspect, half * aspect)
    region = None
    if rng.random() < 0.4:
        x0, y0 = int(rng.integers(0, width - 2)), int(rng.integers(0, height - 2))
        region = (x0, y0, int(rng.integers(x0 + 1, width + 1)), int(rng.integers(y0 + 1, height + 1)))
    clip = None
    if rng.random() < 0.3:
        start = rng.uniform(0.0, 0.5) * distance
        clip = (start, start + rng.uniform(0.3, 2.0) * size)
    return look_at(eye, target), projection, width, height, frame, region, clip


@pytest.mark.parametrize("kind,cell_field", [("five", False), ("six", True), ("hexahedra", False), ("mixed", True)])
def test_random_cameras_render_the_same_culled(kind, cell_field):
    """Random views of a block of warped cells, a point or a cell field, tetrahedra, hexahedra
    or mixed cells (50 views over the four): the mesh culled to each view renders it as the
    whole one, under every method (the reference on every fourth view)."""
    rng = np.random.default_rng(28 + len(kind))
    arrays, field = smooth_mesh(kind, cell_field)
    whole = cc.Mesh(*arrays, **field)
    tf = colour_tf(field)
    lo, hi = arrays[0].min(axis=0), arrays[0].max(axis=0)
    culled_any = False
    for i in range(13 if kind == "five" else 12):
        cam = camera(random_view(rng, (lo + hi) / 2, float(np.max(hi - lo))))
        culled = cc.Mesh(*arrays, **field, views=[cam])
        culled_any |= culled.info()["cells"] < whole.info()["cells"]
        for method in methods_for(kind in ("five", "six")):
            if method == "reference" and i % 4:
                continue
            a, b = (cc.render(m, cam, tf, method=method) for m in (whole, culled))
            assert same_images(a, b), f"view {i}, {method}: culled render differs"
    assert culled_any


def test_a_camera_path_culls_to_every_frame_and_renders_each_the_same():
    """An animated camera (five frames along a path past the block, close up): the mesh
    culled to all five keeps what any of them sees, fewer cells than the whole, and
    renders every frame as the whole mesh does."""
    arrays, field = smooth_mesh()
    whole = cc.Mesh(*arrays, **field)
    tf = colour_tf(field)
    frames = [
        cc.Camera(look_at((x, -2.0, 2.5), (x, 1.0, 1.5)), "perspective", 24, 16, (-0.2, 0.2, -0.13, 0.13))
        for x in np.linspace(1.0, 3.5, 5)
    ]
    culled = cc.Mesh(*arrays, **field, views=frames)
    one = cc.Mesh(*arrays, **field, views=frames[:1])
    assert one.info()["cells"] < culled.info()["cells"] < whole.info()["cells"]
    for method in ["eme", "zsweep"]:
        for cam in frames:
            assert same_images(cc.render(whole, cam, tf, method=method), cc.render(culled, cam, tf, method=method))


def test_a_placed_volume_culls_in_its_own_space():
    """views as (camera, mesh_to_world) pairs: the camera in the world, the volume rotated
    and scaled into it; render_scene of the culled mesh is the whole one's."""
    arrays, field = smooth_mesh()
    tf = colour_tf(field)
    c, s = np.cos(0.7), np.sin(0.7)
    placed = np.array([[2 * c, -2 * s, 0, 1.0], [2 * s, 2 * c, 0, -3.0], [0, 0, 2, 0.5], [0, 0, 0, 1]])
    cam = cc.Camera(look_at((4.0, -12.0, 9.0), (3.0, 4.0, 4.0)), "perspective", 32, 24, (-0.1, 0.1, -0.075, 0.075))
    whole = cc.Mesh(*arrays, **field)
    culled = cc.Mesh(*arrays, **field, views=[(cam, placed)])
    assert 0 < culled.info()["cells"] < whole.info()["cells"]
    a, b = (cc.render_scene([(m, tf, placed)], cam) for m in (whole, culled))
    assert same_images(a, b)
    assert b.rgba[..., 3].max() > 0.1, "the view sees the volume"


# (sampling, whether a cull to the pixel centres would lose a cell its rays cross: Filter
# Size 1.5's 16 samples lie within the pixel of margin that cull keeps, 32 of size 4 and a
# lens reach past it).
SAMPLINGS = [
    ({"samples": 16}, False),
    ({"samples": 32, "adaptive": False, "filter_size": 4.0}, True),
    ({"samples": 16, "lens": {"radius": 0.4, "focus_distance": 5.0}}, True),
    (
        {"samples": 12, "adaptive": False, "lens": {"radius": 0.6, "focus_distance": 2.5, "blades": 5, "ratio": 0.5}},
        True,
    ),
]


@pytest.mark.parametrize("sampling,tight_differs", SAMPLINGS, ids=["adaptive", "wide-filter", "lens", "polygon-lens"])
def test_sampled_and_lens_renders_cull_to_every_ray_they_cast(sampling, tight_differs):
    """A view of several samples per pixel (their rays up to Filter Size pixels off the
    centre) or through a thin lens (rays from every point of the aperture, aimed through
    the plane of focus), given as (camera, mesh_to_world, sampling): the mesh culled to it
    renders that sampling as the whole mesh does, under EME and ZSweep, close-ups and a
    border region; culled to the pixel centres only, the same close-up renders otherwise
    (so the test can see a cull too tight: the medium is thin, so rays cross the block)."""
    arrays, field = smooth_mesh()
    whole = cc.Mesh(*arrays, **field)
    tf = colour_tf(field, density=0.05)
    placed = np.eye(4)
    views = [
        # Pixels about a third of a cell wide: a filter's reach crosses cell boundaries.
        cc.Camera(look_at((2.2, -0.5, 4.5), (2.7, 2.0, 2.5)), "perspective", 8, 6, (-0.3, 0.3, -0.225, 0.225)),
        cc.Camera(
            look_at((3.0, 3.0, 9.0), (3.0, 3.0, 0.0)),
            "perspective",
            24,
            24,
            (-0.1, 0.1, -0.1, 0.1),
            region=(4, 6, 13, 15),
        ),
    ]
    differs = False
    for i, cam in enumerate(views):
        culled = cc.Mesh(*arrays, **field, views=[(cam, placed, sampling)])
        centre = cc.Mesh(*arrays, **field, views=[cam])
        assert centre.info()["cells"] <= culled.info()["cells"] < whole.info()["cells"], f"view {i}"
        for method in ["eme", "zsweep"]:
            a, b, c = (
                cc.render_scene([(m, tf, placed)], cam, method=method, **sampling) for m in (whole, culled, centre)
            )
            assert same_images(a, b), f"view {i}, {method}: culled render differs"
            assert np.array_equal(a.samples, b.samples)
            differs |= not same_images(a, c)
    assert differs == tight_differs, "a cull to the pixel centres alone rendered the same: the test tests nothing"


def test_statistics_say_how_many_cells_were_kept():
    """info() and the render's per-volume statistics give the cells kept and given; a view
    that sees none of the mesh keeps none and renders it as the whole mesh does: empty."""
    arrays, field = smooth_mesh()
    whole = cc.Mesh(*arrays, **field)
    given = whole.info()["cells"]
    assert given == 5 * 6**3 and whole.info()["cells_given"] == given
    tf = colour_tf(field)
    close = cc.Camera(look_at((1.0, 1.0, 9.0), (1.0, 1.0, 0.0)), "orthographic", 16, 16, (-0.5, 0.5, -0.5, 0.5))
    culled = cc.Mesh(*arrays, **field, views=[close])
    info = culled.info()
    # Columns of unit cubes under a 1x1 window (a pixel of margin each side): about 2x2 of 36.
    assert info["cells_given"] == given and 4 * 6 * 5 <= info["cells"] <= 9 * 6 * 5
    stats = cc.render(culled, close, tf).stats["volumes"][0]
    assert (stats["cells"], stats["cells_given"]) == (info["cells"], given)
    away = cc.Camera(look_at((1.0, 1.0, -9.0), (1.0, 1.0, -20.0)), "perspective", 8, 8, (-0.5, 0.5, -0.5, 0.5))
    empty = cc.Mesh(*arrays, **field, views=[away])
    assert empty.info()["cells"] == 0 and empty.info()["vertices"] == 0
    a, b = (cc.render(m, away, tf) for m in (whole, empty))
    assert same_images(a, b) and not b.rgba.any()


def test_bad_views_and_culled_errors_name_what_was_given():
    arrays, field = smooth_mesh()
    with pytest.raises(
        TypeError,
        match=r"views\[0\] must be a cellcast_core.Camera, a \(Camera, mesh_to_world\) pair or a \(Camera, mesh_to_world, sampling\) triple, got int",
    ):
        cc.Mesh(*arrays, **field, views=[5])
    cam = cc.Camera(np.eye(4), "perspective", 8, 8, (-1, 1, -1, 1))
    with pytest.raises(ValueError, match=r"views\[0\]\[1\] \(mesh_to_world\) must be a 4x4 matrix"):
        cc.Mesh(*arrays, **field, views=[(cam, np.eye(3))])
    with pytest.raises(
        ValueError, match=r'views\[0\]\[2\] \(sampling\) has an unknown key "sample" \(samples, filter_size'
    ):
        cc.Mesh(*arrays, **field, views=[(cam, np.eye(4), {"sample": 4})])
    with pytest.raises(ValueError, match=r"views\[0\]\[2\] \(sampling\): samples must be from 1 to 4096, got 0"):
        cc.Mesh(*arrays, **field, views=[(cam, np.eye(4), {"samples": 0})])
    with pytest.raises(ValueError, match=r"lens needs \"focus_distance\""):
        cc.Mesh(*arrays, **field, views=[(cam, np.eye(4), {"samples": 4, "lens": {"radius": 1.0}})])
    # A flat cell the view keeps is named by its index as given, not as renumbered.
    points, cells = arrays[0].copy(), np.asarray(arrays[1]).copy()
    last = len(cells) - 1
    points[cells[last, 3]] = points[cells[last, :3]].mean(axis=0)
    x, y, _ = points[cells[last]].mean(axis=0)
    high = cc.Camera(look_at((x, y, 20.0), (x, y, 0.0)), "orthographic", 8, 8, (-0.3, 0.3, -0.3, 0.3))
    with pytest.raises(
        ValueError, match=rf"cell {last} \(tetra, vertices \[{', '.join(map(str, cells[last]))}\]\) has zero volume"
    ):
        cc.Mesh(points, cells, views=[high])
