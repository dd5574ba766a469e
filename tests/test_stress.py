"""Stress suite of issue 7: adversarial rays, hostile meshes, bad input.

The cases, their views and analytic answers are in fixtures/stress_cases.py (the benchmark
renders them too: bench/stress_bench.py makes the table of wrong pixels and max error per
case and method). EME, ME and ZSweep must lose no pixel and stay within 1e-5 of the
answer; Bunyk may lose pixels (counted in `failed`), never get one wrong without saying so.
"""

import functools

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import cellcast_core as cc
from fixtures import cell_fields as cf
from fixtures import meshgen
from fixtures import stress_meshes as sm
from fixtures.cameras import axis_view, look_at, pixel_rays
from fixtures.constant_medium import TAU, ambiguous_pixels, check_alpha, constant_field_mesh, constant_tf
from fixtures.methods import ROBUST_METHODS, tetrahedra_only
from fixtures.stress_cases import CASES, COLLAPSED, FOUR, GRADED, aimed_views, hull_answer


def renders(case, method):
    """(result, expected alpha, ambiguous pixels) of every view of the case."""
    mesh, tf = case.make_mesh(), constant_tf(case.tau)
    for (cam, projection, width, height, frame), (expected, ambiguous) in zip(case.views, case.answers):
        camera = cc.Camera(cam, projection, width, height, frame)
        yield cc.render(mesh, camera, tf, method=method, opacity_threshold=1.0), expected, ambiguous


# How far a pixel not marked failed may be from the analytic alpha, per method: the
# robust methods and ZSweep in double precision; Bunyk's parameters are single precision,
# and the same bound holds for every pixel it does not mark failed.
TOLERANCES = {"eme": 1e-5, "me": 1e-5, "zsweep": 1e-5, "bunyk": 1e-5}


@pytest.mark.parametrize("method", list(TOLERANCES))
@pytest.mark.parametrize("name", CASES)
def test_every_pixel_is_right_or_marked_failed(name, method):
    """No silent wrong pixels (issue 13): on every stress case and view, every pixel off
    the silhouette is within the method's tolerance of the analytic answer, or its ray is
    counted in `failed`. A ray completes when it leaves the volume, meets its stop or
    becomes opaque; any other end of its march is a failure. EME and ME must fail no ray,
    and ZSweep, which has no failed rays, must simply be right; Bunyk et al. may fail
    rays (its single precision loses them at vertices and edges), never get one wrong
    without saying so."""
    case = CASES[name]
    if tetrahedra_only(method) and not case.tetrahedral:
        pytest.skip("Bunyk et al. take tetrahedra only")
    silent = []
    for view, (result, expected, ambiguous) in enumerate(renders(case, method)):
        assert np.isfinite(result.rgba).all()
        if method in ROBUST_METHODS:
            assert not result.failed.any(), f"view {view}: {result.failed.sum()} failed pixels"
        error = np.abs(result.rgba[..., 3].astype(np.float64) - expected)
        wrong = (error >= TOLERANCES[method]) & ~ambiguous & ~result.failed
        silent += [(view, tuple(p), float(error[tuple(p)])) for p in np.argwhere(wrong)]
        if method in ROBUST_METHODS and not ambiguous.all():
            check_alpha(result, expected, ambiguous)
    assert not silent, f"{len(silent)} wrong pixels not marked failed (view, pixel, error): {silent[:5]}"


CELL_FIELD_CASES = [name for name, case in CASES.items() if case.convex_cells]


@functools.cache
def cell_field_answers(name):
    """The case's mesh with a field per cell jumping from cell to cell, and per view the
    closed-form image with its ambiguous pixels (fixtures.cell_fields)."""
    case = CASES[name]
    points, *arrays = case.mesh_arrays
    cells = cf.cell_list(*arrays)
    values = cf.cell_values(len(cells), seed=len(name))
    medium = cf.CellMedium(points, cells, values, density=case.tau)
    answers = [medium.answer(*pixel_rays(cam, p, w, h, frame), p) for cam, p, w, h, frame in case.views]
    return values, answers


@pytest.mark.parametrize("method", list(TOLERANCES))
@pytest.mark.parametrize("name", CELL_FIELD_CASES)
def test_cell_fields_every_pixel_is_right_or_marked_failed(name, method):
    """The same with a field per cell (what finite-volume solvers write): constant in each
    cell, jumping at its faces, colour and alpha against the closed form, every pixel
    right or counted in `failed`, EME, ME and ZSweep failing none."""
    case = CASES[name]
    if tetrahedra_only(method) and not case.tetrahedral:
        pytest.skip("Bunyk et al. take tetrahedra only")
    values, answers = cell_field_answers(name)
    mesh = cc.Mesh(*case.mesh_arrays, cell_scalars=values, **case.mesh_options)
    tf = cf.transfer_function(density=case.tau)
    silent = []
    for view, ((cam, projection, width, height, frame), (expected, ambiguous)) in enumerate(zip(case.views, answers)):
        result = cc.render(
            mesh, cc.Camera(cam, projection, width, height, frame), tf, method=method, opacity_threshold=1.0
        )
        if method in ROBUST_METHODS:
            assert not result.failed.any(), f"view {view}: {result.failed.sum()} failed pixels"
        error = np.abs(result.rgba.astype(np.float64) - expected).max(axis=-1)
        wrong = (error >= TOLERANCES[method]) & ~ambiguous & ~result.failed
        silent += [(view, tuple(p), float(error[tuple(p)])) for p in np.argwhere(wrong)]
    assert not silent, f"{len(silent)} wrong pixels not marked failed (view, pixel, error): {silent[:5]}"


def graded_cells_seen_along_their_faces(method):
    """The stress suite's "graded cubes" grid (three cells 1e-6 thick between cells 1e3
    across, on every axis: stress_meshes.graded_axis) under another aimed view than the
    suite's: orthographic, 3x3 pixels 1.5e-8 apart, aimed at a vertex of the thin cells
    (stress_cases.aimed_views, seed 5, view 28). Its centre column runs within 1e-5 rad
    of the thin cells' face planes, where their crossing parameters are ill-conditioned:
    an exit lands 2.7e-6 behind the entry (the march's tolerance is 9.5e-7). Every ray
    crosses the whole block: the box's chord, alpha 0.9034 for each pixel (the hull's
    answer). (result, expected alpha, ambiguous)."""
    points = sm.rectilinear_points(GRADED, GRADED, GRADED)
    cells = meshgen.block(len(GRADED) - 1, "five")[1]
    size = np.ptp(points, axis=0).max()
    tau = TAU / size * 3
    cam, projection, width, height, frame = aimed_views(points, cells, 60, seed=5)[28]
    answer = hull_answer(sm.box_equations(points.min(0), points.max(0)), tau, size)
    expected, ambiguous = answer(*pixel_rays(cam, projection, width, height, frame), projection)
    result = cc.render(
        constant_field_mesh(points, cells),
        cc.Camera(cam, projection, width, height, frame),
        constant_tf(tau),
        method=method,
        opacity_threshold=1.0,
    )
    return result, expected, ambiguous


@pytest.mark.parametrize("method", ["eme", "me"])
def test_graded_cells_seen_along_their_faces_lose_no_ray(method):
    """There EME and ME once lost the centre column's rays after a third of their chord
    and said nothing (alpha 0.6892 against 0.9034): the exit out of a thin cell lay
    behind its entry, so the step was degenerate, its scans found no cell, and the march
    ended as if the ray had left the volume. The exit's face is the ray's way out (its
    signs are exact; only its parameter is ill-conditioned): the ray goes on across it,
    and every pixel is right."""
    result, expected, ambiguous = graded_cells_seen_along_their_faces(method)
    assert not result.failed.any(), f"{result.failed.sum()} failed pixels: {result.failed.tolist()}"
    check_alpha(result, expected, ambiguous)


def measure(case, method):
    """Failed pixels and max alpha error (off the silhouette) over every view, or the
    ValueError the core raised."""
    failed, error, pixels = 0, 0.0, 0
    try:
        for result, expected, ambiguous in renders(case, method):
            failed += int(result.failed.sum())
            pixels += result.failed.size
            error = max(error, float(np.abs(result.rgba[..., 3] - expected)[~ambiguous].max(initial=0.0)))
    except ValueError as e:
        return {"error": str(e)}
    return {"failed": failed, "max_error": error, "pixels": pixels}


def test_bunyk_is_measured_and_loses_pixels_somewhere():
    """The paper's claim, on our cases: Bunyk's face-neighbour stepping loses rays that
    hit vertices and edges. It must not crash or hang on any tetrahedral case."""
    results = {
        name: measure(case, "bunyk") for name, case in CASES.items() if case.tetrahedral and name != "graded cubes"
    }
    assert all("error" not in r for r in results.values()), results
    assert sum(r["failed"] for r in results.values()) > 0, results


def test_overlapping_cells_composite_their_union():
    """Two cubes overlapping by half along x, seen along x from the side of the moved one:
    every method composites the union (1.5), none the sum of the chords (2.0): ME and EME
    march the second cube from its entry, behind where the ray left the first, and
    composite only what lies beyond."""
    points, cells, boxes = sm.overlapping_cubes(np.array([0.5, 0.0, 0.0]))
    mesh = constant_field_mesh(points, cells)
    cam = axis_view(0, 1.0, 8.0, np.zeros(3))
    frame = (0.0, 1.0, 0.0, 1.0)
    seen = {
        m: cc.render(
            mesh, cc.Camera(cam, "orthographic", 4, 4, frame), constant_tf(TAU), method=m, opacity_threshold=1.0
        )
        for m in ROBUST_METHODS
    }
    chord = {m: -np.log1p(-seen[m].rgba[..., 3].astype(np.float64)) / TAU for m in ROBUST_METHODS}
    for m in ROBUST_METHODS:
        assert not seen[m].failed.any()
        np.testing.assert_allclose(chord[m], 1.5, atol=1e-5)


@pytest.mark.parametrize("method", ROBUST_METHODS)
@pytest.mark.parametrize("projection", ["perspective", "orthographic"])
def test_camera_inside_the_mesh_sees_from_the_eye_to_the_exit(method, projection):
    points, cells, boxes = meshgen.hexahedra(3)
    cam = axis_view(2, 1.0, 0.0, (1.5, 1.5, 1.5))  # at the centre, looking down
    frame = (-0.5, 0.5, -0.5, 0.5)
    result = cc.render(
        constant_field_mesh(points, cells),
        cc.Camera(cam, projection, 3, 3, frame),
        constant_tf(TAU),
        method=method,
        opacity_threshold=1.0,
    )
    origins, dirs = pixel_rays(cam, projection, 3, 3, frame)
    np.testing.assert_allclose(
        result.rgba[..., 3], 1.0 - np.exp(-TAU * meshgen.box_chord(origins, dirs, boxes)), atol=1e-5
    )


@pytest.mark.parametrize("kind", ["hexahedra", "five"])
def test_zero_volume_cells_are_refused_unless_kept(kind):
    cells = meshgen.block(4, kind)[1]
    points = sm.rectilinear_points(COLLAPSED, FOUR, FOUR)
    with pytest.raises(ValueError, match="zero volume"):
        constant_field_mesh(points, cells)
    assert constant_field_mesh(points, cells, flat_cells="keep").info()["flat_cells"] > 0


# --- 4. property-based: random meshes, garbage arrays, random cameras ---

# Generous deadlines (a first render builds the mesh's structures); few examples, so the
# whole file stays well under two minutes on two cores.
PROPERTY = settings(max_examples=40, deadline=2000, suppress_health_check=[HealthCheck.too_slow], derandomize=True)


def random_camera_on(n, rng):
    """A small perspective or orthographic view of [0, n]^3 from a random direction."""
    d = rng.normal(size=3)
    centre = np.full(3, n / 2.0) + rng.uniform(-0.3, 0.3, 3) * n
    cam = look_at(centre + 2.5 * n * d / np.linalg.norm(d), centre)
    if rng.integers(2):
        return cam, "perspective", 12, 12, (-0.35, 0.35, -0.35, 0.35)
    return cam, "orthographic", 12, 12, (-0.8 * n, 0.8 * n, -0.8 * n, 0.8 * n)


def render_all_robust(mesh, view, tf):
    return [cc.render(mesh, cc.Camera(*view), tf, method=m, opacity_threshold=1.0) for m in ROBUST_METHODS]


@PROPERTY
@given(
    n=st.integers(1, 3),
    kind=st.sampled_from(["five", "six", "hexahedra"]),
    bits=st.integers(1, 2**27 - 1),
    seed=st.integers(0, 2**32 - 1),
)
def test_random_cell_subsets_match_the_box_chords(n, kind, bits, seed):
    def keep(i, j, k):
        return (bits >> (i + n * (j + n * k))) & 1

    assume(any(keep(i, j, k) for i in range(n) for j in range(n) for k in range(n)))
    points, cells, boxes = meshgen.block(n, kind, keep)
    view = random_camera_on(n, np.random.default_rng(seed))
    expected, ambiguous = ambiguous_pixels(*pixel_rays(*view), boxes, view[1])
    for result in render_all_robust(constant_field_mesh(points, cells), view, constant_tf(TAU)):
        check_alpha(result, expected, ambiguous)


@PROPERTY
@given(
    n=st.integers(2, 4),
    kind=st.sampled_from(["five", "six", "hexahedra"]),
    amplitude=st.floats(0.0, 0.2),
    seed=st.integers(0, 2**32 - 1),
)
def test_jittered_grids_keep_their_outside_chord(n, kind, amplitude, seed):
    points, cells, boxes = meshgen.block(n, kind)
    mesh = constant_field_mesh(sm.jitter_interior(points, n, amplitude, seed), cells)
    # A tetrahedron turned inside out would overlap its neighbours: not a valid grid.
    assume(mesh.info()["inverted_cells"] == constant_field_mesh(points, cells).info()["inverted_cells"])
    view = random_camera_on(n, np.random.default_rng(seed))
    expected, ambiguous = ambiguous_pixels(*pixel_rays(*view), boxes, view[1])
    images = render_all_robust(mesh, view, constant_tf(TAU))
    for result in images:
        check_alpha(result, expected, ambiguous)
    assert np.array_equal(images[0].rgba, images[1].rgba), "ME and EME make the same decisions"


def call_or_value_error(make):
    """make()'s result, or None if it raised ValueError; anything else propagates."""
    try:
        return make()
    except ValueError:
        return None


def assert_renders_cleanly(mesh, camera):
    """A render is refused with ValueError, or gives a finite image without failed pixels."""
    for method in ROBUST_METHODS:
        result = call_or_value_error(lambda: cc.render(mesh, camera, constant_tf(TAU), method=method))
        if result is not None:
            assert np.isfinite(result.rgba).all() and not result.failed.any(), method


HOSTILE_FLOATS = st.floats(allow_nan=True, allow_infinity=True, width=64) | st.sampled_from(
    [0.0, -0.0, 1e308, -1e308, 5e-324, 1e6]
)
HOSTILE_INTS = st.integers(-(2**63), 2**64 - 1) | st.integers(-2, 40)
ARRAY_DTYPES = st.sampled_from([np.float64, np.float32, np.int64, np.int32, np.uint8, np.bool_, np.complex128])


@st.composite
def garbage_points(draw):
    shape = draw(st.sampled_from([(8, 3), (27, 3), (5, 3), (0, 3), (8, 2), (3, 8), (8,), (2, 3, 3)]))
    dtype = draw(ARRAY_DTYPES)
    if draw(st.booleans()):  # mostly a real lattice, with a few values spoiled
        points = meshgen.lattice(2)[: shape[0]] if shape[0] <= 27 and shape[1:] == (3,) else np.zeros(shape)
        flat = points.reshape(-1).copy()
        for i in draw(st.lists(st.integers(0, max(flat.size - 1, 0)), max_size=3)) if flat.size else []:
            flat[i] = draw(HOSTILE_FLOATS)
        points = flat.reshape(points.shape)
    else:
        points = draw(hnp.arrays(np.float64, shape, elements=HOSTILE_FLOATS))
    with np.errstate(invalid="ignore", over="ignore"):
        return points.astype(dtype) if dtype is not np.float64 else points


@st.composite
def garbage_cells(draw):
    width = draw(st.sampled_from([4, 8, 5, 6, 3, 0]))
    rows = draw(st.integers(0, 6))
    base = (
        np.array([c for *_, c in meshgen.cube_cells(2)])[:rows]
        if width == 8
        else meshgen.tetrahedra(2, "six")[1][:rows]
    )
    cells = base[:, :width] if width <= base.shape[1] else np.zeros((rows, width), np.int64)
    cells = cells.astype(object).copy()
    for r, c in draw(st.lists(st.tuples(st.integers(0, 5), st.integers(0, 7)), max_size=3)):
        if r < cells.shape[0] and c < cells.shape[1]:
            cells[r, c] = draw(HOSTILE_INTS)
    # The largest Python ints only fit unsigned 64 bits; numpy refuses what fits nothing.
    for dtype in (np.int64, np.uint64):
        try:
            return cells.astype(dtype)
        except OverflowError:
            continue
    return np.zeros((0, width), np.int64)


@PROPERTY
@given(
    points=garbage_points(),
    cells=garbage_cells(),
    scalars=st.none() | hnp.arrays(np.float64, st.integers(0, 30), elements=HOSTILE_FLOATS),
    flat=st.sampled_from(["error", "keep", "bogus"]),
)
def test_garbage_arrays_give_value_error_or_a_clean_render(points, cells, scalars, flat):
    mesh = call_or_value_error(lambda: cc.Mesh(points, cells, point_scalars=scalars, flat_cells=flat))
    if mesh is not None:
        assert_renders_cleanly(
            mesh, cc.Camera(look_at((5.0, -4.0, 6.0), (1.0, 1.0, 1.0)), "perspective", 8, 8, (-0.4, 0.4, -0.4, 0.4))
        )


@st.composite
def garbage_flat_connectivity(draw):
    """Flat connectivity of the mixed mesh with its types or offsets spoiled."""
    points, conn, types, offsets, _ = meshgen.mixed()
    types, offsets, conn = types.copy(), offsets.copy(), conn.copy()
    spoil = draw(st.sampled_from(["type", "offset", "conn", "short_offsets", "long_types"]))
    i = draw(st.integers(0, len(types) - 1))
    if spoil == "type":
        types[i] = draw(st.sampled_from([0, 1, 5, 9, 11, 15, 42, -1]))
    elif spoil == "offset":
        offsets[i] = draw(st.integers(-3, len(conn) + 100))
    elif spoil == "conn":
        conn[draw(st.integers(0, len(conn) - 1))] = draw(st.integers(-5, 10**12))
    elif spoil == "short_offsets":
        offsets = offsets[:-1]
    else:
        types = np.append(types, 10)
    return points, conn, types, offsets


@PROPERTY
@given(garbage_flat_connectivity())
def test_garbage_mixed_connectivity_gives_value_error_or_a_clean_render(arrays):
    points, conn, types, offsets = arrays
    mesh = call_or_value_error(lambda: constant_field_mesh(points, conn, types, offsets))
    if mesh is not None:
        assert_renders_cleanly(
            mesh, cc.Camera(look_at((6.0, -4.0, 5.0), (1.5, 0.5, 1.0)), "perspective", 8, 8, (-0.5, 0.5, -0.5, 0.5))
        )


@st.composite
def hostile_cameras(draw):
    """(cam_to_world, projection, width, height, frame, region, clip): sane ones around
    the 2^3 block, inside it, far away or degenerate, and garbage."""
    kind = draw(st.sampled_from(["outside", "inside", "far", "garbage", "singular"]))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    if kind == "garbage":
        cam = draw(hnp.arrays(np.float64, (4, 4), elements=HOSTILE_FLOATS))
        if draw(st.booleans()):
            cam[3] = (0.0, 0.0, 0.0, 1.0)
    elif kind == "singular":
        cam = look_at((5.0, 4.0, 3.0), (1.0, 1.0, 1.0))
        cam[:3, draw(st.integers(0, 2))] = 0.0
    else:
        distance = {"outside": 5.0, "inside": 0.0, "far": 1e9}[kind]
        d = rng.normal(size=3)
        cam = look_at(
            np.full(3, 1.0) + rng.uniform(-0.6, 0.6, 3) + distance * d / np.linalg.norm(d), np.full(3, 1.0) - d
        )
    projection = draw(st.sampled_from(["perspective", "orthographic", "fisheye"]))
    width, height = draw(st.sampled_from([0, 1, 2, 7, 16])), draw(st.sampled_from([0, 1, 3, 16]))
    frame = draw(
        st.sampled_from(
            [
                (-0.5, 0.5, -0.5, 0.5),
                (-3.0, 3.0, -3.0, 3.0),
                (0.2, 0.2, -1.0, 1.0),
                (1.0, -1.0, -1.0, 1.0),
                (-1e-300, 1e-300, -1e-300, 1e-300),
                (-1e300, 1e300, -1.0, 1.0),
            ]
        )
        | st.tuples(*[HOSTILE_FLOATS] * 4)
    )
    region = draw(st.none() | st.tuples(*[st.integers(-2, 20)] * 4))
    clip = draw(
        st.none() | st.sampled_from([(0.0, np.inf), (0.1, 100.0), (5.0, 5.0), (10.0, 1.0), (-1.0, 1.0), (np.nan, 1.0)])
    )
    return cam, projection, width, height, frame, region, clip


@PROPERTY
@given(hostile_cameras())
def test_hostile_cameras_give_value_error_or_a_clean_render(args):
    points, cells, _ = meshgen.tetrahedra(2, "five")
    camera = call_or_value_error(lambda: cc.Camera(*args))
    if camera is not None:
        assert_renders_cleanly(constant_field_mesh(points, cells), camera)


# --- ZSweep on FEM-like hexahedra with warped quads (issue 13) ---

FEM_MESHES = {
    "twisted beam": lambda: meshgen.mapped_hexahedra((3, 3, 8), meshgen.twisted_beam),
    "warped shell": lambda: meshgen.mapped_hexahedra((3, 8, 4), meshgen.warped_shell, jitter=0.3, seed=1),
    "graded jittered": lambda: meshgen.mapped_hexahedra((5, 4, 4), meshgen.graded, jitter=0.3, seed=1),
}


def fem_views(points, size):
    """The six exact axis views of the whole mesh and three perspective ones."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    centre, extent = (lo + hi) / 2, float(np.ptp(points, axis=0).max())
    half = 0.6 * extent
    views = [
        (axis_view(axis, sign, 3 * extent, centre), "orthographic", size, size, (-half, half, -half, half))
        for axis in range(3)
        for sign in (1.0, -1.0)
    ]
    rng = np.random.default_rng(0)
    for _ in range(3):
        d = rng.normal(size=3)
        views.append(
            (
                look_at(centre + 2.5 * extent * d / np.linalg.norm(d), centre),
                "perspective",
                size,
                size,
                (-0.3, 0.3, -0.3, 0.3),
            )
        )
    return views


@pytest.mark.parametrize("name", FEM_MESHES)
def test_zsweep_takes_the_chords_the_ray_casters_take_through_warped_hexahedra(name):
    """A hexahedron whose quads are warped is not convex once they are split into
    triangles: a ray may leave it through one triangle of a folded quad and come back in
    through the other (past a sliver of the neighbour, or of the outside on the boundary).
    The ray casters march each cell's chord, first hit to last, the field linear along it;
    ZSweep took each stretch between two hits in the cell that a point-in-cell test gave
    its midpoint, which dropped stretches outside the folded triangles, kept others (the
    cell's trilinear shape held them) and bent the field at the sliver's faces: up to 0.09
    off on a perspective view of the twisted beam and 0.008 on an axis view of the graded
    one. It now takes the same chords: the same image as EME and ME, on a smooth field."""
    points, cells = FEM_MESHES[name]()
    scalars = meshgen.smooth_field(points)
    mesh = cc.Mesh(points, cells, point_scalars=scalars)
    assert mesh.info()["inverted_cells"] == 0
    table = [[1.0, 0.2, 0.1, 0.2], [0.2, 1.0, 0.3, 1.0], [0.1, 0.3, 1.0, 0.5]]
    tf = cc.TransferFunction(
        table, (float(scalars.min()), float(scalars.max())), density=3.0 / float(np.ptp(points, axis=0).max())
    )
    for view in fem_views(points, 64):
        # The faces' interpolation, ZSweep's only one (the ray casters' default is the cell's).
        images = {
            m: cc.render(
                mesh, cc.Camera(*view), tf, method=m, opacity_threshold=1.0, integration="exact", interpolation="faces"
            )
            for m in ROBUST_METHODS
        }
        for m, image in images.items():
            assert not image.failed.any(), m
        assert images["eme"].rgba[..., 3].max() > 0.3
        np.testing.assert_allclose(images["zsweep"].rgba, images["eme"].rgba, atol=1e-6)
        np.testing.assert_allclose(images["me"].rgba, images["eme"].rgba, atol=1e-6)
