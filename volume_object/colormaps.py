"""Preset colour maps for the transfer function's colour ramp.

The stops are generated from matplotlib's own tables (tools/make_colormaps.py writes
colormap_data.py): up to 32 per map, Blender's ramp limit, placed and coloured so that
Blender's linear interpolation through them stays within 1/255 of the table. Stops are sRGB,
converted to scene-linear when applied, since the ramp's colours are scene-linear.
"""

from .colormap_data import COLORMAP_DATA

# preset key -> its label in the Presets menu
COLORMAPS = {key: label for key, (label, _, _, _) in COLORMAP_DATA.items()}


def _srgb_to_linear(c):
    return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4


def control_points(preset):
    """[(position, (r, g, b))] of `preset`, colours scene-linear, positions in [0, 1]."""
    return [(position, tuple(_srgb_to_linear(c) for c in srgb)) for position, srgb in COLORMAP_DATA[preset][3]]
