"""Hexahedra, wedges and pyramids rendered with each cell's own interpolation, the ray
casters' default (issue 13, "no silent wrong pixels"): within one 8-bit level of the
independent reference where the paper's face interpolation is measurably off, and, on one
hexahedron whose field is exactly trilinear, the analytic integral of the cubic the field
is along the ray."""

import numpy as np
import pytest

import cellcast_core as cc
from fixtures import meshgen
from fixtures.cameras import look_at
from fixtures.image_error import LEVEL, image_error
from fixtures.methods import EITHER_INTERPOLATION, methods_that


def field(points):
    """A smooth field with strong cross terms across the unit cells: the triangle split of
    a quad face, and a line between two faces, both miss them."""
    x, y, z = points.T
    return np.sin(1.3 * x) * np.cos(1.1 * y) + 0.4 * x * y * z / 8.0 + 0.3 * z


def ramp_tf(values, density=0.35):
    """A semi-transparent colour ramp over the field's range (optical depth about 1 across
    the block), steep enough that field errors show."""
    t = np.linspace(0.0, 1.0, 32)
    table = np.column_stack([t, 0.2 + 0.6 * (1.0 - np.abs(2.0 * t - 1.0)), 1.0 - t, 0.1 + 0.9 * t])
    return cc.TransferFunction(table, (float(values.min()), float(values.max())), density=density)


def sheared(points):
    """An affine map that shears every cube into the same oblique parallelepiped."""
    m = np.array([[1.0, 0.45, 0.3], [0.0, 1.0, -0.35], [0.2, 0.0, 0.9]])
    return points @ m.T


def warped(points):
    """A smooth non-affine map that leaves the block's faces in place: every inner cell a
    different twisted hexahedron with non-planar faces. (Where the volume's own boundary
    is non-planar the ray casters' boundary is its triangle split, the reference's the
    cells' own curved faces: the images then differ at the silhouette, whatever the
    interpolation.)"""
    x, y, z = points.T
    n = points.max(axis=0)
    bump = np.sin(np.pi * x / n[0]) * np.sin(np.pi * y / n[1]) * np.sin(np.pi * z / n[2])
    return points + 0.3 * bump[:, None] * np.column_stack(
        [np.sin(1.7 * y + 0.5 * z), np.sin(1.3 * z + 0.9 * x), np.cos(1.1 * x + 0.7 * y)]
    )


def oblique(points, size=28, direction=(1.0, -0.75, 0.6)):
    lo, hi = points.min(axis=0), points.max(axis=0)
    centre = (lo + hi) / 2
    eye = centre + np.asarray(direction) * 2.6 * np.linalg.norm(hi - lo)
    half = 0.16
    return cc.Camera(look_at(eye, centre), "perspective", size, size, (-half, half, -half, half))


def inner(alpha):
    """The pixels whose eight neighbours the volume covers too: away from its silhouette,
    where a ray grazing an edge or a corner can slip between the reference's steps."""
    covered = np.pad(alpha > 0, 1)
    h, w = alpha.shape
    return np.all([covered[1 + dy : 1 + dy + h, 1 + dx : 1 + dx + w] for dy in (-1, 0, 1) for dx in (-1, 0, 1)], axis=0)


def errors(mesh, camera, tf, methods=EITHER_INTERPOLATION, inner_only=False):
    """Each method's max error against the reference with the default interpolation and
    with "faces" (over the inner pixels only if asked), after checking what each render
    reports it used."""
    reference = cc.render(mesh, camera, tf, method="reference")
    assert not reference.failed.any()
    keep = inner(reference.rgba[..., 3]) if inner_only else np.ones(reference.rgba.shape[:2], bool)
    assert keep.sum() > 50
    out = {}
    for method in methods:
        default = cc.render(mesh, camera, tf, method=method, opacity_threshold=1.0)
        faces = cc.render(mesh, camera, tf, method=method, opacity_threshold=1.0, interpolation="faces")
        assert default.stats["interpolation"] == "cell"
        assert faces.stats["interpolation"] == "faces"
        assert not default.failed.any()
        out[method] = tuple(image_error(r.rgba[keep], reference.rgba[keep])["max_abs"] for r in (default, faces))
    return out


@pytest.mark.parametrize("shape", [sheared, warped])
def test_hexahedra_default_is_within_a_level_of_the_reference(shape):
    points, cells, _ = meshgen.hexahedra(4)
    points = shape(points)
    values = field(points)
    mesh = cc.Mesh(points, cells, point_scalars=values)
    for method, (default, faces) in errors(mesh, oblique(points), ramp_tf(values)).items():
        assert default < LEVEL / 2, (method, default, faces)
        # The case must show the faces' error, or it tests nothing.
        assert faces > LEVEL and faces > 5 * default, (method, default, faces)


def test_wedges_and_pyramids_default_is_within_a_level_of_the_reference():
    points, conn, types, offsets, _ = meshgen.mixed()
    # Every vertex but the pyramids' shared apex is on the boundary: shear the block
    # (faces stay planar) and move the apex off the cube's centre.
    points = sheared(points)
    points[-1] += (0.15, -0.1, 0.12)
    values = field(2.0 * points)
    mesh = cc.Mesh(points, conn, cell_types=types, offsets=offsets, point_scalars=values)
    assert set(mesh.info()["cells_by_type"]) == {"tetra", "hexahedron", "wedge", "pyramid"}
    # The lattice has points no cell uses: frame the cells. This block has concave edges
    # where some silhouette rays graze the volume; those pixels are left out.
    camera = oblique(points[np.unique(conn)], direction=(0.3, -1.0, 0.4))
    for method, (default, faces) in errors(mesh, camera, ramp_tf(values, density=1.0), inner_only=True).items():
        assert default < LEVEL / 2, (method, default, faces)
        assert faces > LEVEL and faces > 5 * default, (method, default, faces)


def test_baselines_keep_the_faces_and_refuse_the_cells():
    """ZSweep and Bunyk interpolate between faces: their default is that, and asking them
    for the cell's own is an error, not a silent faces render."""
    points, cells, _ = meshgen.hexahedra(2)
    mesh = cc.Mesh(points, cells, point_scalars=field(points))
    tf = ramp_tf(field(points))
    camera = oblique(points, 8)
    assert cc.render(mesh, camera, tf, method="zsweep").stats["interpolation"] == "faces"
    for method in methods_that(lambda c: "cell" not in c["interpolations"]):
        with pytest.raises(ValueError, match='interpolation="cell" is for the ray casters'):
            cc.render(mesh, camera, tf, method=method, interpolation="cell")


def orthographic_along(origin, direction, distance=5.0, half=1e-3):
    """A one-pixel orthographic camera whose pixel-centre ray passes through `origin`
    along `direction` (the camera sits `distance` before it)."""
    d = np.asarray(direction, float) / np.linalg.norm(direction)
    m = look_at(np.asarray(origin, float) - distance * d, origin)
    return cc.Camera(m, "orthographic", 1, 1, (-half, half, -half, half))


@pytest.mark.parametrize("integration", ["exact", "preintegrated"])
@pytest.mark.parametrize("method", ["eme", "me"])
def test_trilinear_field_along_a_diagonal_ray_is_the_cubics_integral(method, integration):
    """One unit hexahedron with the field x y z (exactly trilinear, so the cell's own
    interpolation is the field itself), a constant colour and extinction proportional to
    the field (a linear transfer function): along the ray p0 + t d the field is the cubic
    x(t) y(t) z(t), the opacity 1 - exp(-density * integral of it over the chord) and the
    colour that colour times the opacity, computed here with numpy's polynomials."""
    points, cells, _ = meshgen.hexahedra(1)
    values = points[:, 0] * points[:, 1] * points[:, 2]
    mesh = cc.Mesh(points, cells, point_scalars=values)
    colour, density = np.array([0.3, 0.6, 0.9]), 2.5
    tf = cc.TransferFunction([[*colour, 0.0], [*colour, 1.0]], (0.0, 1.0), density=density)
    p0, d = np.array([0.1, 0.2, 0.0]), np.array([0.5, 0.35, 1.0])  # enters the bottom, leaves the top at t = 1
    cubic = (
        np.polynomial.Polynomial([p0[0], d[0]])
        * np.polynomial.Polynomial([p0[1], d[1]])
        * np.polynomial.Polynomial([p0[2], d[2]])
    )
    depth = density * np.linalg.norm(d) * (cubic.integ()(1.0) - cubic.integ()(0.0))
    opacity = 1.0 - np.exp(-depth)
    expected = np.append(colour * opacity, opacity)
    assert opacity > 0.25
    rgba = cc.render(
        mesh, orthographic_along(p0, d), tf, method=method, integration=integration, opacity_threshold=1.0
    ).rgba[0, 0]
    np.testing.assert_allclose(rgba, expected, atol=1e-4 if integration == "preintegrated" else 1e-6)
    # The faces' interpolation is linear between the faces' values (0 and x y at the top):
    # visibly off here.
    faces = cc.render(
        mesh,
        orthographic_along(p0, d),
        tf,
        method=method,
        integration=integration,
        opacity_threshold=1.0,
        interpolation="faces",
    ).rgba[0, 0]
    assert abs(faces[3] - opacity) > 10 * LEVEL
