"""Stress suite of issue 7: adversarial rays, hostile meshes, bad input.

Every case is a constant medium, so a pixel's alpha is 1 - exp(-tau * L) with L the exact
chord: a sum of unit-box chords (meshgen.box_chord) on lattice meshes, the chord of the
convex outside (stress_meshes.hull_chord) elsewhere. EME, ME and ZSweep must lose no pixel
and stay within 1e-5 of it; Bunyk is measured.

Run as a script for the table of failed pixels and max error per case and method:
    .venv/bin/python tests/test_stress.py
"""

import sys
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Callable

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

sys.path.insert(0, str(Path(__file__).parent))  # run as a script, or imported by bench/

import cellcast_core as cc
from fixtures import meshgen
from fixtures import stress_meshes as sm
from fixtures.cameras import axis_view, look_at, pixel_rays
from test_core_analytic import TAU, METHODS, ambiguous_pixels, check_alpha, hole_and_notch, snapped_views

ALL_METHODS = METHODS + ["bunyk"]
# Half a pixel of the aimed views: a power of two, so the centre pixel of three lands on
# the aimed point exactly and its neighbours miss it by a hair.
AIM = 2.0**-27


def constant_tf(tau):
    return cc.TransferFunction([[1.0, 0.5, 0.25, 1.0]], (0.0, 1.0), density=tau)


def constant_field_mesh(points, cells, *types_and_offsets, **options):
    return cc.Mesh(points, cells, *types_and_offsets, point_scalars=np.full(len(points), 0.5), **options)


# --- the analytic answers: (origins, dirs, projection) -> (alpha, ambiguous) ---

# Every small move of a ray, towards the 26 neighbours of a lattice cell.
NUDGES = np.array([d for d in np.ndindex(3, 3, 3) if d != (1, 1, 1)], dtype=np.float64) - 1.0


def grazing_rays(chord, origins, dirs, projection, size):
    """Rays whose chord jumps when they move by a ten-millionth of the mesh size (their
    origin, or for perspective their direction): they graze the outside of the mesh, an
    edge of a hole included, and either answer is right there. test_core_analytic's
    ambiguous_pixels moves rays along the axes only, which misses a ray lying on a
    reflex edge (three cubes on one side, a hole on the other): aimed rays do that."""
    base = chord(origins, dirs)
    flags = np.zeros(base.shape, bool)
    for nudge in NUDGES * 1e-7:
        if projection == "orthographic":
            moved = chord(origins + nudge * size, dirs)
        else:
            d = dirs + nudge
            moved = chord(origins, d / np.linalg.norm(d, axis=-1, keepdims=True))
        flags |= np.abs(moved - base) > 1e-5 * size
    return base, flags


def chord_answer(chord, tau, size):
    """The answer of a mesh whose chord function is known."""

    def answer(origins, dirs, projection):
        length, grazing = grazing_rays(chord, origins, dirs, projection, size)
        return 1.0 - np.exp(-tau * length), grazing

    return answer


def box_answer(boxes, size, shift=0.0):
    """Unit boxes of a lattice mesh moved by `shift` (the 1e6 offset case)."""
    return chord_answer(lambda o, d: meshgen.box_chord(o - shift, d, boxes), TAU, size)


def hull_answer(equations, tau, size):
    """A convex mesh: the chord of its outside."""
    return chord_answer(lambda o, d: sm.hull_chord(o, d, equations), tau, size)


# --- the views: (cam_to_world, projection, width, height, frame) ---


def snapped_orthographic_views(extent, shift=0.0):
    """test_core_analytic's axis views with pixel centres on every half-unit, moved."""
    views = []
    for _, cam, count, frame in snapped_views(extent):
        cam[:3, 3] += shift
        views.append((cam, "orthographic", count, count, frame))
    return views


def lattice_perspective_views(extent, shift=0.0):
    """Perspective views from lattice points, pixel directions on sixteenths: the centre
    column and row of pixels lie in face planes, the centre pixel runs along a line of
    edges, and many rays enter through vertices and edges."""
    count, step = 33, 1.0 / 16.0
    half = count / 2 * step
    views = []
    for axis, sign, centre in [(2, 1.0, (1, 1, 0)), (0, -1.0, (0, 1, 1)), (1, 1.0, (2, 0, 1))]:
        cam = axis_view(axis, sign, extent + 4.0, np.asarray(centre, dtype=np.float64))
        cam[:3, 3] += shift
        views.append((cam, "perspective", count, count, (-half, half, -half, half)))
    return views


def aimed_views(points, cells, count, seed):
    """3x3-pixel views whose centre ray goes exactly through a cell's vertex, through a
    point of the segment between two of its vertices (an edge, or a face or body diagonal
    of a hexahedron), along the line of such a segment, or inside the plane of three of
    its vertices; the eye is far outside, the projection either."""
    rng = np.random.default_rng(seed)
    size = np.ptp(points, axis=0).max()
    centre = points.mean(axis=0)
    views = []
    for _ in range(count):
        a, b, c = points[rng.choice(cells[rng.integers(len(cells))], 3, replace=False)]
        away = rng.normal(size=3)
        kind = rng.integers(4)
        if kind == 0:
            target = a
        elif kind == 1:
            target = a + (b - a) * rng.choice([0.5, 1.0 / 3.0])
        elif kind == 2:
            target, away = a, a - b
        else:
            target, away = (a + b + c) / 3.0, b - a
        eye = target + 3.0 * size * away / np.linalg.norm(away)
        assert np.linalg.norm(eye - centre) > size, "the eye must be outside the mesh"
        projection = "perspective" if rng.integers(2) else "orthographic"
        views.append((look_at(eye, target), projection, 3, 3, (-3 * AIM, 3 * AIM, -3 * AIM, 3 * AIM)))
    return views


def oblique_views(points, count, seed):
    """Perspective views of the whole mesh from random directions."""
    rng = np.random.default_rng(seed)
    size = np.ptp(points, axis=0).max()
    centre = points.min(axis=0) + np.ptp(points, axis=0) / 2
    views = []
    for _ in range(count):
        d = rng.normal(size=3)
        views.append((look_at(centre + 2.5 * size * d / np.linalg.norm(d), centre), "perspective", 32, 32, (-0.3, 0.3, -0.3, 0.3)))
    return views


# --- the cases ---


@dataclass
class Case:
    name: str
    make_mesh: Callable[[], cc.Mesh]  # called in the test, so a ValueError shows there
    views: list
    answer: Callable
    tau: float
    tetrahedral: bool

    @cached_property
    def answers(self):
        """(expected alpha, ambiguous) per view: computed once for all the methods."""
        return [self.answer(*pixel_rays(cam, p, w, h, frame), p) for cam, p, w, h, frame in self.views]


def lattice_case(name, kind, n, keep=lambda i, j, k: True, shift=0.0, seed=0):
    """A constant block of unit cubes (some kept), split as meshgen splits them."""
    if kind == "hexahedra":
        points, cells, boxes = meshgen.hexahedra(n, keep)
    else:
        points, cells, boxes = meshgen.tetrahedra(n, kind, keep)
    points = points + shift
    views = snapped_orthographic_views(n, shift) + lattice_perspective_views(n, shift) + aimed_views(points, cells, 40, seed)
    return Case(name, lambda: constant_field_mesh(points, cells), views, box_answer(boxes, n, shift), TAU, kind != "hexahedra")


def mixed_case():
    points, conn, types, offsets, boxes = meshgen.mixed()
    cells = [conn[offsets[i] : offsets[i + 1]] for i in range(len(types))]
    views = snapped_orthographic_views(3.0) + lattice_perspective_views(3.0) + aimed_views(points, cells, 40, 1)
    return Case("wedges+pyramids", lambda: constant_field_mesh(points, conn, types, offsets), views, box_answer(boxes, 3.0), TAU, False)


def hull_case(name, points, cells, equations, tau, flat_cells="error", seed=0):
    """A mesh known only by its convex outside (Delaunay, rectilinear grids)."""
    size = np.ptp(points, axis=0).max()
    views = aimed_views(points, cells, 60, seed) + oblique_views(points, 3, seed)
    return Case(name, lambda: constant_field_mesh(points, cells, flat_cells=flat_cells), views, hull_answer(equations, tau, size), tau, cells.shape[1] == 4)


def rectilinear_case(name, kind, xs, ys, zs, flat_cells="error", drop_x_layer=None):
    """meshgen's cells on a rectilinear grid: its outside is the box of its corners."""
    n = len(xs) - 1
    cells = meshgen.hexahedra(n)[1] if kind == "hexahedra" else meshgen.tetrahedra(n, kind)[1]
    if drop_x_layer is not None:
        cells = sm.drop_layer(cells, n, drop_x_layer)
    points = sm.rectilinear_points(xs, ys, zs)
    size = np.ptp(points, axis=0).max()
    return hull_case(name, points, cells, sm.box_equations(points.min(0), points.max(0)), TAU / size * 3, flat_cells)


def delaunay_case(name, cloud):
    points, tets, equations = sm.delaunay(cloud)
    # Qhull leaves a few exactly flat tetrahedra among near-cospherical points.
    return hull_case(name, points, tets, equations, TAU, flat_cells="keep", seed=3)


def inverted_case():
    points, tets, boxes = meshgen.tetrahedra(3, "six")
    tets, _ = sm.invert_some(tets, 0.5, seed=4)
    views = snapped_orthographic_views(3.0) + lattice_perspective_views(3.0) + aimed_views(points, tets, 40, 4)
    return Case("inverted half", lambda: constant_field_mesh(points, tets), views, box_answer(boxes, 3.0), TAU, True)


def warped_case():
    points, cells, boxes = meshgen.hexahedra(4)
    points = sm.jitter_interior(points, 4, 0.2, seed=7)
    views = snapped_orthographic_views(4.0) + aimed_views(points, cells, 60, 7)
    return Case("hex non-planar", lambda: constant_field_mesh(points, cells), views, box_answer(boxes, 4.0), TAU, False)


def overlap_case():
    points, cells, boxes = sm.overlapping_cubes(np.array([0.5, 0.25, 0.0]))
    views = snapped_orthographic_views(2.0) + oblique_views(points, 3, 5)
    return Case("overlap (vs union)", lambda: constant_field_mesh(points, cells), views, box_answer(boxes, 1.5), TAU, False)


GRADED = sm.graded_axis()
UNIFORM_5 = np.linspace(0.0, GRADED[-1], 6)
LAYERED = [0.0, 1.0, 1.0 + 1e-9, 2.0, 3.0]  # a layer of cells a billionth thick
COLLAPSED = [0.0, 1.0, 1.0, 2.0, 3.0]  # a layer of zero thickness
FOUR = [0.0, 1.0, 2.0, 3.0, 4.0]

CASES = {
    c.name: c
    for c in [
        # 1. rays at vertices, along edges and in face planes
        lattice_case("tets 5/hex", "five", 3),
        lattice_case("tets 6/hex", "six", 3),
        warped_case(),
        mixed_case(),
        delaunay_case("delaunay cloud", sm.random_cloud(150, seed=1)),
        delaunay_case("delaunay slivers", sm.jittered_lattice(3, 1e-6, seed=2)),
        # 2. precision
        lattice_case("offset 1e6", "five", 3, shift=np.array([1e6, -1e6, 1e6])),
        rectilinear_case("graded plates", "five", GRADED, UNIFORM_5, UNIFORM_5),
        rectilinear_case("graded cubes", "five", GRADED, GRADED, GRADED),
        rectilinear_case("nearly flat layer", "five", LAYERED, FOUR, FOUR),
        rectilinear_case("flat layer kept", "hexahedra", COLLAPSED, FOUR, FOUR, flat_cells="keep"),
        rectilinear_case("coincident vertices", "six", COLLAPSED, FOUR, FOUR, drop_x_layer=1),
        # 3. topology
        lattice_case("holes", "five", 3, hole_and_notch),
        lattice_case("components", "five", 5, sm.separated),
        lattice_case("comb", "six", 5, sm.comb),
        lattice_case("edge join", "five", 2, sm.sharing_only_an_edge),
        lattice_case("vertex join", "six", 2, sm.sharing_only_a_vertex),
        inverted_case(),
        overlap_case(),
    ]
}

def renders(case, method):
    """(result, expected alpha, ambiguous pixels) of every view of the case."""
    mesh, tf = case.make_mesh(), constant_tf(case.tau)
    for (cam, projection, width, height, frame), (expected, ambiguous) in zip(case.views, case.answers):
        camera = cc.Camera(cam, projection, width, height, frame)
        yield cc.render(mesh, camera, tf, method=method, opacity_threshold=1.0), expected, ambiguous


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("name", CASES)
def test_robust_methods_match_the_chord_on_every_case(name, method):
    for result, expected, ambiguous in renders(CASES[name], method):
        assert np.isfinite(result.rgba).all()
        if ambiguous.all():  # an aimed view that only grazes the mesh
            assert not result.failed.any()
            continue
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
    results = {name: measure(case, "bunyk") for name, case in CASES.items() if case.tetrahedral and name != "graded cubes"}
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
    seen = {m: cc.render(mesh, cc.Camera(cam, "orthographic", 4, 4, frame), constant_tf(TAU), method=m, opacity_threshold=1.0) for m in METHODS}
    chord = {m: -np.log1p(-seen[m].rgba[..., 3].astype(np.float64)) / TAU for m in METHODS}
    for m in METHODS:
        assert not seen[m].failed.any()
        np.testing.assert_allclose(chord[m], 1.5, atol=1e-5)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("projection", ["perspective", "orthographic"])
def test_camera_inside_the_mesh_sees_from_the_eye_to_the_exit(method, projection):
    points, cells, boxes = meshgen.hexahedra(3)
    cam = axis_view(2, 1.0, 0.0, (1.5, 1.5, 1.5))  # at the centre, looking down
    frame = (-0.5, 0.5, -0.5, 0.5)
    result = cc.render(constant_field_mesh(points, cells), cc.Camera(cam, projection, 3, 3, frame), constant_tf(TAU), method=method, opacity_threshold=1.0)
    origins, dirs = pixel_rays(cam, projection, 3, 3, frame)
    np.testing.assert_allclose(result.rgba[..., 3], 1.0 - np.exp(-TAU * meshgen.box_chord(origins, dirs, boxes)), atol=1e-5)


@pytest.mark.parametrize("kind", ["hexahedra", "five"])
def test_zero_volume_cells_are_refused_unless_kept(kind):
    cells = meshgen.hexahedra(4)[1] if kind == "hexahedra" else meshgen.tetrahedra(4, kind)[1]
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
    return [cc.render(mesh, cc.Camera(*view), tf, method=m, opacity_threshold=1.0) for m in METHODS]


@PROPERTY
@given(n=st.integers(1, 3), kind=st.sampled_from(["five", "six", "hexahedra"]), bits=st.integers(1, 2**27 - 1), seed=st.integers(0, 2**32 - 1))
def test_random_cell_subsets_match_the_box_chords(n, kind, bits, seed):
    def keep(i, j, k):
        return (bits >> (i + n * (j + n * k))) & 1

    assume(any(keep(i, j, k) for i in range(n) for j in range(n) for k in range(n)))
    if kind == "hexahedra":
        points, cells, boxes = meshgen.hexahedra(n, keep)
    else:
        points, cells, boxes = meshgen.tetrahedra(n, kind, keep)
    view = random_camera_on(n, np.random.default_rng(seed))
    expected, ambiguous = ambiguous_pixels(*pixel_rays(*view), boxes, view[1])
    for result in render_all_robust(constant_field_mesh(points, cells), view, constant_tf(TAU)):
        check_alpha(result, expected, ambiguous)


@PROPERTY
@given(n=st.integers(2, 4), kind=st.sampled_from(["five", "six", "hexahedra"]), amplitude=st.floats(0.0, 0.2), seed=st.integers(0, 2**32 - 1))
def test_jittered_grids_keep_their_outside_chord(n, kind, amplitude, seed):
    if kind == "hexahedra":
        points, cells, boxes = meshgen.hexahedra(n)
    else:
        points, cells, boxes = meshgen.tetrahedra(n, kind)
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
    for method in METHODS:
        result = call_or_value_error(lambda: cc.render(mesh, camera, constant_tf(TAU), method=method))
        if result is not None:
            assert np.isfinite(result.rgba).all() and not result.failed.any(), method


HOSTILE_FLOATS = st.floats(allow_nan=True, allow_infinity=True, width=64) | st.sampled_from([0.0, -0.0, 1e308, -1e308, 5e-324, 1e6])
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
    base = np.array([c for *_, c in meshgen.cube_cells(2)])[:rows] if width == 8 else meshgen.tetrahedra(2, "six")[1][:rows]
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
@given(points=garbage_points(), cells=garbage_cells(), scalars=st.none() | hnp.arrays(np.float64, st.integers(0, 30), elements=HOSTILE_FLOATS), flat=st.sampled_from(["error", "keep", "bogus"]))
def test_garbage_arrays_give_value_error_or_a_clean_render(points, cells, scalars, flat):
    mesh = call_or_value_error(lambda: cc.Mesh(points, cells, point_scalars=scalars, flat_cells=flat))
    if mesh is not None:
        assert_renders_cleanly(mesh, cc.Camera(look_at((5.0, -4.0, 6.0), (1.0, 1.0, 1.0)), "perspective", 8, 8, (-0.4, 0.4, -0.4, 0.4)))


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
        assert_renders_cleanly(mesh, cc.Camera(look_at((6.0, -4.0, 5.0), (1.5, 0.5, 1.0)), "perspective", 8, 8, (-0.5, 0.5, -0.5, 0.5)))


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
        cam = look_at(np.full(3, 1.0) + rng.uniform(-0.6, 0.6, 3) + distance * d / np.linalg.norm(d), np.full(3, 1.0) - d)
    projection = draw(st.sampled_from(["perspective", "orthographic", "fisheye"]))
    width, height = draw(st.sampled_from([0, 1, 2, 7, 16])), draw(st.sampled_from([0, 1, 3, 16]))
    frame = draw(st.sampled_from([(-0.5, 0.5, -0.5, 0.5), (-3.0, 3.0, -3.0, 3.0), (0.2, 0.2, -1.0, 1.0), (1.0, -1.0, -1.0, 1.0), (-1e-300, 1e-300, -1e-300, 1e-300), (-1e300, 1e300, -1.0, 1.0)]) | st.tuples(*[HOSTILE_FLOATS] * 4))
    region = draw(st.none() | st.tuples(*[st.integers(-2, 20)] * 4))
    clip = draw(st.none() | st.sampled_from([(0.0, np.inf), (0.1, 100.0), (5.0, 5.0), (10.0, 1.0), (-1.0, 1.0), (np.nan, 1.0)]))
    return cam, projection, width, height, frame, region, clip


@PROPERTY
@given(hostile_cameras())
def test_hostile_cameras_give_value_error_or_a_clean_render(args):
    points, cells, _ = meshgen.tetrahedra(2, "five")
    camera = call_or_value_error(lambda: cc.Camera(*args))
    if camera is not None:
        assert_renders_cleanly(constant_field_mesh(points, cells), camera)


# --- 5. the table ---


def results_table(methods=ALL_METHODS, cases=CASES):
    """{case: {method: measure(...)}} over tetrahedral cases for Bunyk."""
    return {name: {m: measure(case, m) for m in methods if m != "bunyk" or case.tetrahedral} for name, case in cases.items()}


def markdown(table, methods=ALL_METHODS):
    """Failed pixels / max error per case and method; n/a: the method takes no such
    cells; refused: the core raised ValueError building the mesh."""
    lines = ["| case | " + " | ".join(methods) + " |", "|---" * (len(methods) + 1) + "|"]
    for name, row in table.items():
        cells = []
        for m in methods:
            r = row.get(m)
            cells.append("n/a" if r is None else "refused" if "error" in r else f"{r['failed']} / {r['max_error']:.1e}")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


if __name__ == "__main__":
    print("failed pixels / max alpha error off the silhouette, per case and method")
    print(markdown(results_table()))
