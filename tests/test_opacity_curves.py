"""The opacity curve's presets and how its opacity joins the colour ramp's table
(volume_object/opacity_curves.py), without Blender; their render: test_log_scale_in_blender.py."""

import math

import numpy as np
import pytest

from volume_object.opacity_curves import DEFAULT_POINTS, STEP_WIDTH, position_of, preset_points, with_opacity


def points(pairs):
    return [c for pair in pairs for c in pair]


def test_the_presets_points():
    assert preset_points("RAMP", level=0.8) == [(0.0, 0.0), (1.0, 0.8)]
    assert preset_points("FLAT", level=0.3) == [(0.0, 0.3), (1.0, 0.3)]
    # A tent at 0.4, half-width 0.25: 0 at 0.15 and 0.65, the level at 0.4, 0 at the ends.
    assert points(preset_points("TENT", 0.4, 0.25, 1.0)) == pytest.approx(
        points([(0.0, 0.0), (0.15, 0.0), (0.4, 1.0), (0.65, 0.0), (1.0, 0.0)])
    )
    # Cut by the ends: at 0.1 half-width 0.25, the tent at 0 is 1 - 0.1 / 0.25 = 0.6 of the level 0.5.
    assert points(preset_points("TENT", 0.1, 0.25, 0.5)) == pytest.approx(
        points([(0.0, 0.3), (0.1, 0.5), (0.35, 0.0), (1.0, 0.0)])
    )
    # A step at 0.5 rises over one interval of the 256-entry table, centred on it.
    half = STEP_WIDTH / 2
    assert points(preset_points("STEP", 0.5, level=0.7)) == pytest.approx(
        points([(0.0, 0.0), (0.5 - half, 0.0), (0.5 + half, 0.7), (1.0, 0.7)])
    )
    assert points(preset_points("STEP", 0.0, level=0.7)) == pytest.approx(points([(0.0, 0.7), (half, 0.7), (1.0, 0.7)]))
    with pytest.raises(ValueError, match="positive width"):
        preset_points("TENT", 0.5, 0.0)


def test_a_value_s_position_on_the_ramp():
    assert position_of(400.0, (300.0, 700.0), "LINEAR") == pytest.approx(0.25)
    assert position_of(10.0, (1.0, 1000.0), "LOG") == pytest.approx(1.0 / 3.0)  # one decade of three
    assert position_of(5000.0, (1.0, 1000.0), "LOG") == 1.0 and position_of(-1.0, (0.0, 1.0), "LINEAR") == 0.0
    assert position_of(-3.0, (1.0, 1000.0), "LOG") == 0.0, "as the render maps values not positive"


def test_the_table_is_the_ramp_s_colours_at_the_curve_s_opacity():
    colours = np.array([[1.0, 0.0, 0.0, 1.0], [0.0, 1.0, 0.0, 0.5], [0.0, 0.0, 1.0, 1.0]])
    table = with_opacity(colours, [0.0, 0.5, 0.25])
    assert table.dtype == np.float32
    assert table.tolist() == [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.25], [0.0, 0.0, 1.0, 0.25]]
    assert colours[1, 3] == 0.5, "the ramp's colours are left as they were"


def test_the_default_curve_rises_from_transparent_to_opaque_steeply_first():
    xs, ys = zip(*DEFAULT_POINTS)
    assert xs[0] == 0.0 and xs[-1] == 1.0 and list(xs) == sorted(xs)
    assert ys[0] == 0.0 and ys[-1] == 1.0
    assert all(y >= math.sqrt(x) * 0.8 for x, y in DEFAULT_POINTS[1:]), "above the linear ramp, as a square root"
