"""The transfer function's opacity curve, apart from its colour map: the presets' control
points and how the curve's opacity joins the colour ramp's table. Pure Python (no bpy), so
the shapes are tested without Blender; volume_object/transfer_function.py puts the points
in Blender's curve widget.

Positions run from 0 to 1 along the ramp, as the colour ramp's do; the points are joined by
straight lines (the curve's 'VECTOR' handles).
"""

import math

import numpy as np

# preset key -> (label, what it does), the Opacity Presets menu
PRESETS = {
    "RAMP": ("Ramp", "Opacity rising linearly from 0 at the range's low end to the level at its high end"),
    "TENT": (
        "Tent at a Value",
        "Opaque (the level) at one value, falling linearly to 0 a width away on each side: "
        "shows one value's surroundings, an isosurface-like shell",
    ),
    "STEP": ("Step at a Value", "Transparent below a value, the level from it up: hides the low values"),
    "FLAT": ("Flat", "The same opacity (the level) for every value: the colour map alone tells values apart"),
}

# A step rises over one interval of the render's table (export/transfer_functions.TABLE_SAMPLES
# entries): a steeper one would not show, and two points at one position would not keep their order.
STEP_WIDTH = 1.0 / 255.0

# A fresh transfer function's opacity: nothing fully transparent but the range's low end, half
# the level by a fifth of the range, the level at its top (a square root's shape, in straight
# pieces): the first F12 of every paper dataset and the room fire reads (README, Transfer function;
# mean opacity of first renders measured there), where the linear ramp left most of them faint.
DEFAULT_POINTS = [(0.0, 0.0), (0.1, 0.5), (0.4, 0.8), (1.0, 1.0)]


def _tent(x, position, width, level):
    return level * max(0.0, 1.0 - abs(x - position) / width)


def preset_points(preset, position=0.5, width=0.25, level=1.0):
    """[(x, opacity)] of `preset`, x increasing from 0 to 1: its value's ramp position
    `position` (tent and step), the tent's half-width `width`, the opacity `level`."""
    if preset == "RAMP":
        return [(0.0, 0.0), (1.0, level)]
    if preset == "FLAT":
        return [(0.0, level), (1.0, level)]
    if preset == "STEP":
        low, high = position - STEP_WIDTH / 2, position + STEP_WIDTH / 2
        inner = [(x, y) for x, y in ((low, 0.0), (high, level)) if 0.0 < x < 1.0]
        return [(0.0, 0.0 if low > 0.0 else level), *inner, (1.0, level if high < 1.0 else 0.0)]
    if preset == "TENT":
        if not width > 0.0:
            raise ValueError(f"a tent needs a positive width, got {width:g}")
        xs = sorted({0.0, 1.0, *(x for x in (position - width, position, position + width) if 0.0 < x < 1.0)})
        return [(x, _tent(x, position, width, level)) for x in xs]
    raise ValueError(f"unknown opacity preset {preset!r}")


def position_of(value, value_range, scale):
    """The ramp position (0 to 1, clamped) of the field value `value` over `value_range` on
    `scale` ('LINEAR', or 'LOG': in the logarithm of the value)."""
    low, high = value_range
    if scale == "LOG":
        if not (value > 0.0 and low > 0.0 and high > 0.0):
            return 0.0  # as the render maps values not positive: to the ramp's left end
        value, low, high = math.log(value), math.log(low), math.log(high)
    if not high > low:
        return 0.0
    return min(1.0, max(0.0, (value - low) / (high - low)))


def with_opacity(colours, opacity):
    """The transfer function's table: the colour ramp's (n, 4) RGBA `colours`, their opacity
    multiplied by the curve's `opacity` (n,) at the same positions (the ramp's own alpha is
    1 in a transfer function made with the curve; a .blend made before keeps its ramp's)."""
    table = np.array(colours, dtype=np.float32)
    table[:, 3] *= np.asarray(opacity, dtype=np.float32)
    return table
