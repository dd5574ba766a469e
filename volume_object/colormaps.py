"""Preset colour maps for the transfer function's colour ramp.

Matplotlib's maps sampled at a few evenly spaced points (sRGB hex, as published), enough for
Blender's linear ramp interpolation to follow them closely. Control points are converted to
scene-linear when applied, since the ramp's colours are scene-linear.
"""

COLORMAPS = {
    "VIRIDIS": ("Viridis", "#440154 #482878 #3e4a89 #31688e #26828e #1f9e89 #35b779 #6dcd59 #b4de2c #fde725"),
    "MAGMA": ("Magma", "#000004 #180f3e #451077 #721f81 #9f2f7f #cd4071 #f1605d #fd9567 #fec98d #fcfdbf"),
    "INFERNO": ("Inferno", "#000004 #1b0c42 #4b0c6b #781c6d #a52c60 #cf4446 #ed6925 #fb9a06 #f7d03c #fcffa4"),
    "PLASMA": ("Plasma", "#0d0887 #47039f #7301a8 #9c179e #bd3786 #d8576b #ed7953 #fa9e3b #fdc926 #f0f921"),
    "COOLWARM": ("Coolwarm", "#3b4cc0 #8db0fe #dddddd #f49a7b #b40426"),
    "GREYSCALE": ("Greyscale", "#000000 #ffffff"),
}


def _srgb_to_linear(c):
    return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4


def control_points(preset):
    """[(position, (r, g, b))] of `preset`, colours scene-linear, positions evenly spaced in [0, 1]."""
    hexes = COLORMAPS[preset][1].split()
    points = []
    for i, h in enumerate(hexes):
        rgb = tuple(_srgb_to_linear(int(h[k:k + 2], 16) / 255) for k in (1, 3, 5))
        points.append((i / (len(hexes) - 1), rgb))
    return points
