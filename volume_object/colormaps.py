"""Preset colour maps for the transfer function's colour ramp.

The stops are generated from matplotlib's own tables (tools/make_colormaps.py writes
colormap_data.py): up to 32 per map, Blender's ramp limit, placed where Blender's linear
interpolation needs them. Stops are sRGB hex, converted to scene-linear when applied, since
the ramp's colours are scene-linear.
"""

from .colormap_data import COLORMAP_DATA

# preset key -> (label, stops "#rrggbb ...") ; the positions are in CONTROL_POSITIONS
COLORMAPS = {key: (label, " ".join(h for _, h in stops)) for key, (label, _, _, stops) in COLORMAP_DATA.items()}


def _srgb_to_linear(c):
    return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4


def control_points(preset):
    """[(position, (r, g, b))] of `preset`, colours scene-linear, positions in [0, 1]."""
    return [(position, tuple(_srgb_to_linear(int(h[k:k + 2], 16) / 255) for k in (1, 3, 5)))
            for position, h in COLORMAP_DATA[preset][3]]
