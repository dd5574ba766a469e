"""Structured hexahedral grids seen exactly along their axes (issue 13): every side face of
every cell is edge-on to the rays, rays run inside face planes, along lines of edges and
through the split diagonals of quads. EME and ME must lose no ray and draw the analytic
chord of a constant medium, and the reference's image of a smooth field.

The grids: uniform unit cubes and a rectilinear grid graded along every axis, both on
multiples of 1/4, so pixel centres 1/8 apart land on every lattice line; and a grid
graded by a non-dyadic ratio, whose inner lattice lines no pixel centre meets.
The views: orthographic along +-x, +-y, +-z with pixel centres on the lattice lines and
off them, and perspective from a lattice point outside the grid on its axis, pixel
directions on multiples of a power of two (the centre row and column lie in face planes).
"""

import numpy as np
import pytest

import cellcast_core as cc
from fixtures import meshgen
from fixtures import stress_meshes as sm
from fixtures.cameras import axis_view, pixel_rays
from fixtures.constant_medium import TAU, check_alpha, constant_field_mesh, constant_tf
from fixtures.image_error import image_error
from fixtures.methods import EITHER_INTERPOLATION
from fixtures.stress_cases import hull_answer

METHODS = EITHER_INTERPOLATION
N = 4
GRIDS = {
    "uniform": [np.arange(N + 1.0)] * 3,
    "graded": [np.array([0.0, 0.25, 0.75, 1.75, 3.75]), np.array([0.0, 2.0, 3.0, 3.5, 3.75]), np.arange(N + 1.0)],
    "geometric": [np.cumsum([0.0] + [1.3**k for k in range(N)]) / 2.0] * 3,
}
PIXEL = 1.0 / 8.0  # orthographic pixel: every multiple of 1/4 is a pixel centre


def grid_points(name):
    return sm.rectilinear_points(*GRIDS[name])


def hexahedra():
    return meshgen.hexahedra(N)[1]


def views(points, size_cap=None):
    """(name, (cam_to_world, projection, width, height, frame)) of every axis view."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    found = []
    for axis in range(3):
        for sign in (1.0, -1.0):
            tag = f"{'+' if sign > 0 else '-'}{'xyz'[axis]}"
            # Camera X and Y are world axes through the origin (X negated looking back).
            cam = axis_view(axis, sign, hi[axis] + 5.0, np.zeros(3))
            extent = max(hi[(axis + 1) % 3], hi[(axis + 2) % 3])
            count = int(round((extent + 1.0) / PIXEL)) + 1
            for where, shift in (("on", 0.0), ("off", PIXEL / 3.0)):
                a = -0.5 - PIXEL / 2.0 + shift  # centre k at -0.5 + shift + k/8
                b = a + count * PIXEL
                frame = (a, b, a, b) if sign > 0 else (-b, -a, a, b)
                found.append(
                    (f"{tag} orthographic, centres {where} the lattice", (cam, "orthographic", count, count, frame))
                )
            # Perspective from the lattice point above the grid's middle vertex, 4 past
            # its far side; directions on multiples of 1/64, the centre ones axis-aligned.
            middle = points[np.argmin(np.linalg.norm(points - (lo + hi) / 2.0, axis=1))].copy()
            middle[axis] = hi[axis] if sign > 0 else lo[axis]
            cam = axis_view(axis, sign, 4.0, middle)
            step, count = 1.0 / 64.0, 2 * int(np.ceil(0.6 * extent / 4.0 * 64.0)) + 1
            if size_cap:
                count = min(count, size_cap)
            half = count * step / 2.0
            found.append(
                (
                    f"{tag} perspective from a lattice point",
                    (cam, "perspective", count, count, (-half, half, -half, half)),
                )
            )
    return found


@pytest.mark.parametrize("grid", GRIDS)
@pytest.mark.parametrize("method", METHODS)
def test_constant_medium_matches_the_chord(grid, method):
    points = grid_points(grid)
    mesh = constant_field_mesh(points, hexahedra())
    lo, hi = points.min(axis=0), points.max(axis=0)
    size = float(np.max(hi - lo))
    answer = hull_answer(sm.box_equations(lo, hi), TAU / size * 3, size)
    tf = constant_tf(TAU / size * 3)
    degenerate = 0
    for name, view in views(points):
        result = cc.render(mesh, cc.Camera(*view), tf, method=method, opacity_threshold=1.0)
        expected, ambiguous = answer(*pixel_rays(*view), view[1])
        assert (expected > 0.5).sum() > 100, name
        try:
            check_alpha(result, expected, ambiguous)
        except AssertionError as error:
            raise AssertionError(f"{grid} {name}: {error}") from None
        degenerate += result.stats["degenerate_events"]
    assert degenerate > 0, "the views must exercise the degenerate cases"


def smooth_field(points):
    lo, hi = points.min(axis=0), points.max(axis=0)
    c = (points - lo) / (hi - lo)
    return np.sin(2.0 * c[:, 0]) * np.cos(1.5 * c[:, 1]) + 0.8 * c[:, 2]


@pytest.mark.parametrize("grid", ["uniform", "graded"])
def test_smooth_field_matches_the_reference(grid):
    """The cells' own (trilinear) interpolation, integrated exactly, against the
    independent reference: within one 8-bit level on every axis view off the silhouette
    (a ray in the plane of an external face may count the grid or not), no ray lost; EME
    and ME the same bits."""
    points = grid_points(grid)
    lo, hi = points.min(axis=0), points.max(axis=0)
    outside = hull_answer(sm.box_equations(lo, hi), TAU, float(np.max(hi - lo)))
    mesh = cc.Mesh(points, hexahedra(), point_scalars=smooth_field(points))
    table = np.column_stack(
        [np.linspace(0, 1, 8), np.linspace(0.2, 0.9, 8), np.linspace(1, 0, 8), np.linspace(0.1, 0.6, 8)]
    )
    tf = cc.TransferFunction(table, (-1.0, 2.0), density=1.0)
    # One view of each kind per axis keeps the reference's time down.
    chosen = [(name, view) for name, view in views(points, size_cap=33) if name.startswith("+") and "off" not in name]
    for name, view in chosen:
        camera = cc.Camera(*view)
        reference = cc.render(mesh, camera, tf, method="reference")
        assert not reference.failed.any() and reference.rgba[..., 3].max() > 0.3, name
        _, silhouette = outside(*pixel_rays(*view), view[1])
        judged = ~silhouette
        images = {}
        for method in METHODS:
            images[method] = cc.render(
                mesh, camera, tf, method=method, integration="exact", interpolation="cell", opacity_threshold=1.0
            )
            result = images[method]
            assert not result.failed.any(), f"{grid} {name} {method}"
            error = image_error(result.rgba[judged], reference.rgba[judged])["max_abs"]
            assert error < 1.0 / 255.0, f"{grid} {name} {method}: {error:.3g}"
        assert np.array_equal(images["eme"].rgba, images["me"].rgba), f"{grid} {name}"
