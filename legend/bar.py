"""The scalar bar (colour legend) of final renders: pure numpy, no bpy; its text comes from
font.py (Blender's UI font drawn by blf into an image buffer, or a bitmap font where
blf cannot).

A scalar bar is a small opaque-ish panel: its title (the field's name, or the user's) with
its units, the colour bar (the colour map opaque, beside the same with its opacity over a
checker, so opacity shows), horizontal or vertical, tick marks and their values: the range's
ends always, and the round values between them whose labels fit (see `ticks`), in the user's
label format (`%.4g` by default, exponents written as powers of ten: 1.5×10⁵). Everything is
measured in font pixels ("units") and scaled by one integer factor, the text drawn at that
size. Layers are premultiplied RGBA, rows top to bottom (as the core's passes).
"""

import dataclasses
import math
import re

import numpy as np

from .font import FONT

# The panel's layout, in units (font pixels).
TEXT_HEIGHT = FONT.line_units
LABEL_ROOM = 12  # at least this between two tick labels side by side (two characters of the bitmap font)
LABEL_LEADING = 2  # at least this between two tick labels one above the other (a vertical bar)
PAD = 3
TITLE_GAP = 3
STRIP = 6  # the colour strip, then the opacity strip under it (beside it, vertical)
TICK = 3
MINOR_TICK = 2  # the unlabelled marks of each power of ten (a logarithmic bar)
MINOR_ROOM = 3  # at least this between two of them, or none are drawn
LABEL_GAP = 2
BAR_LENGTH = 100
HEIGHT_UNITS = PAD + TEXT_HEIGHT + TITLE_GAP + 2 * STRIP + TICK + LABEL_GAP + TEXT_HEIGHT + PAD
# A vertical bar's panel: the title over the bar, half a label's height beyond each end.
VERTICAL_HEIGHT_UNITS = PAD + TEXT_HEIGHT + TITLE_GAP + TEXT_HEIGHT + BAR_LENGTH + PAD
CHECKER = 3  # checker squares under the opacity strip
CHECKER_SHADES = (0.35, 0.1)  # scene-linear greys
BACKING = (0.02, 0.02, 0.02, 0.75)  # the panel behind the text (straight RGBA)
INK = (1.0, 1.0, 1.0)
MAX_TICKS = 6  # labels between the ends, at most
ORIENTATIONS = ("HORIZONTAL", "VERTICAL")
DEFAULT_FORMAT = "%.4g"  # 1200 as 1200, not 1.2e+03
CORNERS = ("BOTTOM_RIGHT", "BOTTOM_LEFT", "TOP_RIGHT", "TOP_LEFT")
# Where a legend may lie: in a corner (legends sharing one stack away from it), or anywhere,
# at a position given as fractions of the room the image leaves around the legend, so that
# every position keeps the whole legend inside the image's margins.
ANYWHERE = "ANYWHERE"
PLACEMENTS = (*CORNERS, ANYWHERE)
_SUPERSCRIPTS = str.maketrans("0123456789-", "⁰¹²³⁴⁵⁶⁷⁸⁹⁻")


def text_width(text):
    """Width of `text` in units (a float with Blender's font)."""
    return FONT.width(text)


def text_mask(text, scale=1):
    """(TEXT_HEIGHT * scale, about text_width * scale) float32 coverage of `text`'s pixels."""
    return FONT.mask(text, scale)


def check_format(label_format):
    """Raise ValueError, saying why, unless `label_format` formats one number (printf style: %.4g, %.1f, %.2e)."""
    try:
        label_format % 1.0
    except (TypeError, ValueError) as error:
        raise ValueError(
            f"label format {label_format!r} does not format one number ({error}); write one as %.4g, %.1f or %.2e"
        ) from None


def format_tick(value, label_format=DEFAULT_FORMAT):
    """A tick's label. The default format writes an exponent as a power of ten (1.5×10⁵, 10⁻²⁰);
    another format is the user's, written as it is."""
    text = label_format % (value + 0.0)  # + 0.0: no "-0"
    found = re.fullmatch(r"(-?[\d.]+)e([+-])(\d+)", text) if label_format == DEFAULT_FORMAT else None
    if found is None:
        return text
    mantissa, sign, exponent = found.groups()
    power = "10" + (("-" if sign == "-" else "") + str(int(exponent))).translate(_SUPERSCRIPTS)
    if mantissa in ("1", "-1"):
        return mantissa[:-1] + power
    return f"{mantissa}×{power}"


def _nice_step(rough):
    power = 10.0 ** math.floor(math.log10(rough))
    return next(power * m for m in (1.0, 2.0, 2.5, 5.0, 10.0) if power * m >= rough * (1 - 1e-9))


def _multiples(low, high, step):
    eps = (high - low) * 1e-9
    first, last = math.ceil((low - eps) / step), math.floor((high + eps) / step)
    return [0.0 if abs(k * step) < step * 1e-9 else k * step for k in range(first, last + 1)]


def fraction(value, low, high, value_scale="LINEAR"):
    """Where `value` lies along the bar over [low, high], from 0 to 1: in the value, or in
    its logarithm on a 'LOG' scale (as the render's table is spaced)."""
    if value_scale == "LOG":
        return (math.log(value) - math.log(low)) / (math.log(high) - math.log(low))
    return (value - low) / (high - low)


def _apart(a, b, label_a, label_b, vertical):
    """Whether labels `label_a` at `a` and `label_b` at `b` (units along the bar) do not touch."""
    room = TEXT_HEIGHT + LABEL_LEADING if vertical else (text_width(label_a) + text_width(label_b)) / 2 + LABEL_ROOM
    return abs(b - a) >= room


def _decade_ticks(low, high, mantissas, stride):
    """m * 10^k in [low, high] for each mantissa m and every `stride`-th power k."""
    found = []
    for k in range(math.floor(math.log10(low)), math.ceil(math.log10(high)) + 1):
        if k % stride == 0:
            found += [m * 10.0**k for m in mantissas if low * (1 - 1e-9) <= m * 10.0**k <= high * (1 + 1e-9)]
    return found


def ticks(low, high, length=BAR_LENGTH, value_scale="LINEAR", label_format=DEFAULT_FORMAT, vertical=False):
    """The labelled values of a bar of `length` units over [low, high], in order: the range's
    ends, and between them the one of these sets whose labels fit (each apart from the next
    and from the ends' labels, those too near an end left out) with the most labels, at most
    MAX_TICKS (the first of equals): multiples of a round step (1, 2, 2.5 or 5 times a power
    of ten). On a 'LOG' scale, before them, 1, 2 and 5 times each power of ten, then the
    powers of ten (every one, or every 2nd, 5th, 10th...), and the round steps only within a
    decade, where the logarithm is nearly straight, each where its logarithm lies.
    [low] for an empty range, and when even the ends' labels do not fit."""
    if not (high > low and math.isfinite(low) and math.isfinite(high)):
        return [low]
    scale = "LOG" if value_scale == "LOG" and low > 0.0 else "LINEAR"

    def place(value):
        return fraction(value, low, high, scale) * length

    def label(value):
        return format_tick(value, label_format)

    if label(low) == label(high) or not _apart(0.0, length, label(low), label(high), vertical):
        return [low]
    decades = [((1.0, 2.0, 5.0), 1)] + [((1.0,), stride) for stride in (1, 2, 5, 10, 20, 50, 100)]
    candidates = [_decade_ticks(low, high, m, stride) for m, stride in decades] if scale == "LOG" else []
    if scale == "LINEAR" or high < 10.0 * low:  # a logarithmic bar within a decade: nearly straight there
        candidates += [_multiples(low, high, _nice_step((high - low) / count)) for count in range(MAX_TICKS + 1, 1, -1)]
    best = []
    for values in candidates:
        inner = [
            v
            for v in values
            if low < v < high
            and _apart(0.0, place(v), label(low), label(v), vertical)
            and _apart(place(v), length, label(v), label(high), vertical)
        ]
        texts = [label(v) for v in (low, *inner, high)]
        if (
            len(best) < len(inner) <= MAX_TICKS
            and len(set(texts)) == len(texts)
            and all(_apart(place(a), place(b), label(a), label(b), vertical) for a, b in zip(inner, inner[1:]))
        ):
            best = inner
    return [low, *best, high]


def minor_ticks(low, high, length=BAR_LENGTH, value_scale="LINEAR"):
    """The unlabelled marks of a logarithmic bar: every power of ten in [low, high] (or every
    2nd, 5th, 10th...: the first that lie MINOR_ROOM units apart or more); none on a linear bar."""
    if value_scale != "LOG" or not (high > low > 0.0):
        return []
    per_decade = length / math.log10(high / low)
    stride = next((k for k in (1, 2, 5, 10, 20, 50, 100) if k * per_decade >= MINOR_ROOM), None)
    return _decade_ticks(low, high, (1.0,), stride) if stride else []


def title_text(title, units):
    """The bar's title line: the title, and its units in brackets when it has any."""
    return f"{title} [{units}]" if units else title


def height_units(orientation):
    return VERTICAL_HEIGHT_UNITS if orientation == "VERTICAL" else HEIGHT_UNITS


def legend_scale(size, image_height, orientation="HORIZONTAL"):
    """The integer pixels per unit of a legend `size` times the image height tall."""
    return max(1, int(size * image_height / height_units(orientation)))


def _units_wide(text, scale):
    """The whole units `text` drawn at `scale` covers: its drawing, not text_width, since
    Blender's font at a few pixels a unit draws wider than its measure at eight."""
    return math.ceil(text_mask(text, scale).shape[1] / scale)


def _checker(height, width, scale):
    rows = (np.arange(height) // (CHECKER * scale))[:, None]
    cols = (np.arange(width) // (CHECKER * scale))[None, :]
    return np.where((rows + cols) % 2 == 0, *CHECKER_SHADES).astype(np.float32)


def _fill(tile, coverage, rgb, y, x):
    """Lay opaque `rgb` over tile (premultiplied) at (y, x) where `coverage` (0 to 1) says."""
    region = tile[y : y + coverage.shape[0], x : x + coverage.shape[1]]
    cover = coverage[: region.shape[0], : region.shape[1], None]
    region[...] = cover * np.array((*rgb, 1.0), dtype=np.float32) + (1.0 - cover) * region


def _bar_colours(table, length):
    """(length, 4) straight RGBA of the table at each pixel along the bar, low to high (evenly,
    as it is spaced): the first and last are the range's ends exactly."""
    positions = np.arange(length) / max(length - 1, 1) * (len(table) - 1)
    lower = np.minimum(positions.astype(int), len(table) - 2) if len(table) > 1 else np.zeros(length, int)
    t = (positions - lower)[:, None] if len(table) > 1 else np.zeros((length, 1))
    upper = np.minimum(lower + 1, len(table) - 1)
    return table[lower] * (1 - t) + table[upper] * t


def _strips(rgba, scale):
    """(colour strip, opacity strip): (STRIP * scale, length, 4) each, opaque: the colours, and
    the colours with their opacity over a checker."""
    length, strip = len(rgba), STRIP * scale
    colour = np.broadcast_to(np.concatenate([rgba[:, :3], np.ones((length, 1))], axis=1)[None], (strip, length, 4))
    alpha = np.clip(rgba[:, 3], 0.0, 1.0)[None, :, None]
    opacity = np.ones((strip, length, 4), dtype=np.float32)
    opacity[..., :3] = rgba[None, :, :3] * alpha + _checker(strip, length, scale)[..., None] * (1 - alpha)
    return colour, opacity


def draw_legend(
    title,
    table,
    value_range,
    scale,
    value_scale="LINEAR",
    units="",
    orientation="HORIZONTAL",
    label_format=DEFAULT_FORMAT,
):
    """(h, w, 4) float32 premultiplied RGBA of one scalar bar, rows top to bottom, `scale`
    pixels a unit.

    `table` is the transfer function's (n, 4) straight RGBA over `value_range` (low, high),
    evenly spaced in the value or, on a 'LOG' `value_scale`, in its logarithm, as the render
    used it; `orientation` one of ORIENTATIONS (a vertical bar runs from low at the bottom
    to high at the top, its labels on the right).
    """
    table = np.asarray(table, dtype=np.float32)
    low, high = (float(v) for v in value_range)
    vertical = orientation == "VERTICAL"
    values = ticks(low, high, value_scale=value_scale, label_format=label_format, vertical=vertical)
    labels = [format_tick(v, label_format) for v in values]
    minor = minor_ticks(low, high, value_scale=value_scale)
    heading = title_text(title, units)
    s = scale
    if vertical:
        width = max(
            2 * PAD + 2 * STRIP + TICK + LABEL_GAP + max(_units_wide(t, scale) for t in labels),
            2 * PAD + _units_wide(heading, scale),
        )
    else:
        margin = math.ceil(max(_units_wide(labels[0], scale), _units_wide(labels[-1], scale)) / 2)
        width = max(2 * (PAD + margin) + BAR_LENGTH, 2 * PAD + _units_wide(heading, scale))
    tile = np.empty((height_units(orientation) * s, width * s, 4), dtype=np.float32)
    tile[...] = (*(c * BACKING[3] for c in BACKING[:3]), BACKING[3])
    _fill(tile, text_mask(heading, s), INK, PAD * s, PAD * s)
    length, strip = BAR_LENGTH * s, STRIP * s
    colour, opacity = _strips(_bar_colours(table, length), s)

    def along(value):  # pixels from the bar's low end
        return round((fraction(value, low, high, value_scale) if high > low else 0.0) * (length - 1))

    if vertical:
        bar_y, bar_x = (PAD + TEXT_HEIGHT + TITLE_GAP + TEXT_HEIGHT // 2) * s, PAD * s
        # Low at the bottom: the strips turned a quarter, their low end down.
        tile[bar_y : bar_y + length, bar_x : bar_x + strip] = colour.transpose(1, 0, 2)[::-1]
        tile[bar_y : bar_y + length, bar_x + strip : bar_x + 2 * strip] = opacity.transpose(1, 0, 2)[::-1]
        tick_x = bar_x + 2 * strip
        for value in minor:
            y = bar_y + length - 1 - min(max(along(value) + s // 2, s - 1), length - 1)
            tile[y : y + s, tick_x : tick_x + MINOR_TICK * s] = (*INK, 1.0)
        for value, label in zip(values, labels):
            y = bar_y + length - 1 - min(max(along(value) + s // 2, s - 1), length - 1)
            tile[y : y + s, tick_x : tick_x + TICK * s] = (*INK, 1.0)
            mask = text_mask(label, s)
            _fill(tile, mask, INK, y + s // 2 - mask.shape[0] // 2, tick_x + (TICK + LABEL_GAP) * s)
        return tile

    # Horizontal: ticks under the bar, each value's label centred under its tick (kept inside the panel).
    bar_x = (width - BAR_LENGTH) // 2 * s
    bar_y = (PAD + TEXT_HEIGHT + TITLE_GAP) * s
    tile[bar_y : bar_y + strip, bar_x : bar_x + length] = colour
    tile[bar_y + strip : bar_y + 2 * strip, bar_x : bar_x + length] = opacity
    tick_y = bar_y + 2 * strip
    label_y = tick_y + (TICK + LABEL_GAP) * s
    for value in minor:
        x = bar_x + min(max(along(value) - s // 2, 0), length - s)
        tile[tick_y : tick_y + MINOR_TICK * s, x : x + s] = (*INK, 1.0)
    for value, label in zip(values, labels):
        x = bar_x + min(max(along(value) - s // 2, 0), length - s)
        tile[tick_y : tick_y + TICK * s, x : x + s] = (*INK, 1.0)
        mask = text_mask(label, s)
        left = min(max(x - mask.shape[1] // 2, PAD * s), tile.shape[1] - PAD * s - mask.shape[1])
        _fill(tile, mask, INK, label_y, left)
    return tile


@dataclasses.dataclass(frozen=True)
class TextLabel:
    """A line of text over the image (a time series' time), placed as legends are, its text
    as tall as a legend's of the same size."""

    text: str
    corner: str  # one of CORNERS
    size: float  # the height of a legend of the same text size, a fraction of the image height


def draw_label(text, scale):
    """(h, w, 4) float32 premultiplied RGBA of `text` on the legends' backing."""
    mask = text_mask(text, scale)
    tile = np.empty(((2 * PAD + TEXT_HEIGHT) * scale, mask.shape[1] + 2 * PAD * scale, 4), dtype=np.float32)
    tile[...] = (*(c * BACKING[3] for c in BACKING[:3]), BACKING[3])
    _fill(tile, mask, INK, PAD * scale, PAD * scale)
    return tile


def legend_key(legend):
    """What makes two legends the same colour map, drawn as one bar: its title, units, table,
    range and scale (placed and drawn as the first of them says)."""
    return (
        legend.title,
        legend.units,
        np.asarray(legend.table, dtype=np.float32).tobytes(),
        tuple(legend.value_range),
        legend.scale,
    )


def layer_key(legend):
    """Everything of `legend` (or TextLabel) that its drawing in legend_layer depends on."""
    if isinstance(legend, TextLabel):
        return (legend.text, legend.corner, legend.size)
    return (
        *legend_key(legend),
        legend.orientation,
        legend.label_format,
        legend.corner,
        tuple(legend.position),
        legend.size,
    )


def _tile(legend, height):
    if isinstance(legend, TextLabel):
        return draw_label(legend.text, legend_scale(legend.size, height))
    return draw_legend(
        legend.title,
        legend.table,
        legend.value_range,
        legend_scale(legend.size, height, legend.orientation),
        legend.scale,
        legend.units,
        legend.orientation,
        legend.label_format,
    )


def _paste(layer, tile, y, x):
    """Lay `tile` (premultiplied) over `layer` with its top-left at (y, x), clipped."""
    y0, x0 = max(y, 0), max(x, 0)
    y1, x1 = min(y + tile.shape[0], layer.shape[0]), min(x + tile.shape[1], layer.shape[1])
    if y1 <= y0 or x1 <= x0:
        return
    src = tile[y0 - y : y1 - y, x0 - x : x1 - x]
    dst = layer[y0:y1, x0:x1]
    dst[...] = src + (1.0 - src[..., 3:4]) * dst


def legend_layer(legends, width, height, region=None):
    """(h, w, 4) float32 premultiplied RGBA of the legends alone over transparency, for the
    region (x0, y0, x1, y1; rows from the top) of a width x height image (None: all of it).

    Each legend has title, units, table, value_range, scale ('LINEAR' or 'LOG'), orientation
    (one of ORIENTATIONS), label_format, corner (one of PLACEMENTS), position ((x, y) from 0 to
    1, left to right and bottom to top, where an ANYWHERE legend lies) and size (its height as
    a fraction of the image height); legends sharing a corner stack away from it, a legend of
    a colour map already drawn (legend_key) is not drawn again (one bar per colour map, where
    the first of its legends puts it), and one that does not fit inside the image's margins
    (a thumbnail) is left out. A TextLabel among them (text, corner, size) is placed alike,
    drawn once per text.
    """
    x0, y0, x1, y1 = region or (0, 0, width, height)
    layer = np.zeros((y1 - y0, x1 - x0, 4), dtype=np.float32)
    margin = max(1, round(0.02 * min(width, height)))
    taken = {corner: 0 for corner in CORNERS}
    drawn = set()
    for legend in legends:
        key = (legend.text,) if isinstance(legend, TextLabel) else legend_key(legend)
        if key in drawn:
            continue
        drawn.add(key)
        tile = _tile(legend, height)
        h, w = tile.shape[:2]
        if h > height - 2 * margin or w > width - 2 * margin:
            continue
        if legend.corner == ANYWHERE:
            across, up = (min(max(float(f), 0.0), 1.0) for f in legend.position)
            x = margin + round(across * (width - 2 * margin - w))
            y = margin + round((1.0 - up) * (height - 2 * margin - h))
        else:
            x = margin if legend.corner.endswith("LEFT") else width - margin - w
            offset = taken[legend.corner]
            y = margin + offset if legend.corner.startswith("TOP") else height - margin - offset - h
            taken[legend.corner] += h + margin
        _paste(layer, tile, y - y0, x - x0)
    return layer


def over(combined, layer):
    """Lay the premultiplied `layer` over the premultiplied `combined`, in place."""
    combined[...] = layer + (1.0 - layer[..., 3:4]) * combined
