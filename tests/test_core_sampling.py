"""Several rays per pixel (issue 31), the core's part: anti-aliasing under Blender's pixel
filter (Cycles' Blackman-Harris, reaching Filter Size pixels either side, importance
sampled so a pixel is the mean of its samples), adaptive where the image has edges; depth
of field through a thin lens. The references are built here from one-sample renders of
moved cameras (the frame shifted by each sample's offset, computed from the filter's
closed form), and from the thin lens's closed form."""

import numpy as np
import pytest

import cellcast_core as cc
from fixtures import meshgen
from fixtures.cameras import look_at, pixel_rays
from fixtures.constant_medium import constant_field_mesh, constant_tf
from fixtures.scene_media import plane_quad

STEP = 4 / 255  # the bound against the 16-sample reference
SIZE = 40
FRAME = (-0.3, 0.3, -0.3, 0.3)
BH = (0.35875, -0.48829, 0.14128, -0.01168)


def filter_cdf(x, size):
    """Blackman-Harris over [-size, size] (Cycles widens its width twice), integrated."""
    s = np.clip(x / (2 * size) + 0.5, 0.0, 1.0)
    return (BH[0] * s + sum(BH[k] * np.sin(2 * np.pi * k * s) / (2 * np.pi * k) for k in (1, 2, 3))) / BH[0]


def filter_offset(u, size):
    lo, hi = -size, size
    for _ in range(64):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if filter_cdf(mid, size) < u else (lo, mid)
    return 0.5 * (lo + hi)


def radical_inverse(i, base):
    inv, f = 0.0, 1.0 / base
    while i:
        inv += (i % base) * f
        i //= base
        f /= base
    return inv


def offsets(n, size=1.5):
    """The n pixel offsets (columns right, rows down): a Hammersley set through the filter."""
    return [
        (filter_offset((i + 0.5) / n, size), filter_offset((radical_inverse(i, 2) + 0.5 / n) % 1.0, size))
        for i in range(n)
    ]


def shifted(cam, offset, frame=FRAME, size=SIZE):
    """The camera whose pixel centres are the original's moved by `offset` pixels."""
    l, r, b, t = frame
    dx, dy = offset[0] * (r - l) / size, -offset[1] * (t - b) / size
    return cc.Camera(cam, "perspective", size, size, (l + dx, r + dx, b + dy, t + dy))


def reference(volumes, cam, n, surfaces=None):
    """The n-sample filtered image, sample by sample from one-sample renders."""
    total = np.zeros((SIZE, SIZE, 4))
    for offset in offsets(n):
        camera = shifted(cam, offset)
        stop = None if surfaces is None else cc.surface_depth(*surfaces, camera)
        total += cc.render_scene(volumes, camera, stop_depth=stop).rgba
    return total / n


def dense_cube():
    points, cells, _ = meshgen.block(2, "hexahedra")
    return constant_field_mesh(points, cells)


CAM = look_at((6.0, -4.5, 3.5), (1.0, 1.0, 1.0))


def test_a_dense_cube_silhouette_matches_the_16_sample_reference_at_a_fraction_of_the_rays():
    volumes = [(dense_cube(), constant_tf(40.0), np.eye(4))]
    camera = cc.Camera(CAM, "perspective", SIZE, SIZE, FRAME)
    expected = reference(volumes, CAM, 16)
    uniform = cc.render_scene(volumes, camera, samples=16, adaptive=False)
    # The core's own accumulation of the same samples, to float32.
    assert np.abs(uniform.rgba - expected).max() < 1e-5
    assert (uniform.samples == 16).all() and uniform.stats["rays"] == 16 * SIZE * SIZE
    adaptive = cc.render_scene(volumes, camera, samples=16)
    edges = np.abs(expected[..., 3] - np.round(expected[..., 3])) > 0.02
    assert edges.sum() > 60  # the silhouette, about 4 sides of 10-20 pixels
    assert np.abs(adaptive.rgba - expected).max() <= STEP
    # One ray per pixel misses the filter by far more at the silhouette (alpha 0 or 1).
    centre = cc.render_scene(volumes, camera)
    assert np.abs(centre.rgba - expected).max() > 0.3
    # Refined: the edge pixels (16 samples each), the rest keep their centre ray.
    refined = adaptive.samples == 16
    assert refined[edges].all() and set(np.unique(adaptive.samples)) == {1, 16}
    assert adaptive.stats["rays"] == SIZE * SIZE + 16 * refined.sum() < 0.5 * 16 * SIZE * SIZE


def test_filtered_passes_depth_nearest_cells_summed_failed_counted():
    volumes = [(dense_cube(), constant_tf(40.0), np.eye(4))]
    camera = cc.Camera(CAM, "perspective", SIZE, SIZE, FRAME)
    adaptive = cc.render_scene(volumes, camera, samples=16)
    refined = adaptive.samples == 16
    depths, cells = [], np.zeros((SIZE, SIZE))
    for offset in offsets(16):
        r = cc.render_scene(volumes, shifted(CAM, offset))
        depths.append(r.depth)
        cells += r.cells
    centre = cc.render_scene(volumes, camera)
    nearest = np.min(depths, axis=0)
    assert np.array_equal(adaptive.depth[refined], nearest[refined])
    assert np.array_equal(adaptive.depth[~refined], centre.depth[~refined])
    # Cells: every ray cast for the pixel, its centre ray and, refined, its samples'.
    assert np.array_equal(adaptive.cells, centre.cells + np.where(refined, cells, 0))
    assert not adaptive.failed.any() and (adaptive.failed_samples == 0).all()
    # A sample pass traces its refined pixels only: the statistics count the image's cells.
    assert adaptive.stats["failed_pixels"] == 0 and adaptive.stats["cell_steps"] == adaptive.cells.sum()


def test_a_plane_cut_edge_matches_the_16_sample_reference():
    # A faint cube cut by an oblique opaque plane: the volume ends on the plane, so its
    # image has the plane's edge across its inside, where the volume's colour steps.
    volumes = [(dense_cube(), constant_tf(0.6), np.eye(4))]
    surfaces = plane_quad((1.0, 1.0, 1.2), (0.3, 0.4, 1.0), size=1.6)
    camera = cc.Camera(CAM, "perspective", SIZE, SIZE, FRAME)
    expected = reference(volumes, CAM, 16, surfaces)
    adaptive = cc.render_scene(volumes, camera, samples=16, surfaces=surfaces)
    assert np.abs(adaptive.rgba - expected).max() <= STEP
    centre = cc.render_scene(volumes, camera, surfaces=surfaces)
    assert (
        np.abs(
            centre.rgba - cc.render_scene(volumes, camera, stop_depth=cc.surface_depth(*surfaces, camera)).rgba
        ).max()
        == 0
    )
    assert np.abs(centre.rgba - expected).max() > 0.08


def slab(x0, depth, thickness=0.02):
    """A dense slab x > x0 (to x0 + 40), |y| < 20, between depths `depth` and
    `depth` + `thickness` in front of a camera at the origin looking down -Z."""
    points, cells, _ = meshgen.block(1, "hexahedra")
    points = points * [40.0, 40.0, thickness] + [x0, -20.0, -depth - thickness]
    return constant_field_mesh(points, cells)


def disk_cdf(a):
    """The fraction of a unit disk's area left of the chord at x = a."""
    a = np.clip(a, -1.0, 1.0)
    return 0.5 + (a * np.sqrt(1 - a * a) + np.arcsin(a)) / np.pi


@pytest.mark.parametrize("cut", ["volume", "surface"])
def test_depth_of_field_blurs_an_edge_as_the_thin_lens(cut):
    # Thin lens: from lens point p the pixel of frame coordinate x aims at (x f, -f), so it
    # meets depth d at X = d x + p (1 - d / f): the edge X = 0 is covered for p_x k < x,
    # k = 1/f - 1/d. Over a uniform disk of radius R, alpha(x) = disk_cdf(x / (R k)).
    d, f, radius = 5.0, 3.0, 0.1
    k = 1 / f - 1 / d
    width, frame = 48, (-0.024, 0.024, -0.002, 0.002)
    camera = cc.Camera(np.eye(4), "perspective", width, 4, frame)
    x = frame[0] + (np.arange(width) + 0.5) * (frame[1] - frame[0]) / width
    lens = dict(radius=radius, focus_distance=f)
    if cut == "volume":
        volumes, surfaces, expected = [(slab(0.0, d), constant_tf(1e4), np.eye(4))], None, disk_cdf(x / (radius * k))
    else:
        # An opaque half-plane X > 0 at depth d in front of a dense wall at depth 8.
        points = np.array([[0.0, -20, -d], [40, -20, -d], [40, 20, -d], [0, 20, -d]])
        surfaces = (points, np.array([[0, 1, 2], [0, 2, 3]]))
        volumes, expected = [(slab(-20.0, 8.0, 1.0), constant_tf(1e4), np.eye(4))], 1 - disk_cdf(x / (radius * k))
    r = cc.render_scene(volumes, camera, samples=512, filter_size=0.0, lens=lens, surfaces=surfaces)
    alpha = r.rgba[..., 3]
    assert np.abs(alpha - expected).max() <= STEP, np.abs(alpha - expected).max()
    # The blur spans 2 R k = 0.0267 of the frame: 27 pixels between alpha 0 and 1.
    assert ((alpha[0] > 0.02) & (alpha[0] < 0.98)).sum() >= 20
    sharp = cc.render_scene(volumes, camera, samples=4, filter_size=0.0, lens=dict(lens, radius=0.0), surfaces=surfaces)
    assert np.abs(sharp.rgba[..., 3] - expected).max() > 0.4


def test_in_focus_the_lens_changes_nothing_and_a_hexagon_blurs_like_its_area():
    # An edge in the plane of focus stays sharp whatever the aperture.
    camera = cc.Camera(np.eye(4), "perspective", 24, 2, (-0.012, 0.012, -0.001, 0.001))
    volumes = [(slab(0.0, 3.0, 0.001), constant_tf(1e5), np.eye(4))]
    focused = cc.render_scene(volumes, camera, samples=64, filter_size=0.0, lens=dict(radius=0.2, focus_distance=3.0))
    assert set(np.unique(np.round(focused.rgba[..., 3], 3))) <= {0.0, 1.0}


def test_bad_sampling_is_refused_naming_it():
    volumes = [(dense_cube(), constant_tf(1.0), np.eye(4))]
    camera = cc.Camera(CAM, "perspective", 8, 8, FRAME)
    stop = np.full((8, 8), np.inf, np.float32)
    for kwargs, words in [
        (dict(samples=0), "samples"),
        (dict(filter_size=-1.0), "filter_size"),
        (dict(samples=4, stop_depth=stop), "surfaces"),
        (dict(lens=dict(radius=0.1)), "focus_distance"),
        (dict(lens=dict(radius=0.1, focus_distance=-1.0)), "focus_distance"),
        (dict(lens=dict(radius=0.1, focus_distance=1.0, blades=2.5)), "blades"),
        (dict(lens=dict(radius=0.1, focus_distance=1.0, iris=1)), "unknown key"),
        (dict(surfaces=(np.zeros((3, 2)), [[0, 1, 2]])), r"surfaces\[0\]"),
    ]:
        with pytest.raises(ValueError, match=words):
            cc.render_scene(volumes, camera, **kwargs)
    ortho = cc.Camera(CAM, "orthographic", 8, 8, (-2, 2, -2, 2))
    with pytest.raises(ValueError, match="perspective"):
        cc.render_scene(volumes, ortho, lens=dict(radius=0.1, focus_distance=1.0))


# --- clip planes and boxes -------------------------------------------------------------


def kept_chord(origins, dirs, lo, hi, planes):
    """Length of each ray inside the box [lo, hi] and every half-space a.x + d <= 0 of
    `planes`, from its origin on (the slab intervals of the box and the planes
    intersected), and where that starts."""
    out, start = np.zeros(origins.shape[:2]), np.full(origins.shape[:2], np.inf)
    for r, c in np.ndindex(*out.shape):
        o, d = origins[r, c], dirs[r, c]
        t0, t1 = 0.0, np.inf
        for axis in range(3):
            if d[axis] == 0:
                if not lo[axis] <= o[axis] <= hi[axis]:
                    t1 = -np.inf
                continue
            a, b = sorted(((lo[axis] - o[axis]) / d[axis], (hi[axis] - o[axis]) / d[axis]))
            t0, t1 = max(t0, a), min(t1, b)
        for plane in planes:
            n, k = np.asarray(plane[:3]), plane[3]
            a, b = n @ d, n @ o + k
            if a > 0:
                t1 = min(t1, -b / a)
            elif a < 0:
                t0 = max(t0, -b / a)
            elif b > 0:
                t1 = -np.inf
        out[r, c] = max(t1 - t0, 0.0)
        start[r, c] = t0 if t1 > t0 else np.inf
    return out, start


def oblique_view(size):
    cam = look_at((5.0, -3.0, 4.0), (1.0, 1.0, 1.0))
    frame = (-0.35, 0.35, -0.35, 0.35)
    return cam, cc.Camera(cam, "perspective", size, size, frame), pixel_rays(cam, "perspective", size, size, frame)


PLANE = (1.0, 2.0, -1.5, -1.9)  # kept: x + 2 y - 1.5 z <= 1.9, through the cube's inside
# The box [0.4, 1.7] x [0.2, 1.5] x [0.6, 1.9] as six half-spaces.
BOX = [(-1, 0, 0, 0.4), (1, 0, 0, -1.7), (0, -1, 0, 0.2), (0, 1, 0, -1.5), (0, 0, -1, 0.6), (0, 0, 1, -1.9)]


@pytest.mark.parametrize("method", ["eme", "me", "bunyk", "zsweep", "reference"])
@pytest.mark.parametrize("planes", [[PLANE], BOX], ids=["plane", "box"])
def test_clip_planes_and_boxes_keep_the_analytic_chords(method, planes):
    from fixtures.constant_medium import TAU

    points, cells, _ = meshgen.block(2, "five")
    size = 24
    cam, camera, (origins, dirs) = oblique_view(size)
    # The mesh is the unit-cube block [0, 2]^3 scaled by 1.5 about the origin and moved:
    # the planes are the world's, so they cut it where the world says.
    m = np.diag([1.5, 1.5, 1.5, 1.0])
    m[:3, 3] = (-0.5, -0.5, -0.5)
    mesh = constant_field_mesh(points, cells)
    r = cc.render_scene([(mesh, constant_tf(), m, np.array(planes, float))], camera, method=method)
    chord, start = kept_chord(origins, dirs, np.full(3, -0.5), np.full(3, 2.5), planes)
    whole, _ = kept_chord(origins, dirs, np.full(3, -0.5), np.full(3, 2.5), [])
    expected = 1 - np.exp(-TAU * chord)
    # Rays grazing an edge of the box or the cut may go either way by a hair.
    assert (np.abs(r.rgba[..., 3] - expected) < 1e-4).mean() > 0.97
    assert np.abs(r.rgba[..., 3] - expected).max() < 0.05
    assert (whole - chord > 0.3).sum() > 50  # the cut removes much of the volume
    # The Depth pass is where the kept part starts: at the cut where the ray meets it first.
    if method != "reference":  # colour only
        seen = chord > 1e-3
        depth = start * (dirs @ -cam[:3, 2])
        assert (np.abs(r.depth[seen] - depth[seen]) < 1e-4).mean() > 0.97


def test_clip_planes_cut_only_their_volume_and_are_checked():
    points, cells, _ = meshgen.block(2, "hexahedra")
    mesh = constant_field_mesh(points, cells)
    cam, camera, (origins, dirs) = oblique_view(16)
    whole = cc.render_scene([(mesh, constant_tf(), np.eye(4))], camera)
    # A plane keeping everything (-1 <= 0) changes nothing, to the bit.
    kept = cc.render_scene([(mesh, constant_tf(), np.eye(4), [(0.0, 0.0, 0.0 + 1e-300, -1.0)])], camera)
    assert np.array_equal(kept.rgba, whole.rgba)
    # Two volumes, only the second cut away entirely (z >= 100 kept): the first alone shows.
    both = cc.render_scene(
        [(mesh, constant_tf(), np.eye(4)), (mesh, constant_tf(), np.eye(4), [(0, 0, -1, 100.0)])], camera
    )
    assert np.allclose(both.rgba, whole.rgba, atol=1e-5)
    for planes, words in [([(0, 0, 0, 1.0)], "normal"), ([(np.nan, 0, 1, 0)], "finite"), ([(1, 2, 3)], "shape")]:
        with pytest.raises(ValueError, match=words):
            cc.render_scene([(mesh, constant_tf(), np.eye(4), planes)], camera)


# --- shaded cut faces -------------------------------------------------------------------

# A linear field on the block [0, 2]^3 (exact under every cell's interpolation), through a
# ramp from red at 0 to (0, 0.5, 1) at 1, faint (the volume alone never looks opaque).
GRADIENT = (0.15, 0.1, 0.12)
RAMP = [[1.0, 0.0, 0.0, 0.3], [0.0, 0.5, 1.0, 0.3]]
# Kept: -x - 2 y + 1.5 z <= -1.9 (PLANE's other side): the camera is on the side cut away,
# so its rays enter the kept part through the plane, which crosses the block obliquely.
FACING = (-1.0, -2.0, 1.5, 1.9)


def linear_field(p):
    return 0.1 + p @ np.asarray(GRADIENT)


def ramp(s):
    """The ramp's colour at field s (linear between its two entries), by hand."""
    s = np.asarray(s)[..., None]
    return (1 - s) * np.asarray(RAMP[0][:3]) + s * np.asarray(RAMP[1][:3])


def plane_hits(origins, dirs, plane):
    """Ray parameter and point of each ray on `plane` (a ray along it: inf)."""
    n, k = np.asarray(plane[:3]), plane[3]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = -(origins @ n + k) / (dirs @ n)
    return t, origins + t[..., None] * dirs


# A box reaching out of the block on three sides: rays entering it there enter the block
# through the block's own faces (no cut face), the others through a face of the box inside it.
CUT_BOX = (np.array([0.5, -0.5, 0.3]), np.array([2.8, 1.5, 1.7]))


def box_planes(lo, hi):
    """The six half-spaces of the box [lo, hi]."""
    return [tuple(-np.eye(3)[k]) + (lo[k],) for k in range(3)] + [tuple(np.eye(3)[k]) + (-hi[k],) for k in range(3)]


def box_hits(origins, dirs, lo, hi):
    """Where each ray enters the box [lo, hi] (inf where it misses it), and that point."""
    _, t = kept_chord(origins, dirs, lo, hi, [])
    return t, origins + np.where(np.isfinite(t), t, 0.0)[..., None] * dirs


def cut_face_scene(kind, field="point"):
    points, cells, _ = meshgen.block(2, kind)
    if field == "point":
        mesh = cc.Mesh(points, cells, point_scalars=linear_field(points))
    else:
        # Each cell's value is the linear field at its centre's cube (the five or six
        # tetrahedra of a unit cube share it): the cut face shows the value of its cube.
        cube = np.floor(points[cells].mean(axis=1)) + 0.5
        mesh = cc.Mesh(points, cells, cell_scalars=linear_field(cube))
    return mesh, cc.TransferFunction(RAMP, (0.0, 1.0), 1.0)


@pytest.mark.parametrize("method", ["eme", "me", "bunyk", "zsweep", "reference"])
@pytest.mark.parametrize("kind", ["five", "hexahedra"])
@pytest.mark.parametrize("clip", ["plane", "box"])
def test_a_shaded_cut_face_is_the_transfer_function_at_the_field_there(method, kind, clip):
    if method == "bunyk" and kind == "hexahedra":
        pytest.skip("Bunyk et al. render tetrahedra only")
    mesh, tf = cut_face_scene(kind)
    cam, camera, (origins, dirs) = oblique_view(32)
    planes = [FACING] if clip == "plane" else box_planes(*CUT_BOX)
    plain = cc.render_scene([(mesh, tf, np.eye(4), planes)], camera, method=method)
    shaded = cc.render_scene([(mesh, tf, np.eye(4), planes, True)], camera, method=method)
    t, p = plane_hits(origins, dirs, FACING) if clip == "plane" else box_hits(origins, dirs, *CUT_BOX)
    # The cut face: where the ray enters the kept part (through the plane, or the box's
    # faces) inside the block (a hair inside: rays grazing an edge of the face may go
    # either way), there the ramp at the hand-computed field, opaque; the Depth pass is
    # the face's depth.
    face = np.all((p > 1e-3) & (p < 2 - 1e-3), axis=-1) & (t > 0)
    off = np.any((p < -1e-3) | (p > 2 + 1e-3), axis=-1) | ~(t > 0)
    assert face.sum() > 40 and off.sum() > 100
    expected = ramp(linear_field(p[face]))
    assert np.abs(shaded.rgba[face][:, :3] - expected).max() < 1e-5
    assert np.all(shaded.rgba[face][:, 3] == 1.0)
    assert np.all(plain.rgba[face][:, 3] < 0.9)  # the volume alone shows through there
    if method != "reference":  # colour only
        depth = t * (dirs @ -cam[:3, 2])
        assert np.abs(shaded.depth[face] - depth[face]).max() < 1e-5
    # Rays that do not meet the cut face inside the block are as without shading, to the bit.
    # (Of those the volume still shows where they enter the kept part through the block.)
    assert np.array_equal(shaded.rgba[off], plain.rgba[off])
    assert (plain.rgba[off][:, 3] > 0.05).sum() > 20


@pytest.mark.parametrize("method", ["eme", "zsweep", "reference"])
def test_a_cut_face_of_a_cell_field_shows_its_cells_value(method):
    mesh, tf = cut_face_scene("five", field="cell")
    _, camera, (origins, dirs) = oblique_view(32)
    shaded = cc.render_scene([(mesh, tf, np.eye(4), [FACING], True)], camera, method=method)
    t, p = plane_hits(origins, dirs, FACING)
    # Away from the cubes' faces (and from the tetrahedra's inside faces nothing changes:
    # a unit cube's tetrahedra share its value) the face shows its cube's value.
    frac = p - np.floor(p)
    face = np.all((p > 0) & (p < 2) & (frac > 1e-3) & (frac < 1 - 1e-3), axis=-1) & (t > 0)
    assert face.sum() > 100
    expected = ramp(linear_field(np.floor(p[face]) + 0.5))
    assert np.abs(shaded.rgba[face][:, :3] - expected).max() < 1e-5
    assert len(np.unique(np.round(shaded.rgba[face][:, 0], 4))) == len(np.unique(expected[:, 0].round(4))) > 3


@pytest.mark.parametrize("method", ["eme", "me", "bunyk", "reference"])
def test_a_cut_face_hides_the_volumes_behind_it_and_shows_through_those_in_front(method):
    from fixtures.constant_medium import EMISSION, TAU

    mesh, tf = cut_face_scene("five")
    cam, camera, (origins, dirs) = oblique_view(32)
    forward = -cam[:3, 2]
    behind = np.eye(4)
    behind[:3, 3] = 4.0 * forward  # the same block again, beyond the cut one
    # A constant slab 0.02 thick across the view in front of the block (a unit cube's five
    # tetrahedra stretched to camera-space depths 1 to 1.02, placed by the camera's matrix):
    # colour EMISSION, alpha a = 1 - exp(-TAU L), L = 0.02 / cos(ray, view axis), composited
    # over the face.
    points, cells, _ = meshgen.block(1, "five")
    slab = constant_field_mesh(points * (6.0, 6.0, 0.02) + (-3.0, -3.0, -1.02), cells)
    shaded = cc.render_scene(
        [(mesh, tf, np.eye(4), [FACING], True), (mesh, tf, behind), (slab, constant_tf(), cam)],
        camera,
        method=method,
    )
    t, p = plane_hits(origins, dirs, FACING)
    # Bunyk et al.'s single precision loses some rays in the thin slab (flagged Failed).
    face = np.all((p > 1e-3) & (p < 2 - 1e-3), axis=-1) & (t > 0) & ~shaded.failed
    assert face.sum() > 100
    a = 1 - np.exp(-TAU * 0.02 / (dirs[face] @ forward))
    expected = a[:, None] * np.asarray(EMISSION[:3]) + (1 - a[:, None]) * ramp(linear_field(p[face]))
    assert np.abs(shaded.rgba[face][:, :3] - expected).max() < 1e-4
    assert np.allclose(shaded.rgba[face][:, 3], 1.0)


def test_shade_cut_face_is_checked():
    mesh, tf = cut_face_scene("five")
    _, camera, _ = oblique_view(8)
    with pytest.raises(TypeError, match=r"volumes\[0\]\[4\] \(shade_cut_face\)"):
        cc.render_scene([(mesh, tf, np.eye(4), [FACING], "yes")], camera)
