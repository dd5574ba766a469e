"""The colour legend of final renders: pure numpy, no bpy; its text comes from legend_font.py
(Blender's UI font drawn by blf into an image buffer, or a bitmap font where blf cannot).

A legend is a small opaque-ish panel: the field's name, the colour bar (the colour map
opaque above, the same with its opacity over a checker below, so opacity shows), tick marks
and their values (`%.3g`; round values per decade on a logarithmic scale). Everything is measured in font pixels ("units") and
scaled by one integer factor, the text drawn at that size. Layers are premultiplied
RGBA, rows top to bottom (as the core's passes).
"""

import collections
import math

import numpy as np

from .legend_font import FONT

# The panel's layout, in units (font pixels).
TEXT_HEIGHT = FONT.line_units
LABEL_ROOM = 12  # at least this between two tick labels (two characters of the bitmap font)
PAD = 3
TITLE_GAP = 3
STRIP = 6  # the colour strip, then the opacity strip under it
TICK = 3
LABEL_GAP = 2
BAR_LENGTH = 100
HEIGHT_UNITS = PAD + TEXT_HEIGHT + TITLE_GAP + 2 * STRIP + TICK + LABEL_GAP + TEXT_HEIGHT + PAD
CHECKER = 3  # checker squares under the opacity strip
CHECKER_SHADES = (0.35, 0.1)  # scene-linear greys
BACKING = (0.02, 0.02, 0.02, 0.75)  # the panel behind the text (straight RGBA)
INK = (1.0, 1.0, 1.0)
MAX_TICKS = 6


def text_width(text):
    """Width of `text` in units (a float with Blender's font)."""
    return FONT.width(text)


def text_mask(text, scale=1):
    """(TEXT_HEIGHT * scale, about text_width * scale) float32 coverage of `text`'s pixels."""
    return FONT.mask(text, scale)


def format_tick(value):
    return "%.3g" % (value + 0.0)  # + 0.0: no "-0"


def _nice_step(rough):
    power = 10.0 ** math.floor(math.log10(rough))
    return next(power * m for m in (1.0, 2.0, 2.5, 5.0, 10.0) if power * m >= rough * (1 - 1e-9))


def _multiples(low, high, step):
    eps = (high - low) * 1e-9
    first, last = math.ceil((low - eps) / step), math.floor((high + eps) / step)
    return [0.0 if abs(k * step) < step * 1e-9 else k * step for k in range(first, last + 1)]


def fraction(value, low, high, value_scale='LINEAR'):
    """Where `value` lies along the bar over [low, high], from 0 to 1: in the value, or in
    its logarithm on a 'LOG' scale (as the render's table is spaced)."""
    if value_scale == 'LOG':
        return (math.log(value) - math.log(low)) / (math.log(high) - math.log(low))
    return (value - low) / (high - low)


def _fits(values, low, high, length, value_scale='LINEAR'):
    labels = [format_tick(v) for v in values]
    if len(set(labels)) < len(labels):
        return False
    if len(values) < 2:
        return True
    if value_scale == 'LOG':
        places = [fraction(v, low, high, value_scale) * length for v in values]
        spacing = min(b - a for a, b in zip(places, places[1:]))
    else:
        spacing = (values[1] - values[0]) / (high - low) * length
    return spacing >= max(text_width(t) for t in labels) + LABEL_ROOM


def _decade_ticks(low, high, mantissas, stride):
    """m * 10^k in [low, high] for each mantissa m and every `stride`-th power k."""
    found = []
    for k in range(math.floor(math.log10(low)), math.ceil(math.log10(high)) + 1):
        if k % stride == 0:
            found += [m * 10.0**k for m in mantissas if low * (1 - 1e-9) <= m * 10.0**k <= high * (1 + 1e-9)]
    return found


def ticks(low, high, length=BAR_LENGTH, value_scale='LINEAR'):
    """Tick values for a bar of `length` units over [low, high]: multiples of a round step
    (1, 2, 2.5 or 5 times a power of ten), as many as their labels leave room for; the
    range's ends when no round step fits. On a 'LOG' scale first 1, 2 and 5 times each power
    of ten, then the powers of ten (every one, or every 2nd, 5th, 10th...), then (within a
    decade or so, where the logarithm is nearly straight) the round steps, each where its
    logarithm lies."""
    if not (high > low and math.isfinite(low) and math.isfinite(high)):
        return [low]
    log = value_scale == 'LOG' and low > 0.0
    decades = [((1.0, 2.0, 5.0), 1)] + [((1.0,), stride) for stride in (1, 2, 5, 10, 20, 50, 100)]
    candidates = [_decade_ticks(low, high, m, stride) for m, stride in decades] if log else []
    candidates += [_multiples(low, high, _nice_step((high - low) / count)) for count in range(MAX_TICKS, 1, -1)]
    scale = 'LOG' if log else 'LINEAR'
    for values in candidates:
        if 2 <= len(values) <= (MAX_TICKS if log else len(values)) and _fits(values, low, high, length, scale):
            return values
    return [low, high] if _fits([low, high], low, high, length, scale) else [low]


def legend_scale(size, image_height):
    """The integer pixels per unit of a legend `size` times the image height tall."""
    return max(1, int(size * image_height / HEIGHT_UNITS))


def _checker(height, width, scale):
    rows = (np.arange(height) // (CHECKER * scale))[:, None]
    cols = (np.arange(width) // (CHECKER * scale))[None, :]
    return np.where((rows + cols) % 2 == 0, *CHECKER_SHADES).astype(np.float32)


def _fill(tile, coverage, rgb, y, x):
    """Lay opaque `rgb` over tile (premultiplied) at (y, x) where `coverage` (0 to 1) says."""
    region = tile[y:y + coverage.shape[0], x:x + coverage.shape[1]]
    cover = coverage[:region.shape[0], :region.shape[1], None]
    region[...] = cover * np.array((*rgb, 1.0), dtype=np.float32) + (1.0 - cover) * region


def draw_legend(title, table, value_range, scale, value_scale='LINEAR'):
    """(h, w, 4) float32 premultiplied RGBA of one legend, rows top to bottom, `scale` pixels
    a unit.

    `table` is the transfer function's (n, 4) straight RGBA over `value_range` (low, high),
    evenly spaced in the value or, on a 'LOG' `value_scale`, in its logarithm, as the render
    used it.
    """
    table = np.asarray(table, dtype=np.float32)
    low, high = (float(v) for v in value_range)
    values = ticks(low, high, value_scale=value_scale)
    labels = [format_tick(v) for v in values]
    margin = math.ceil(max(text_width(t) for t in labels) / 2)
    width = max(2 * (PAD + margin) + BAR_LENGTH, 2 * PAD + math.ceil(text_width(title)))
    s = scale
    tile = np.empty((HEIGHT_UNITS * s, width * s, 4), dtype=np.float32)
    tile[...] = (*(c * BACKING[3] for c in BACKING[:3]), BACKING[3])
    _fill(tile, text_mask(title, s), INK, PAD * s, PAD * s)

    # The bar: the table sampled at each pixel column's centre (evenly, as it is spaced).
    bar_x = (width - BAR_LENGTH) // 2 * s
    bar_y = (PAD + TEXT_HEIGHT + TITLE_GAP) * s
    length = BAR_LENGTH * s
    # The first and last columns are the range's ends exactly.
    positions = np.arange(length) / max(length - 1, 1) * (len(table) - 1)
    lower = np.minimum(positions.astype(int), len(table) - 2) if len(table) > 1 else np.zeros(length, int)
    t = (positions - lower)[:, None] if len(table) > 1 else np.zeros((length, 1))
    upper = np.minimum(lower + 1, len(table) - 1)
    rgba = table[lower] * (1 - t) + table[upper] * t
    strip = STRIP * s
    tile[bar_y:bar_y + strip, bar_x:bar_x + length] = np.concatenate(
        [rgba[:, :3], np.ones((length, 1))], axis=1)[None]
    alpha = np.clip(rgba[:, 3], 0.0, 1.0)[None, :, None]
    checker = _checker(strip, length, s)[..., None]
    tile[bar_y + strip:bar_y + 2 * strip, bar_x:bar_x + length, :3] = rgba[None, :, :3] * alpha + checker * (1 - alpha)
    tile[bar_y + strip:bar_y + 2 * strip, bar_x:bar_x + length, 3] = 1.0

    # Ticks under the bar, each value's label centred under its tick (kept inside the panel).
    tick_y = bar_y + 2 * strip
    label_y = tick_y + (TICK + LABEL_GAP) * s
    for value, label in zip(values, labels):
        along = fraction(value, low, high, value_scale) if high > low else 0.0
        x = bar_x + min(max(round(along * (length - 1)) - s // 2, 0), length - s)
        tile[tick_y:tick_y + TICK * s, x:x + s] = (*INK, 1.0)
        mask = text_mask(label, s)
        left = min(max(x - mask.shape[1] // 2, PAD * s), tile.shape[1] - PAD * s - mask.shape[1])
        _fill(tile, mask, INK, label_y, left)
    return tile


def _paste(layer, tile, y, x):
    """Lay `tile` (premultiplied) over `layer` with its top-left at (y, x), clipped."""
    y0, x0 = max(y, 0), max(x, 0)
    y1, x1 = min(y + tile.shape[0], layer.shape[0]), min(x + tile.shape[1], layer.shape[1])
    if y1 <= y0 or x1 <= x0:
        return
    src = tile[y0 - y:y1 - y, x0 - x:x1 - x]
    dst = layer[y0:y1, x0:x1]
    dst[...] = src + (1.0 - src[..., 3:4]) * dst


def legend_layer(legends, width, height, region=None):
    """(h, w, 4) float32 premultiplied RGBA of the legends alone over transparency, for the
    region (x0, y0, x1, y1; rows from the top) of a width x height image (None: all of it).

    Each legend has title, table, value_range, scale ('LINEAR' or 'LOG'), corner (one of
    volume_object/legend_placements.py's CORNERS, or None: anywhere, at its position), position
    ((x, y) from 0 to 1, left to right and bottom to top, of the room the image leaves around
    the legend, where a legend of no corner lies) and size (its
    height as a fraction of the image height); legends sharing a corner stack away from it, a
    legend equal to one already drawn is not drawn again, and one that does not fit inside
    the image's margins (a thumbnail) is left out.
    """
    x0, y0, x1, y1 = region or (0, 0, width, height)
    layer = np.zeros((y1 - y0, x1 - x0, 4), dtype=np.float32)
    margin = max(1, round(0.02 * min(width, height)))
    taken = collections.Counter()  # per corner, the height its stack has taken
    drawn = set()
    for legend in legends:
        table = np.asarray(legend.table, dtype=np.float32)
        key = (legend.title, table.tobytes(), tuple(legend.value_range), legend.scale, legend.corner,
               tuple(legend.position), legend.size)
        if key in drawn:
            continue
        drawn.add(key)
        tile = draw_legend(legend.title, table, legend.value_range, legend_scale(legend.size, height), legend.scale)
        h, w = tile.shape[:2]
        if h > height - 2 * margin or w > width - 2 * margin:
            continue
        if legend.corner is None:
            across, up = (min(max(float(f), 0.0), 1.0) for f in legend.position)
            x = margin + round(across * (width - 2 * margin - w))
            y = margin + round((1.0 - up) * (height - 2 * margin - h))
        else:
            x = margin if legend.corner.endswith('LEFT') else width - margin - w
            offset = taken[legend.corner]
            y = margin + offset if legend.corner.startswith('TOP') else height - margin - offset - h
            taken[legend.corner] += h + margin
        _paste(layer, tile, y - y0, x - x0)
    return layer


def over(combined, layer):
    """Lay the premultiplied `layer` over the premultiplied `combined`, in place."""
    combined[...] = layer + (1.0 - layer[..., 3:4]) * combined
