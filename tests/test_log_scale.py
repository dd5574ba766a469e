"""A transfer function on a logarithmic scale (`TransferFunction(..., scale="log")`): its table
is evenly spaced in the logarithm of the scalar, so a field spanning decades gets every decade
its share of the colour map.

Checked against a closed form (a field that varies across the rays, constant along each)
and against the reference renderer (a field that varies along the rays), under every
integration rule, and against the same render on a linear scale, which must differ."""

import numpy as np
import pytest

import cellcast_core as cc
from fixtures import meshgen
from fixtures.cameras import axis_view, pixel_rays

N = 4  # unit cubes along each side of the block
DECADES = 4.0  # the field spans 10^0 .. 10^4 across the block
SIZE = 24


def ramp(entries=32):
    """RGBA: red rises, blue falls and opacity rises across the table."""
    t = np.linspace(0.0, 1.0, entries)
    return np.column_stack([t, np.full_like(t, 0.2), 1.0 - t, 0.05 + 0.9 * t])


def decades_mesh(along):
    """The block of tetrahedra with the point field 10^(DECADES x / N) (along x) or the same
    along z, the view's axis."""
    points, tets, _ = meshgen.tetrahedra(N, "five")
    coordinate = points[:, 0] if along == "x" else points[:, 2]
    return cc.Mesh(points, tets, point_scalars=10.0 ** (DECADES * coordinate / N)), points


def top_view():
    """Orthographic, straight down the z axis onto the block, pixel centres off the lattice."""
    cam = axis_view(2, 1.0, N + 5.0, np.zeros(3))
    frame = (0.0, float(N), 0.0, float(N))
    return cc.Camera(cam, "orthographic", SIZE, SIZE, frame), pixel_rays(cam, "orthographic", SIZE, SIZE, frame)


@pytest.mark.parametrize("integration", cc.INTEGRATIONS)
def test_a_field_constant_along_each_ray_follows_the_closed_form(integration):
    """The field varies with x only: along each vertical ray it is constant, the linear
    interpolation of 10^(4 x / N) between the lattice planes at the ray's x. Its table
    position is log10(s) / 4 of the way along the table, so the alpha of each pixel is
    1 - exp(-extinction(position) * N) with the ramp's opacity there."""
    mesh, _ = decades_mesh("x")
    camera, (origins, _) = top_view()
    table, density = ramp(), 0.5
    tf = cc.TransferFunction(table, (1.0, 10.0**DECADES), density=density, scale="log")
    result = cc.render(mesh, camera, tf, integration=integration, opacity_threshold=1.0)
    x = origins[..., 0]
    lattice = np.arange(N + 1.0)
    s = np.interp(x, lattice, 10.0 ** (DECADES * lattice / N))
    position = np.log10(s) / DECADES * (len(table) - 1)
    opacity = np.interp(position, np.arange(len(table)), table[:, 3])
    expected = 1.0 - np.exp(-opacity * density * N)
    assert not result.failed.any()
    tolerance = 2e-3 if integration == "preintegrated" else 1e-5  # its table's bilinear lookup
    np.testing.assert_allclose(result.rgba[..., 3], expected, atol=tolerance)


@pytest.mark.parametrize("integration", ["exact", "preintegrated"])
def test_a_field_spanning_decades_along_the_rays_matches_the_reference(integration):
    """The field varies along the rays over four decades: each segment crosses many table
    entries on the logarithmic scale. The exact rule and its table stay within 1e-3 of the
    reference, which samples the transfer function point by point; the same ramp on a linear
    scale puts almost all of it on the last decade and is far off. (The paper's average of
    the two ends is no integral of either scale: 0.03 off here, a decade per segment.)"""
    mesh, _ = decades_mesh("z")
    camera, _ = top_view()
    log = cc.TransferFunction(ramp(), (1.0, 10.0**DECADES), density=0.5, scale="log")
    linear = cc.TransferFunction(ramp(), (1.0, 10.0**DECADES), density=0.5)
    reference = cc.render(mesh, camera, log, method="reference", opacity_threshold=1.0).rgba
    result = cc.render(mesh, camera, log, integration=integration, opacity_threshold=1.0)
    assert not result.failed.any()
    error = np.abs(result.rgba - reference).max()
    assert error < 1e-3, error
    on_linear = cc.render(mesh, camera, linear, integration=integration, opacity_threshold=1.0).rgba
    assert np.abs(on_linear - reference).max() > 0.05


def test_a_logarithmic_scale_needs_a_positive_range_and_a_known_name():
    with pytest.raises(ValueError, match="logarithmic scale needs a positive scalar_range"):
        cc.TransferFunction(ramp(), (0.0, 10.0), scale="log")
    with pytest.raises(ValueError, match='unknown scale "ln": choose one of "linear", "log"'):
        cc.TransferFunction(ramp(), (1.0, 10.0), scale="ln")
    assert cc.SCALES == ["linear", "log"]


def test_values_not_positive_take_the_first_entry():
    """Zero and negative values lie below every positive one on a logarithmic scale: they map
    to the table's first entry, as values below the range do on a linear scale."""
    points, tets, _ = meshgen.tetrahedra(1, "five")
    camera, _ = top_view()
    below = {}
    for value in (-3.0, 0.0, 0.5):
        mesh = cc.Mesh(points, tets, point_scalars=np.full(len(points), value))
        tf = cc.TransferFunction(ramp(), (1.0, 100.0), density=1.0, scale="log")
        below[value] = cc.render(mesh, camera, tf, opacity_threshold=1.0).rgba
    assert below[-3.0].max() > 0
    np.testing.assert_array_equal(below[-3.0], below[0.0])
    np.testing.assert_array_equal(below[0.0], below[0.5])
