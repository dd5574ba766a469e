"""The colour legend's drawing (engine/legend.py), without Blender: font, ticks, the bar's
colours and opacity, placement in the image and in a render border, compositing."""

import types

import numpy as np
import pytest

from engine import legend, legend_font
from volume_object.legend_placements import CORNERS


def ramp(samples=256):
    """Red rising from 0 to 1 with opacity rising from 0 to 1 (straight RGBA)."""
    t = np.linspace(0.0, 1.0, samples, dtype=np.float32)
    return np.stack([t, np.zeros_like(t), 1.0 - t, t], axis=1)


def spec(title="temperature", value_range=(300.0, 1200.0), corner='BOTTOM_RIGHT', size=0.2, table=None,
         position=(0.5, 0.0), scale='LINEAR'):
    return types.SimpleNamespace(title=title, table=ramp() if table is None else table, value_range=value_range,
                                 scale=scale, corner=corner, position=position, size=size)


def bar(tile, scale):
    """(colour strip, opacity strip) of a drawn legend, as (rows, columns, 4)."""
    y = (legend.PAD + legend.TEXT_HEIGHT + legend.TITLE_GAP) * scale
    x = (tile.shape[1] // scale - legend.BAR_LENGTH) // 2 * scale
    strip = legend.STRIP * scale
    length = legend.BAR_LENGTH * scale
    return tile[y:y + strip, x:x + length], tile[y + strip:y + 2 * strip, x:x + length]


def test_the_bitmap_font_has_a_glyph_for_every_character_of_labels_and_units():
    """The fallback where blf cannot draw into a buffer (Blender 4.2, and here without Blender)."""
    assert isinstance(legend.FONT, legend_font.BitmapFont), "outside Blender the layout uses the bitmap font"
    for char in "0123456789abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ.-+e _()/:[]|,=%*'°µ²³":
        assert char in legend_font.GLYPHS or char.upper() in legend_font.GLYPHS, char
    for glyph in legend_font.GLYPHS.values():
        assert glyph.shape == (7, 5)
    assert len({legend_font.GLYPHS[c].tobytes() for c in "0123456789"}) == 10, "digits differ"
    question = legend.text_mask("?")
    assert not any(np.array_equal(legend.text_mask(c), question) for c in "[]°µ²"), "drawn, not as '?'"


def test_text_scales_by_whole_pixels():
    one, three = legend.text_mask("1.5e+03", 1), legend.text_mask("1.5e+03", 3)
    assert one.shape == (7, legend.text_width("1.5e+03")) and three.shape == (21, 3 * one.shape[1])
    assert np.array_equal(three[::3, ::3], one)
    assert np.array_equal(legend.text_mask("E"), legend.text_mask("e")), "lowercase draws as capitals"


@pytest.mark.parametrize("low, high", [(0.0, 1.0), (300.0, 1200.0), (-1.5e-4, 2e-4), (-7.0, -3.0), (1234.0, 98765.0)])
def test_ticks_are_round_values_inside_the_range_whose_labels_fit(low, high):
    values = legend.ticks(low, high)
    assert len(values) >= 2
    assert all(low - 1e-9 * (high - low) <= v <= high + 1e-9 * (high - low) for v in values)
    labels = [legend.format_tick(v) for v in values]
    assert len(set(labels)) == len(labels)
    spacing = (values[1] - values[0]) / (high - low) * legend.BAR_LENGTH
    assert spacing >= max(legend.text_width(t) for t in labels), "labels do not overlap"
    assert np.allclose(np.diff(values), values[1] - values[0]), "linear"


@pytest.mark.parametrize("low, high, expected", [
    (1.0, 10.0, ["1", "2", "5", "10"]),
    (1.0, 1e4, ["1", "100", "1e+04"]),
    (1e-3, 1e9, ["1", "1e+05"]),
    (2.0, 300.0, ["10", "100"]),
    (3.0, 8.0, ["4", "6", "8"]),  # within a decade: round steps, where their logarithms lie
])
def test_log_ticks_are_round_values_per_decade_whose_labels_fit(low, high, expected):
    values = legend.ticks(low, high, value_scale='LOG')
    labels = [legend.format_tick(v) for v in values]
    assert labels == expected
    assert len(values) >= 2 and all(low * (1 - 1e-9) <= v <= high * (1 + 1e-9) for v in values)
    places = [legend.fraction(v, low, high, 'LOG') * legend.BAR_LENGTH for v in values]
    widths = [legend.text_width(t) for t in labels]
    assert min(np.diff(places)) >= max(widths), "labels do not overlap"


def test_a_log_legend_puts_its_ticks_at_the_logarithm_of_their_values():
    """On a logarithmic scale the tick of 100 over [1, 10^4] is halfway along the bar (the
    table is even in the logarithm); on a linear one, near the left end."""
    scale = 1
    log = legend.draw_legend("rho", ramp(), (1.0, 1e4), scale, 'LOG')
    linear = legend.draw_legend("rho", ramp(), (1.0, 1e4), scale)
    tick_row = (legend.PAD + legend.TEXT_HEIGHT + legend.TITLE_GAP + 2 * legend.STRIP) * scale
    bar_x = (log.shape[1] - legend.BAR_LENGTH * scale) // 2
    ticks_at = np.nonzero(log[tick_row, bar_x:bar_x + legend.BAR_LENGTH, 0] == 1.0)[0]
    assert legend.ticks(1.0, 1e4, value_scale='LOG') == [1.0, 100.0, 1e4]
    assert list(ticks_at) == [round(f * (legend.BAR_LENGTH - 1)) for f in (0.0, 0.5, 1.0)]
    assert not np.array_equal(log, linear)


def test_tick_labels_are_compact():
    assert [legend.format_tick(v) for v in legend.ticks(0.0, 1.0)] == ["0", "0.5", "1"]
    assert legend.format_tick(-0.0) == "0"
    assert legend.format_tick(123456.0) == "1.23e+05"
    assert legend.ticks(0.5, 0.5) == [0.5], "a constant field: its one value"


def test_the_bar_shows_the_table_over_the_range_and_its_opacity_over_a_checker():
    scale = 2
    tile = legend.draw_legend("t", ramp(), (0.0, 1.0), scale)
    assert tile.shape[0] == legend.HEIGHT_UNITS * scale
    colour, opacity = bar(tile, scale)
    assert np.all(colour[..., 3] == 1.0) and np.all(opacity[..., 3] == 1.0)
    # The colour strip: the table's colours, its ends exactly at the range's ends.
    assert np.allclose(colour[:, 0, :3], [0.0, 0.0, 1.0]) and np.allclose(colour[:, -1, :3], [1.0, 0.0, 0.0])
    assert np.allclose(colour[0, :, 0], np.linspace(0.0, 1.0, colour.shape[1]), atol=1e-5)
    # The opacity strip: the checker where the table is transparent, the colour where opaque.
    assert np.allclose(sorted(set(opacity[:, 0, 0].tolist())), sorted(legend.CHECKER_SHADES))
    assert np.allclose(opacity[:, -1, :3], [1.0, 0.0, 0.0])


def test_a_legend_is_premultiplied_and_its_text_is_ink():
    tile = legend.draw_legend("abc", ramp(), (0.0, 1.0), 1)
    assert np.all(tile[..., :3] <= tile[..., 3:4] + 1e-6)
    assert np.all(tile[..., 3] >= legend.BACKING[3] - 1e-6), "a backing behind everything"
    title = tile[legend.PAD:legend.PAD + 7, legend.PAD:legend.PAD + legend.text_width("abc")]
    assert np.array_equal(title[..., 0] == 1.0, legend.text_mask("abc") == 1.0)


def label_band(tile, scale):
    y = (legend.HEIGHT_UNITS - legend.PAD - legend.TEXT_HEIGHT) * scale
    return tile[y:y + legend.TEXT_HEIGHT * scale, :, 0] == 1.0


def test_the_labels_follow_the_range():
    first = legend.draw_legend("t", ramp(), (0.0, 1.0), 1)
    second = legend.draw_legend("t", ramp(), (0.0, 1000.0), 1)
    assert label_band(first, 1).any() and label_band(second, 1).any()
    assert first.shape != second.shape or not np.array_equal(label_band(first, 1), label_band(second, 1))


@pytest.mark.parametrize("corner", CORNERS)
def test_placement_in_its_corner_sized_by_the_image_height(corner):
    width, height = 640, 400
    layer = legend.legend_layer([spec(corner=corner, size=0.2)], width, height)
    rows, cols = np.nonzero(layer[..., 3] > 0)
    scale = legend.legend_scale(0.2, height)
    assert rows.max() - rows.min() + 1 == legend.HEIGHT_UNITS * scale == 80
    margin = round(0.02 * height)
    assert (rows.min() == margin) if corner.startswith('TOP') else (rows.max() == height - 1 - margin)
    assert (cols.min() == margin) if corner.endswith('LEFT') else (cols.max() == width - 1 - margin)


@pytest.mark.parametrize("position", [(0.0, 0.0), (1.0, 1.0), (0.5, 0.5), (0.25, 0.8)])
def test_placement_anywhere_keeps_the_legend_inside_the_margins(position):
    """(0, 0) puts the legend in the bottom-left corner, (1, 1) in the top-right, and every
    position in between moves it linearly over the room the image leaves around it."""
    width, height = 640, 400
    layer = legend.legend_layer([spec(corner=None, position=position)], width, height)
    rows, cols = np.nonzero(layer[..., 3] > 0)
    h, w = rows.max() - rows.min() + 1, cols.max() - cols.min() + 1
    margin = round(0.02 * height)
    assert cols.min() == margin + round(position[0] * (width - 2 * margin - w))
    assert rows.max() == height - 1 - margin - round(position[1] * (height - 2 * margin - h))
    assert np.array_equal(layer, legend.legend_layer([spec(corner=None, position=position),
                                                      spec(corner=None, position=position)], width, height))


def test_legends_in_one_corner_stack_and_equal_ones_are_drawn_once():
    a, b = spec(title="a"), spec(title="b", value_range=(0.0, 1.0))
    one = legend.legend_layer([a], 800, 600)
    twice = legend.legend_layer([a, spec(title="a")], 800, 600)
    both = legend.legend_layer([a, b], 800, 600)
    assert np.array_equal(one, twice)
    rows = np.nonzero(both[..., 3].max(axis=1) > 0)[0]
    assert len(rows) > 2 * legend.HEIGHT_UNITS * legend.legend_scale(0.2, 600) - 1
    assert np.array_equal(both[one[..., 3] > 0], one[one[..., 3] > 0]), "the first stays in the corner"


def test_a_render_border_gets_its_window_of_the_legend():
    full = legend.legend_layer([spec()], 320, 240)
    region = (100, 120, 300, 230)
    window = legend.legend_layer([spec()], 320, 240, region)
    assert np.array_equal(window, full[120:230, 100:300])


def test_a_legend_too_large_for_the_image_is_left_out():
    assert not legend.legend_layer([spec(size=0.2)], 16, 12).any()


def test_over_lays_the_legend_on_the_combined_pass():
    combined = np.random.default_rng(1).random((240, 320, 4)).astype(np.float32)
    combined[..., :3] *= combined[..., 3:4]
    untouched = combined.copy()
    legend.over(combined, np.zeros_like(combined))
    assert np.array_equal(combined, untouched)
    layer = legend.legend_layer([spec()], 320, 240)
    legend.over(combined, layer)
    opaque = layer[..., 3] == 1.0
    assert opaque.any() and np.array_equal(combined[opaque], layer[opaque])
    assert np.array_equal(combined[layer[..., 3] == 0], untouched[layer[..., 3] == 0])
