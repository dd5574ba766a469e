"""Images at any density, 10^0 to 10^9, and on a logarithmic scale over 44 decades: past full
opacity every integration rule stops its steps (integration.rs, `visible_part`), so the
picture must stay the closed form's however dense the medium, and the field's spans on a
logarithmic scale are as fine as each span's own field needs (cell_segment.rs), which must
keep them within the reference.

Closed forms through one cell seen by one orthographic pixel looking up +z (as in
test_core_integration.py): the ray crosses a unit hexahedron or the tetrahedron's chord of
0.6 (through (0.2, 0.2) it leaves by x + y + z = 1 at z = 0.6), the field s = z."""

import math

import numpy as np
import pytest
from scipy.special import erfcx

import cellcast_core as cc
from fixtures import meshgen
from fixtures.cameras import axis_view

HEX = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]], float)
TET = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
CELLS = {"hexahedron": (HEX, [list(range(8))], (0.3, 0.6), 1.0), "tetrahedron": (TET, [[0, 1, 2, 3]], (0.2, 0.2), 0.6)}
DENSITIES = [10.0**k for k in range(10)]
# Colour and opacity at the two ends of the transfer function's range [0, 1].
LOW = (0.9, 0.2, 0.1, 0.5)
HIGH = (0.1, 0.4, 1.0, 3.0)


def looking_up(x, y, half=0.05):
    """An orthographic one-pixel camera below the cell looking up +z, centred on (x, y)."""
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = (1, 0, 0), (0, -1, 0), (0, 0, -1), (0, 0, -10)
    return cc.Camera(m, "orthographic", 1, 1, (x - half, x + half, -y - half, -y + half))


def render_cell(cell, tf, integration, **options):
    points, cells, (x, y), _ = CELLS[cell]
    mesh = cc.Mesh(points, cells, point_scalars=points[:, 2])
    return cc.render(mesh, looking_up(x, y), tf, integration=integration, **options).rgba[0, 0].astype(np.float64)


@pytest.mark.parametrize("cell", CELLS)
@pytest.mark.parametrize("integration", cc.INTEGRATIONS)
@pytest.mark.parametrize("density", DENSITIES)
def test_a_uniform_medium_is_beer_lambert_at_any_density(cell, integration, density):
    """One colour and one extinction: alpha = 1 - exp(-density L), colour = alpha times the
    emitted colour, for every rule (the average of two equal ends is exact). From 10^2 on the
    pixel is opaque: alpha 1 and the emitted colour, to float32 rounding."""
    colour, chord = np.array([0.8, 0.3, 0.55]), CELLS[cell][3]
    tf = cc.TransferFunction([[*colour, 1.0]], (0.0, 1.0), density=density)
    rgba = render_cell(cell, tf, integration, opacity_threshold=1.0)
    alpha = -math.expm1(-density * chord)
    np.testing.assert_allclose(rgba, [*(alpha * colour), alpha], rtol=1e-6, atol=1e-7)


def linear_medium(density, length):
    """Premultiplied colour and alpha of a segment whose field runs from 0 to `length` over
    `length` (s = z) through the transfer function linear from LOW to HIGH: with extinction
    a + b x and colour c0 + g x along it, C = c0 - c(L) T(L) + g * integral_0^L T(x) dx,
    T(x) = exp(-(a x + b x^2 / 2)) (by parts). The integral, in the scaled complementary
    error function erfcx(z) = exp(z^2) erfc(z) so that it does not overflow at any density:
    sqrt(pi / (2 b)) (erfcx(z0) - T(L) erfcx(z1)), z0 = a / sqrt(2 b), z1 = (a + b L) / sqrt(2 b)."""
    low, high = np.array(LOW), np.array(HIGH)
    c0, c1 = low[:3], low[:3] + (high[:3] - low[:3]) * length
    a, b = density * low[3], density * (high[3] - low[3])
    transparency = math.exp(-(a * length + b * length * length / 2))
    root = math.sqrt(2 * b)
    integral = math.sqrt(math.pi / (2 * b)) * (erfcx(a / root) - transparency * erfcx((a + b * length) / root))
    return np.append(c0 - c1 * transparency + (c1 - c0) / length * integral, 1 - transparency)


@pytest.mark.parametrize("cell", CELLS)
@pytest.mark.parametrize("density", DENSITIES)
def test_a_linear_medium_is_its_closed_form_at_any_density(cell, density):
    """Colour and extinction both vary along the ray. The exact rule is the closed form to
    1e-6 at every density; the pre-integration table's (colour per opacity, bilinear over
    its scalar samples and linear between lengths two to an octave) to 1e-3, as at density 1
    (test_core_integration.py). At 10^9 the pixel is the colour where the ray enters, LOW's:
    what lies behind the first 10^-9 of the chord does not show."""
    tf = cc.TransferFunction([LOW, HIGH], (0.0, 1.0), density=density)
    expected = linear_medium(density, CELLS[cell][3])
    np.testing.assert_allclose(render_cell(cell, tf, "exact", opacity_threshold=1.0), expected, atol=1e-6)
    np.testing.assert_allclose(render_cell(cell, tf, "preintegrated", opacity_threshold=1.0), expected, atol=1e-3)
    if density == 1e9:
        np.testing.assert_allclose(expected, [*LOW[:3], 1.0], atol=1e-8)


@pytest.mark.parametrize("integration", cc.INTEGRATIONS)
def test_an_opaque_block_shows_its_front_at_any_density(integration):
    """A block of tetrahedra whose field rises along the view (0 at the top face, 1 at the
    bottom), the default early termination on: each pixel is the transfer function's colour
    at the front face, LOW's, with alpha 1, from the density where a cell's first hundredth
    is opaque to 10^9 (nothing behind it is reached)."""
    n, size = 4, 12
    points, tets, _ = meshgen.tetrahedra(n, "five")
    mesh = cc.Mesh(points, tets, point_scalars=1.0 - points[:, 2] / n)
    cam = axis_view(2, 1.0, n + 5.0, np.zeros(3))  # above the block, looking down z
    camera = cc.Camera(cam, "orthographic", size, size, (0.1, n - 0.1, 0.1, n - 0.1))
    for density in (1e4, 1e6, 1e9):
        tf = cc.TransferFunction([LOW, HIGH], (0.0, 1.0), density=density)
        rgba = cc.render(mesh, camera, tf, integration=integration).rgba
        # The average of the first segment's two ends is off by half its colour change.
        colour_tolerance = 0.5 * np.abs(np.subtract(HIGH[:3], LOW[:3])).max() if integration == "average" else 1e-3
        np.testing.assert_allclose(rgba[..., 3], 1.0, atol=1e-6)
        np.testing.assert_allclose(rgba[..., :3], np.broadcast_to(LOW[:3], rgba[..., :3].shape), atol=colour_tolerance)


DECADES = 44.0  # the room fire's mixture fraction spans 43.8 decades (8e-45 .. 0.52)


def ramp(entries=256):
    """RGBA: red rises, blue falls and opacity rises across the table; green peaks mid-way
    (a bend there: the exact rule splits at it)."""
    t = np.linspace(0.0, 1.0, entries)
    return np.column_stack([t, 0.2 + 0.6 * (1.0 - np.abs(2.0 * t - 1.0)), 1.0 - t, 0.05 + 0.9 * t])


def decades_block(with_zeros):
    """A 4^3 block of hexahedra viewed straight down z, the field spanning 44 decades along
    the rays and not linear in the cells; `with_zeros`: a corner of the block at 0, below
    the logarithmic range (as where a fire's mixture fraction is none), so that cells rise
    from 0 to 10^-10 and more."""
    n = 4
    points, hexes, _ = meshgen.hexahedra(n)
    c = points / n
    field = 10.0 ** (DECADES * (c[:, 2] * (0.6 + 0.4 * c[:, 0] * c[:, 1]) - 1.0))
    if with_zeros:
        field[(c[:, 0] + c[:, 1] < 0.6) & (c[:, 2] < 0.6)] = 0.0
    cam = axis_view(2, 1.0, n + 5.0, np.zeros(3))
    return cc.Mesh(points, hexes, point_scalars=field), cc.Camera(
        cam, "orthographic", 20, 20, (0.0, float(n), 0.0, float(n))
    )


@pytest.mark.parametrize("with_zeros", [False, True])
def test_a_field_over_44_decades_on_a_logarithmic_scale_matches_the_reference(with_zeros):
    """44 decades along the rays, through hexahedra followed by their own interpolation:
    every rule that integrates the table (exact, pre-integrated) within 1/255 of the
    reference, with spans fine only where the field is low (what keeps the render's time
    near a linear scale's)."""
    mesh, camera = decades_block(with_zeros)
    tf = cc.TransferFunction(ramp(), (10.0**-DECADES, 1.0), density=0.5, scale="log")
    reference = cc.render(mesh, camera, tf, method="reference", opacity_threshold=1.0)
    assert not reference.failed.any() and reference.rgba[..., 3].min() > 0.2
    for integration in ("exact", "preintegrated"):
        result = cc.render(mesh, camera, tf, integration=integration, opacity_threshold=1.0)
        assert result.stats["interpolation"] == "cell" and not result.failed.any()
        error = np.abs(result.rgba - reference.rgba).max()
        assert error < 1.0 / 255, (integration, error)
