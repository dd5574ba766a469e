"""The colour legend's drawing (legend/bar.py), without Blender: font, ticks, the bar's
colours and opacity, placement in the image and in a render border, compositing."""

import types

import numpy as np
import pytest

from legend import bar as legend
from legend import font as legend_font
from volume_data.field_units import split_units


def ramp(samples=256):
    """Red rising from 0 to 1 with opacity rising from 0 to 1 (straight RGBA)."""
    t = np.linspace(0.0, 1.0, samples, dtype=np.float32)
    return np.stack([t, np.zeros_like(t), 1.0 - t, t], axis=1)


def spec(
    title="temperature",
    value_range=(300.0, 1200.0),
    corner="BOTTOM_RIGHT",
    size=0.2,
    table=None,
    position=(0.5, 0.0),
    scale="LINEAR",
    units="",
    orientation="HORIZONTAL",
    label_format=legend.DEFAULT_FORMAT,
):
    return types.SimpleNamespace(
        title=title,
        units=units,
        table=ramp() if table is None else table,
        value_range=value_range,
        scale=scale,
        orientation=orientation,
        label_format=label_format,
        corner=corner,
        position=position,
        size=size,
    )


def bar(tile, scale):
    """(colour strip, opacity strip) of a drawn legend, as (rows, columns, 4)."""
    y = (legend.PAD + legend.TEXT_HEIGHT + legend.TITLE_GAP) * scale
    x = (tile.shape[1] // scale - legend.BAR_LENGTH) // 2 * scale
    strip = legend.STRIP * scale
    length = legend.BAR_LENGTH * scale
    return tile[y : y + strip, x : x + length], tile[y + strip : y + 2 * strip, x : x + length]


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
def test_ticks_are_the_range_s_ends_and_round_values_between_whose_labels_fit(low, high):
    values = legend.ticks(low, high)
    assert values[0] == low and values[-1] == high, "the range's ends are labelled"
    inner = values[1:-1]
    assert all(low < v < high for v in inner)
    labels = [legend.format_tick(v) for v in values]
    assert len(set(labels)) == len(labels)
    places = [(v - low) / (high - low) * legend.BAR_LENGTH for v in values]
    widths = [legend.text_width(t) for t in labels]
    assert all(b - a >= (wa + wb) / 2 for a, b, wa, wb in zip(places, places[1:], widths, widths[1:])), "no overlap"
    assert np.allclose(np.diff(inner), inner[1] - inner[0]) if len(inner) > 1 else True, "a round step"


# Hand-worked with the bitmap font (a label of n characters is 6 n - 1 units wide; two labels
# side by side need half their widths and LABEL_ROOM = 12 between their centres, one above the
# other TEXT_HEIGHT + 2 = 9) on the 100-unit bar:
@pytest.mark.parametrize(
    "low, high, scale, vertical, expected",
    [
        # 298.15-692.4 (the 298-692, labelled 400 and 600 before): the multiples of 100;
        # 300 (0.5 units) and 400 (25.8, needing (29 + 17) / 2 + 12 = 35 from "298.1") touch the low
        # end's label, 600 (23.4 from the high end) the high one's: 500 alone between the ends.
        (298.15, 692.4, "LINEAR", False, ["298.1", "500", "692.4"]),
        # Up the vertical bar 9 units apart suffice: 400 (25.9), 500, 600 (23.4 from 692).
        (298.0, 692.0, "LINEAR", True, ["298", "400", "500", "600", "692"]),
        # 0.19-4.98 on a logarithmic bar (ln 26.21 = 3.266 over 100 units; "2" and "4" before):
        # 1-2-5 within the decades: 0.2 (1.6 units) and 0.5 (29.6 < (23 + 17) / 2 + 12 = 32) touch
        # "0.19"; 1 (50.8) and 2 (72.1, 27.9 >= 26 from "4.98") fit, 21.3 >= 17 apart.
        (0.19, 4.98, "LOG", False, ["0.19", "1", "2", "4.98"]),
        (1.0, 10.0, "LOG", False, ["1", "2", "5", "10"]),
        # 1 to 10^4: 1-2-5 and each decade (25 units apart, labels "10", "1000" of 11 and 23) do
        # not fit; every second decade does: 100 at the middle, the ends written as powers of ten.
        (1.0, 1e4, "LOG", False, ["1", "100", "10⁴"]),
        # 44 decades (the automatic range, "1E-40, 1E-20" before): a power every 5 decades
        # is 12.2 units apart for labels of 29; every 10th: 10⁻³⁰ (24.4) touches 10⁻⁴⁰, 10⁻¹⁰ and 1
        # touch "10"; 10⁻²⁰ at 48.8 stays, between the ends.
        (1e-40, 10.0, "LOG", False, ["10⁻⁴⁰", "10⁻²⁰", "10"]),
        # Within a decade the round steps too, where their logarithms lie (100 ln(v / 3) / ln(8 / 3)):
        # 1-2-5 gives 5 alone; steps of 1: 4 (29.3), 5 (52.1), 6 (70.7), 22.8 and 18.6 >= 17 apart;
        # 7 (86.4) touches "8".
        (3.0, 8.0, "LOG", False, ["3", "4", "5", "6", "8"]),
        # 298-692 up a vertical logarithmic bar: 500 alone of 1-2-5; the steps of 100 give three.
        (298.0, 692.0, "LOG", True, ["298", "400", "500", "600", "692"]),
    ],
)
def test_tick_values_hand_worked(low, high, scale, vertical, expected):
    values = legend.ticks(low, high, value_scale=scale, vertical=vertical)
    assert [legend.format_tick(v) for v in values] == expected


def test_a_logarithmic_bar_marks_its_decades():
    # 1 to 10^4: 25 units a decade, every power marked; 10^-40 to 10: 2.44 units a decade,
    # under MINOR_ROOM = 3, so every second power (4.9 apart).
    assert legend.minor_ticks(1.0, 1e4, value_scale="LOG") == pytest.approx([1.0, 10.0, 100.0, 1e3, 1e4])
    marks = legend.minor_ticks(1e-40, 10.0, value_scale="LOG")
    assert len(marks) == 21 and marks[0] == pytest.approx(1e-40) and marks[-1] == pytest.approx(1.0)
    assert legend.minor_ticks(1.0, 1e4) == [], "none on a linear bar"


def test_a_log_legend_puts_its_ticks_at_the_logarithm_of_their_values():
    """On a logarithmic scale the tick of 100 over [1, 10^4] is halfway along the bar (the
    table is even in the logarithm); on a linear one, near the left end. The decades between
    have shorter marks."""
    scale = 1
    log = legend.draw_legend("rho", ramp(), (1.0, 1e4), scale, "LOG")
    linear = legend.draw_legend("rho", ramp(), (1.0, 1e4), scale)
    tick_row = (legend.PAD + legend.TEXT_HEIGHT + legend.TITLE_GAP + 2 * legend.STRIP) * scale
    bar_x = (log.shape[1] - legend.BAR_LENGTH * scale) // 2
    ticks_at = np.nonzero(log[tick_row + legend.MINOR_TICK, bar_x : bar_x + legend.BAR_LENGTH, 0] == 1.0)[0]
    marks_at = np.nonzero(log[tick_row, bar_x : bar_x + legend.BAR_LENGTH, 0] == 1.0)[0]
    assert legend.ticks(1.0, 1e4, value_scale="LOG") == [1.0, 100.0, 1e4]
    assert list(ticks_at) == [round(f * (legend.BAR_LENGTH - 1)) for f in (0.0, 0.5, 1.0)]
    assert list(marks_at) == [round(f * (legend.BAR_LENGTH - 1)) for f in (0.0, 0.25, 0.5, 0.75, 1.0)]
    assert not np.array_equal(log, linear)


def test_tick_labels_are_compact_and_follow_the_format():
    assert [legend.format_tick(v) for v in legend.ticks(0.0, 1.0)] == ["0", "0.5", "1"]
    assert legend.format_tick(-0.0) == "0"
    assert legend.format_tick(1200.0) == "1200"
    assert legend.format_tick(123456.0) == "1.235×10⁵" and legend.format_tick(-1e-7) == "-10⁻⁷"
    assert legend.ticks(0.5, 0.5) == [0.5], "a constant field: its one value"
    assert [legend.format_tick(v, "%.2f") for v in legend.ticks(0.0, 1.0, label_format="%.2f")] == [
        "0.00",
        "0.50",
        "1.00",
    ]
    assert legend.format_tick(123456.0, "%.1e") == "1.2e+05", "another format is written as it is"
    legend.check_format("%.1f K")
    for bad in ("%d %d", "K", "%s%", "%("):
        with pytest.raises(ValueError, match="does not format one number"):
            legend.check_format(bad)


def test_a_vertical_bar_runs_up_from_its_low_end_with_its_labels_on_the_right():
    scale = 2
    tile = legend.draw_legend("t", ramp(), (0.0, 1.0), scale, units="K", orientation="VERTICAL")
    assert tile.shape[0] == legend.VERTICAL_HEIGHT_UNITS * scale
    top = (legend.PAD + legend.TEXT_HEIGHT + legend.TITLE_GAP + legend.TEXT_HEIGHT // 2) * scale
    column = tile[top : top + legend.BAR_LENGTH * scale, legend.PAD * scale]
    # The colour strip: blue (0) at the bottom, red (1) at the top.
    assert np.allclose(column[-1, :3], [0.0, 0.0, 1.0]) and np.allclose(column[0, :3], [1.0, 0.0, 0.0])
    assert np.allclose(column[::-1, 0], np.linspace(0.0, 1.0, len(column)), atol=1e-5)
    heading = tile[legend.PAD * scale : (legend.PAD + legend.TEXT_HEIGHT) * scale, legend.PAD * scale :, 0]
    mask = legend.text_mask("t [K]", scale)
    assert np.array_equal(heading[:, : mask.shape[1]] == 1.0, mask == 1.0), "the title with its units"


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
    title = tile[legend.PAD : legend.PAD + 7, legend.PAD : legend.PAD + legend.text_width("abc")]
    assert np.array_equal(title[..., 0] == 1.0, legend.text_mask("abc") == 1.0)


def label_band(tile, scale):
    y = (legend.HEIGHT_UNITS - legend.PAD - legend.TEXT_HEIGHT) * scale
    return tile[y : y + legend.TEXT_HEIGHT * scale, :, 0] == 1.0


def test_the_labels_follow_the_range():
    first = legend.draw_legend("t", ramp(), (0.0, 1.0), 1)
    second = legend.draw_legend("t", ramp(), (0.0, 1000.0), 1)
    assert label_band(first, 1).any() and label_band(second, 1).any()
    assert first.shape != second.shape or not np.array_equal(label_band(first, 1), label_band(second, 1))


@pytest.mark.parametrize("corner", legend.CORNERS)
def test_placement_in_its_corner_sized_by_the_image_height(corner):
    width, height = 640, 400
    layer = legend.legend_layer([spec(corner=corner, size=0.2)], width, height)
    rows, cols = np.nonzero(layer[..., 3] > 0)
    scale = legend.legend_scale(0.2, height)
    assert rows.max() - rows.min() + 1 == legend.HEIGHT_UNITS * scale == 80
    margin = round(0.02 * height)
    assert (rows.min() == margin) if corner.startswith("TOP") else (rows.max() == height - 1 - margin)
    assert (cols.min() == margin) if corner.endswith("LEFT") else (cols.max() == width - 1 - margin)


@pytest.mark.parametrize("position", [(0.0, 0.0), (1.0, 1.0), (0.5, 0.5), (0.25, 0.8)])
def test_placement_anywhere_keeps_the_legend_inside_the_margins(position):
    """(0, 0) puts the legend in the bottom-left corner, (1, 1) in the top-right, and every
    position in between moves it linearly over the room the image leaves around it."""
    width, height = 640, 400
    layer = legend.legend_layer([spec(corner=legend.ANYWHERE, position=position)], width, height)
    rows, cols = np.nonzero(layer[..., 3] > 0)
    h, w = rows.max() - rows.min() + 1, cols.max() - cols.min() + 1
    margin = round(0.02 * height)
    assert cols.min() == margin + round(position[0] * (width - 2 * margin - w))
    assert rows.max() == height - 1 - margin - round(position[1] * (height - 2 * margin - h))
    assert np.array_equal(
        layer,
        legend.legend_layer(
            [spec(corner=legend.ANYWHERE, position=position), spec(corner=legend.ANYWHERE, position=position)],
            width,
            height,
        ),
    )


def test_legends_in_one_corner_stack_and_equal_ones_are_drawn_once():
    a, b = spec(title="a"), spec(title="b", value_range=(0.0, 1.0))
    one = legend.legend_layer([a], 800, 600)
    twice = legend.legend_layer([a, spec(title="a")], 800, 600)
    both = legend.legend_layer([a, b], 800, 600)
    assert np.array_equal(one, twice)
    rows = np.nonzero(both[..., 3].max(axis=1) > 0)[0]
    assert len(rows) > 2 * legend.HEIGHT_UNITS * legend.legend_scale(0.2, 600) - 1
    assert np.array_equal(both[one[..., 3] > 0], one[one[..., 3] > 0]), "the first stays in the corner"


def test_one_bar_per_colour_map_where_the_first_of_its_legends_puts_it():
    first = legend.legend_layer([spec(corner="TOP_LEFT")], 800, 600)
    shared = legend.legend_layer([spec(corner="TOP_LEFT"), spec(corner="BOTTOM_RIGHT")], 800, 600)
    assert np.array_equal(first, shared), "two objects showing one map: one bar"
    apart = legend.legend_layer([spec(corner="TOP_LEFT"), spec(corner="BOTTOM_RIGHT", units="K")], 800, 600)
    assert not np.array_equal(first, apart)


def test_a_time_label_lies_in_its_corner_once_per_text():
    label = legend.TextLabel("t = 0.5", "TOP_LEFT", 0.2)
    layer = legend.legend_layer([label, legend.TextLabel("t = 0.5", "TOP_LEFT", 0.2), spec()], 800, 600)
    scale = legend.legend_scale(0.2, 600)  # as a legend of size 0.2
    tile = legend.draw_label("t = 0.5", scale)
    margin = round(0.02 * 600)
    assert np.array_equal(layer[margin : margin + tile.shape[0], margin : margin + tile.shape[1]], tile)
    assert not layer[margin + tile.shape[0] : margin + 2 * tile.shape[0], : margin * 4].any(), "drawn once"
    text = tile[
        legend.PAD * scale : (legend.PAD + legend.TEXT_HEIGHT) * scale, legend.PAD * scale : -legend.PAD * scale, 0
    ]
    assert np.array_equal(text == 1.0, legend.text_mask("t = 0.5", scale) == 1.0)


def test_a_field_name_s_units_are_the_bar_s_units():
    assert split_units("temperature [K]") == ("temperature", "K")
    assert split_units("p (Pa)") == ("p", "Pa")
    assert split_units("rho(x) (kg/m³)") == ("rho(x)", "kg/m³")
    assert split_units("temperature [°C] µm²") == ("temperature [°C] µm²", ""), "text after the units: none"
    assert split_units("T") == ("T", "") and split_units("[K]") == ("[K]", "")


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
