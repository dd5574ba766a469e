"""The colour map presets follow matplotlib's tables: Blender's linear ramp (scene-linear
RGB) through the generated stops, converted to 8-bit sRGB, against matplotlib's 256 entries."""

import numpy as np
import pytest
from matplotlib import colormaps

from tools.make_colormaps import MAPS, linear_to_srgb
from volume_object.colormap_data import COLORMAP_DATA
from volume_object.colormaps import control_points

# 32 stops placed and coloured for the least error reach within one 8-bit step of the table
# (as floats) on every map, the twilights' sharp turns included.
WORST_8BIT_STEPS = 1


@pytest.mark.parametrize("key, name", [(key, name) for key, _, name, _ in MAPS])
def test_preset_follows_matplotlib(key, name):
    points = control_points(key)
    assert 2 <= len(points) <= 32, "a ColorRamp holds at most 32 elements"
    positions = np.array([p for p, _ in points])
    linear = np.array([rgb for _, rgb in points])
    t = np.linspace(0.0, 1.0, 256)
    ramp = linear_to_srgb(np.stack([np.interp(t, positions, linear[:, k]) for k in range(3)], axis=-1))
    expected = colormaps[name].resampled(256)(t)[:, :3]
    ramp8, expected8 = np.round(ramp * 255), np.round(expected * 255)
    assert np.abs(ramp8 - expected8).max() <= WORST_8BIT_STEPS
    stated = COLORMAP_DATA[key][2]
    assert np.abs(ramp - expected).max() * 255 <= stated + 1e-3, "the module states its error"
    assert stated <= 1.0
