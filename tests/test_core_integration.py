"""Integrating a segment: the paper's average rule, pre-integration and exact integration
against closed-form answers (a linear field through one cell, a linear transfer function)."""

import math

import numpy as np
import pytest

import cellcast_core as cc
from fixtures import meshgen
from fixtures.cameras import look_at
from fixtures.image_error import image_error
from fixtures.methods import EITHER_INTERPOLATION, ROBUST_METHODS
from fixtures.smooth_field import ramp, smooth_mesh

# Colour and opacity at the two ends of the transfer function's range [0, 1].
LOW = (0.9, 0.2, 0.1, 0.5)
HIGH = (0.1, 0.4, 1.0, 3.0)
DENSITY = 1.5

HEX = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]], float)
TET = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)


def looking_up(x, y, size=1, half=0.05):
    """An orthographic camera below the cell looking up +z, its pixel centred on (x, y)."""
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = (1, 0, 0), (0, -1, 0), (0, 0, -1), (0, 0, -10)
    return cc.Camera(m, "orthographic", size, size, (x - half, x + half, -y - half, -y + half))


def closed_form(s_front, s_back, length, table=(LOW, HIGH)):
    """Premultiplied colour and alpha of a segment whose field runs linearly from s_front
    to s_back, through a transfer function linear between `table`'s two rows:
    C = c0 - c1 T(L) + (c1 - c0)/L * integral_0^L T(x) dx, T(x) = exp(-(a x + b x^2 / 2))."""
    low, high = np.array(table[0]), np.array(table[1])
    c0, c1 = low[:3] + (high[:3] - low[:3]) * s_front, low[:3] + (high[:3] - low[:3]) * s_back
    t0, t1 = (DENSITY * (low[3] + (high[3] - low[3]) * s) for s in (s_front, s_back))
    a, b = t0, (t1 - t0) / length
    assert b > 0, "the erf form below is for extinction growing along the ray"
    k = math.sqrt(b / 2)
    integral = (
        math.exp(a * a / (2 * b))
        * math.sqrt(math.pi / (2 * b))
        * (math.erf(k * (length + a / b)) - math.erf(k * a / b))
    )
    transparency = math.exp(-(a * length + b * length * length / 2))
    color = c0 - c1 * transparency + (c1 - c0) / length * integral
    return np.append(color, 1 - transparency)


def linear_tf():
    return cc.TransferFunction([LOW, HIGH], (0.0, 1.0), density=DENSITY)


CASES = {
    # A hexahedron with field s = z: the ray crosses it bottom to top, s from 0 to 1.
    "hexahedron": (lambda: cc.Mesh(HEX, [list(range(8))], point_scalars=HEX[:, 2]), (0.3, 0.6), (0.0, 1.0, 1.0)),
    # A tetrahedron with s = z: through (0.2, 0.2) the ray leaves by x+y+z = 1 at z = 0.6.
    "tetrahedron": (lambda: cc.Mesh(TET, [[0, 1, 2, 3]], point_scalars=TET[:, 2]), (0.2, 0.2), (0.0, 0.6, 0.6)),
}


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("method", ROBUST_METHODS)
def test_exact_integration_matches_the_closed_form(case, method):
    make, (x, y), (s_front, s_back, length) = CASES[case]
    expected = closed_form(s_front, s_back, length)
    result = cc.render(make(), looking_up(x, y), linear_tf(), method=method, integration="exact", opacity_threshold=1.0)
    np.testing.assert_allclose(result.rgba[0, 0], expected, atol=1e-6)
    assert result.stats["integration"] == "exact"


@pytest.mark.parametrize("case", CASES)
def test_average_rule_errs_as_theory_predicts(case):
    """The paper's rule averages the end points: with extinction linear along the segment
    its opacity is exact, its colour is the mean colour times that opacity, which differs
    from the true colour by the closed form's weighting of the near end."""
    make, (x, y), (s_front, s_back, length) = CASES[case]
    exact = closed_form(s_front, s_back, length)
    result = cc.render(make(), looking_up(x, y), linear_tf(), integration="average", opacity_threshold=1.0).rgba[0, 0]
    mean = (
        np.array(LOW[:3]) * (1 - s_front)
        + np.array(HIGH[:3]) * s_front
        + np.array(LOW[:3]) * (1 - s_back)
        + np.array(HIGH[:3]) * s_back
    ) / 2
    predicted = np.append(mean * exact[3], exact[3])
    np.testing.assert_allclose(result, predicted, atol=1e-6)
    assert np.abs(result - exact)[:3].max() > 1 / 255, "the case must show the rule's error in 8 bits"


@pytest.mark.parametrize("case", CASES)
def test_preintegration_is_within_its_table_resolution(case):
    make, (x, y), (s_front, s_back, length) = CASES[case]
    exact = closed_form(s_front, s_back, length)
    tf = linear_tf()
    mesh = make()
    result = cc.render(mesh, looking_up(x, y), tf, integration="preintegrated", opacity_threshold=1.0)
    # Opacity is exact (mean extinction, linear here); colour per opacity is bilinear over
    # 96 scalar samples and linear between lengths two to an octave: the hexahedron's
    # chord of 1 lies on a node, the tetrahedron's 0.6 between 0.5 and 0.71.
    tolerance = 1e-6 if case == "hexahedron" else 1e-3
    np.testing.assert_allclose(result.rgba[0, 0], exact, atol=tolerance)
    assert result.stats["bytes"]["transfer_function"] > 96 * 96 * 16


def numeric_segment(table, s_front, s_back, length, steps=200_000):
    """The emission-absorption integral by brute force: midpoint steps, each step's own
    exact transparency, the transfer function sampled with numpy's interp."""
    table = np.asarray(table, float)
    positions = np.linspace(0, 1, len(table))
    x = (np.arange(steps) + 0.5) / steps
    s = s_front + (s_back - s_front) * x
    rgb = np.stack([np.interp(s, positions, table[:, k]) for k in range(3)], -1)
    tau = DENSITY * np.interp(s, positions, table[:, 3])
    dx = length / steps
    transparency_before = np.exp(-np.concatenate([[0.0], np.cumsum(tau * dx)[:-1]]))
    opacity = 1 - np.exp(-tau * dx)
    color = (rgb * (transparency_before * opacity)[:, None]).sum(0)
    return np.append(color, 1 - np.exp(-(tau * dx).sum()))


def test_exact_integration_splits_at_the_control_points_crossed():
    """A transfer function with a narrow opaque band: the average of the end points misses
    it entirely; exact integration finds it."""
    table = [
        (0.0, 0.0, 1.0, 0.0),
        (0.0, 0.0, 1.0, 0.05),
        (1.0, 0.8, 0.0, 4.0),
        (0.0, 0.0, 1.0, 0.05),
        (0.0, 0.0, 1.0, 0.0),
    ]
    tf = cc.TransferFunction(table, (0.0, 1.0), density=DENSITY)
    mesh = cc.Mesh(HEX, [list(range(8))], point_scalars=HEX[:, 2])
    expected = numeric_segment(table, 0.0, 1.0, 1.0)
    exact = cc.render(mesh, looking_up(0.4, 0.5), tf, integration="exact", opacity_threshold=1.0).rgba[0, 0]
    np.testing.assert_allclose(exact, expected, atol=1e-6)
    average = cc.render(mesh, looking_up(0.4, 0.5), tf, integration="average", opacity_threshold=1.0).rgba[0, 0]
    assert average[3] < 1e-6 < expected[3] - 0.5


def test_unknown_integration_is_refused():
    with pytest.raises(ValueError, match='unknown integration "simpson"'):
        cc.render(cc.Mesh(TET, [[0, 1, 2, 3]]), looking_up(0.2, 0.2), linear_tf(), integration="simpson")


@pytest.mark.parametrize("case", CASES)
def test_reference_matches_the_closed_form(case):
    """The independent reference (point location, the cell's own interpolation, adaptive
    Runge-Kutta) is checked against the closed form before anything is checked against it."""
    make, (x, y), (s_front, s_back, length) = CASES[case]
    result = cc.render(make(), looking_up(x, y), linear_tf(), method="reference")
    np.testing.assert_allclose(result.rgba[0, 0], closed_form(s_front, s_back, length), atol=1e-6)


def test_error_against_the_reference_ranks_the_integration_rules():
    """On a smooth field through many tetrahedra: exact integration agrees with the
    reference to float precision, pre-integration within one 8-bit level, and the average
    rule is the least accurate (fixtures.image_error measures them)."""
    mesh, _ = smooth_mesh(8)
    tf = ramp()
    camera = cc.Camera(look_at((17.6, -12.8, 15.2), (4, 4, 4)), "perspective", 40, 40, (-0.32, 0.32, -0.32, 0.32))
    reference = cc.render(mesh, camera, tf, method="reference")
    errors = {}
    for rule in ("average", "preintegrated", "exact"):
        result = cc.render(mesh, camera, tf, integration=rule, opacity_threshold=1.0)
        errors[rule] = image_error(result.rgba, reference.rgba)
        assert set(errors[rule]) == {"max_abs", "rms", "over_1_255"}
    assert errors["exact"]["max_abs"] < 1e-6
    assert errors["preintegrated"]["max_abs"] < 1 / 255
    assert errors["average"]["max_abs"] > errors["preintegrated"]["max_abs"] > errors["exact"]["max_abs"]
    assert errors["average"]["rms"] > errors["preintegrated"]["rms"]
    with pytest.raises(ValueError, match="reference image has shape"):
        small = cc.Camera(look_at((17.6, -12.8, 15.2), (4, 4, 4)), "perspective", 8, 8, (-0.3, 0.3, -0.3, 0.3))
        image_error(cc.render(mesh, small, tf).rgba, reference.rgba)


def test_cell_interpolation_follows_the_hexahedras_own_field():
    """A trilinear field (x y z) on hexahedra is reproduced exactly by each cell's own
    interpolation, not by the paper's triangle split at the faces: with interpolation="cell"
    the ray casters come closer to the reference, which interpolates the cell's own way."""
    points, cells, _ = meshgen.hexahedra(3)
    field = points[:, 0] * points[:, 1] * points[:, 2] / 27.0
    mesh = cc.Mesh(points, cells, point_scalars=field)
    table = np.column_stack(
        [np.linspace(0, 1, 8), np.linspace(0.2, 0.9, 8), np.linspace(1, 0, 8), np.linspace(0.1, 2.0, 8)]
    )
    tf = cc.TransferFunction(table, (0.0, 1.0), density=1.0)
    camera = cc.Camera(look_at((7.0, -5.0, 6.0), (1.5, 1.5, 1.5)), "perspective", 32, 32, (-0.3, 0.3, -0.3, 0.3))
    reference = cc.render(mesh, camera, tf, method="reference")
    error = {}
    for interpolation in ("faces", "cell"):
        for method in EITHER_INTERPOLATION:
            result = cc.render(
                mesh, camera, tf, method=method, integration="exact", interpolation=interpolation, opacity_threshold=1.0
            )
            error[interpolation, method] = image_error(result.rgba, reference.rgba)["max_abs"]
    assert error["cell", "eme"] == error["cell", "me"] and error["faces", "eme"] == error["faces", "me"]
    assert error["cell", "eme"] < 0.25 * error["faces", "eme"], error
    assert error["faces", "eme"] > 1 / 255, "the case must show the triangle split's error"
    with pytest.raises(ValueError, match='interpolation="cell" is for the ray casters'):
        cc.render(mesh, camera, tf, method="zsweep", interpolation="cell")
