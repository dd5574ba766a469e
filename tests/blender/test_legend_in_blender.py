"""The colour legend in final renders: in the Combined pass of the EXR and the PNG with the
colour map's end colours at the bar's ends, alone in its own Legend pass, gone when turned
off, following the range the render used, and drawing any text a field's name carries.

The layout's sizes (in font units) follow the font the add-on draws with in Blender (its UI
font through blf, or the bitmap font where blf cannot draw into a buffer), so the scenarios
return them; the tests measure the images with those."""

import types

import numpy as np
import pytest
from exr_files import read_channels

from fixtures.paraview_files import write_time_series
from fixtures.volume_files import write_gradient_cube

WIDTH, HEIGHT = 320, 240
VIRIDIS_ENDS = ((0x44, 0x01, 0x54), (0xFD, 0xE7, 0x25))  # #440154, #fde725


LAYOUT = ("HEIGHT_UNITS", "PAD", "TEXT_HEIGHT", "TITLE_GAP", "STRIP", "BAR_LENGTH", "BACKING")


def layout():
    """(In Blender) The add-on's legend layout sizes, by name."""
    from scene_helpers import addon_module

    drawn = addon_module("legend.bar")
    return {name: getattr(drawn, name) for name in LAYOUT} | {"FONT": type(drawn.FONT).__name__}


def legend_renders(cube_path, pvd, out_dir):
    """(In Blender) A viridis volume (the import's preset, Standard view transform) rendered
    with its legend to PNG, then to multilayer EXR with the Legend pass: with the range
    0..1, with 0..1000, with the legend off, placed anywhere at (0, 1): the top left, and
    there with a title and units of the user's on a vertical bar; a .pvd's time label."""
    import bpy
    from scene_helpers import (
        add_camera,
        empty_scene,
        import_volume,
        write_multilayer_exr,
    )

    scene = empty_scene(WIDTH, HEIGHT)
    scene.render.dither_intensity = 0.0
    add_camera(scene, location=(0.0, 0.0, 10.0), ortho_scale=4.0)
    obj = import_volume(cube_path, legend=True)
    settings = obj.cellcast
    settings.use_auto_range = False
    settings.range_min, settings.range_max = 0.0, 1.0
    scene.view_layers[0].cellcast.use_pass_legend = True
    from scene_helpers import addon_module

    drawn = addon_module("legend.bar")
    scale = drawn.legend_scale(settings.legend_size, HEIGHT)
    found = {
        "view": scene.view_settings.view_transform,
        "corner": settings.legend_corner,
        "scale": scale,
        "title": settings.field,
        "layout": layout(),
        "title_mask": drawn.text_mask(settings.field, scale).tolist(),
        "ramp_ends": [list(settings.color_ramp.evaluate(t)) for t in (0.0, 1.0)],
    }
    scene.render.image_settings.file_format = "PNG"
    scene.render.image_settings.color_mode = "RGBA"
    scene.render.filepath = f"{out_dir}/legend"
    bpy.ops.render.render(write_still=True)
    found["png"] = scene.render.filepath + ".png"
    found["on"] = write_multilayer_exr(scene, f"{out_dir}/on")
    settings.range_max = 1000.0
    found["wide_range"] = write_multilayer_exr(scene, f"{out_dir}/wide")
    settings.range_max = 1.0
    settings.show_legend = False
    found["off"] = write_multilayer_exr(scene, f"{out_dir}/off")
    settings.show_legend = True
    settings.legend_corner = "ANYWHERE"
    settings.legend_position = (0.0, 1.0)
    found["top_left"] = write_multilayer_exr(scene, f"{out_dir}/top_left")
    # The user's title and units, on a vertical bar there.
    settings.legend_title, settings.legend_units, settings.legend_orientation = "Density", "g/cm³", "VERTICAL"
    vertical_scale = drawn.legend_scale(settings.legend_size, HEIGHT, "VERTICAL")
    found["titled"] = write_multilayer_exr(scene, f"{out_dir}/titled")
    found["titled_scale"] = vertical_scale
    found["titled_mask"] = drawn.text_mask("Density [g/cm³]", vertical_scale).tolist()
    # A .pvd's time label, alone in the Legend pass (no legends) at frame 2: its step at t = 0.5.
    settings.show_legend = False
    series = import_volume(pvd)
    series.cellcast.show_time = True
    scene.frame_set(2)
    found["time"] = write_multilayer_exr(scene, f"{out_dir}/time")
    found["time_tile"] = drawn.draw_label("t = 0.5", drawn.legend_scale(series.cellcast.legend_size, HEIGHT)).tolist()
    return found


def rgba(channels, name):
    return np.stack([channels[f"ViewLayer.{name}.{c}"] for c in "RGBA"], axis=-1)


def box(layer):
    """(top, left, height, width) of what the Legend pass covers."""
    rows, cols = np.nonzero(layer[..., 3] > 0)
    return rows.min(), cols.min(), rows.max() - rows.min() + 1, cols.max() - cols.min() + 1


def bar_ends(image, legend_box, scale, legend):
    """The pixels at the colour strip's two ends (middle row)."""
    top, left, _, width = legend_box
    y = top + (legend.PAD + legend.TEXT_HEIGHT + legend.TITLE_GAP + legend.STRIP // 2) * scale
    x = left + (width // scale - legend.BAR_LENGTH) // 2 * scale
    return image[y, x], image[y, x + legend.BAR_LENGTH * scale - 1]


def text_row(layer, legend_box, row_units, scale, legend):
    """The red channel of the legend's text row starting `row_units` below its top."""
    top, left, _, width = legend_box
    y = top + row_units * scale
    return layer[y : y + legend.TEXT_HEIGHT * scale, left : left + width, 0]


def drawn_text(mask, legend):
    """The red channel of white text of coverage `mask` over the legend's backing."""
    backing = legend.BACKING[0] * legend.BACKING[3]
    return mask + (1.0 - mask) * backing


def title_region(layer, legend_box, scale, legend, mask):
    """The legend's title row where `mask` (the title's drawing) lies."""
    row = text_row(layer, legend_box, legend.PAD, scale, legend)
    return row[:, legend.PAD * scale : legend.PAD * scale + mask.shape[1]]


def test_the_legend_renders_into_combined_png_and_its_own_pass(blender, tmp_path):
    from PIL import Image  # the test's side only: Blender's Python has no Pillow

    # The field's name carries its units, as many writers put them: the title line shows them.
    cube = write_gradient_cube(tmp_path / "gradient.vtu", scale=1.0, name="density [kg/m³]")
    pvd = write_time_series(tmp_path, times=[0.0, 0.5, 1.0], parts=1, n=2)
    found = blender.run(legend_renders, cube_path=cube, pvd=pvd, out_dir=str(tmp_path))
    assert found["view"] == "Standard" and found["corner"] == "BOTTOM_RIGHT"
    scale, legend = found["scale"], types.SimpleNamespace(**found["layout"])
    on, off, wide = (read_channels(found[k]) for k in ("on", "off", "wide_range"))
    layer, combined_on, combined_off = rgba(on, "Legend"), rgba(on, "Combined"), rgba(off, "Combined")

    # In its corner, sized by the image height.
    top, left, height, width = legend_box = box(layer)
    margin = round(0.02 * min(WIDTH, HEIGHT))
    assert height == legend.HEIGHT_UNITS * scale
    assert (top + height, left + width) == (HEIGHT - margin, WIDTH - margin)
    # The Legend pass is the legend alone: Combined is it laid over the render without it.
    assert combined_on[..., 3].max() > 0 and np.abs(combined_on - combined_off).max() > 0.5
    assert np.allclose(combined_on, layer + (1.0 - layer[..., 3:4]) * combined_off, atol=1e-5)
    outside = np.ones(layer.shape[:2], dtype=bool)
    outside[top : top + height, left : left + width] = False
    assert not layer[outside].any()
    # Turned off, nothing of it is left.
    assert not rgba(off, "Legend").any()
    # Placed anywhere: at (0, 1), the top left inside the margins, the same legend.
    moved = rgba(read_channels(found["top_left"]), "Legend")
    assert box(moved) == (margin, margin, height, width)
    assert np.array_equal(
        moved[margin : margin + height, margin : margin + width], layer[top : top + height, left : left + width]
    )

    # The bar's ends are the ramp's end colours: in the EXR (scene-linear) and in the PNG.
    for pixel, expected in zip(bar_ends(combined_on, legend_box, scale, legend), found["ramp_ends"]):
        assert np.allclose(pixel[:3], expected[:3], atol=1e-4) and pixel[3] == 1.0, (pixel, expected)
    png = np.asarray(Image.open(found["png"]).convert("RGBA")).astype(int)
    for pixel, expected in zip(bar_ends(png, legend_box, scale, legend), VIRIDIS_ENDS):
        assert np.abs(pixel - (*expected, 255)).max() <= 3, (pixel, expected)

    # A changed range changes the tick labels, not the title.
    wide_layer = rgba(wide, "Legend")
    wide_box = box(wide_layer)
    label_row = legend.HEIGHT_UNITS - legend.PAD - legend.TEXT_HEIGHT
    labels, wide_labels = (
        text_row(lay, b, label_row, scale, legend) > 0.5 for lay, b in ((layer, legend_box), (wide_layer, wide_box))
    )
    assert labels.any() and wide_labels.any()
    assert labels.shape != wide_labels.shape or not np.array_equal(labels, wide_labels)
    mask = np.array(found["title_mask"])
    title = title_region(layer, legend_box, scale, legend, mask)
    assert np.allclose(title, drawn_text(mask, legend), atol=1e-5), "the title is the font's drawing of it"
    assert np.array_equal(title, title_region(wide_layer, wide_box, scale, legend, mask))

    # The title and units the user gave, read back from the Legend pass: the font's drawing of
    # "Density [g/cm³]" (units in brackets), on a bar taller than wide.
    titled = rgba(read_channels(found["titled"]), "Legend")
    titled_box = box(titled)
    assert titled_box[2] > titled_box[3], "vertical"
    mask = np.array(found["titled_mask"])
    assert np.allclose(
        title_region(titled, titled_box, found["titled_scale"], legend, mask), drawn_text(mask, legend), atol=1e-5
    ), "the user's title and units"

    # The time label: "t = 0.5" (frame 2's step) at the top left, inside the margins, alone.
    time_layer, tile = rgba(read_channels(found["time"]), "Legend"), np.array(found["time_tile"])
    assert box(time_layer) == (margin, margin, *tile.shape[:2])
    assert np.allclose(time_layer[margin : margin + tile.shape[0], margin : margin + tile.shape[1]], tile, atol=1e-5)


UNICODE_NAME = "temperature [°C] µm²"
# The same with what the bitmap font of before lacked drawn as it drew them.
AS_QUESTION_MARKS = "TEMPERATURE ??C? ?M?"


def unicode_legend(cube_path, out_path):
    """(In Blender) The legend of a volume whose field is named UNICODE_NAME, 0.5 of the image
    tall, rendered with its Legend pass; the font's drawings of the name, of it in capitals,
    and of it as the bitmap font drew it before."""
    from scene_helpers import add_camera, addon_module, empty_scene, import_volume, write_multilayer_exr

    scene = empty_scene(960, 480)
    add_camera(scene, location=(0.0, 0.0, 10.0), ortho_scale=4.0)
    obj = import_volume(cube_path, legend=True)
    obj.cellcast.legend_size = 0.5
    scene.view_layers[0].cellcast.use_pass_legend = True
    drawn = addon_module("legend.bar")
    scale = drawn.legend_scale(obj.cellcast.legend_size, 480)
    masks = {
        text: drawn.text_mask(text, scale).tolist()
        for text in (obj.cellcast.field, obj.cellcast.field.upper(), AS_QUESTION_MARKS)
    }
    return {
        "title": obj.cellcast.field,
        "scale": scale,
        "layout": layout(),
        "masks": masks,
        "exr": write_multilayer_exr(scene, out_path),
    }


def check_unicode_legend(found, tmp_path):
    from PIL import Image

    assert found["title"] == UNICODE_NAME
    scale, legend = found["scale"], types.SimpleNamespace(**found["layout"])
    masks = {text: np.array(mask) for text, mask in found["masks"].items()}
    layer = rgba(read_channels(found["exr"]), "Legend")
    Image.fromarray((np.clip(layer, 0, 1) * 255).astype(np.uint8)).save(tmp_path / "legend.png")  # to look at
    mask = masks[UNICODE_NAME]
    title = title_region(layer, box(layer), scale, legend, mask)
    assert np.allclose(title, drawn_text(mask, legend), atol=1e-5), "the title is the font's drawing of the name"
    question = masks[AS_QUESTION_MARKS]
    assert mask.shape != question.shape or np.abs(mask - question).max() > 0.5, (
        "brackets, degree, micro and squared are drawn, not as '?'"
    )
    return masks


@pytest.mark.smoke
def test_a_field_name_with_units_and_symbols_draws_as_it_is_written(blender, tmp_path):
    cube = write_gradient_cube(tmp_path / "gradient.vtu", scale=1.0, name=UNICODE_NAME)
    found = blender.run(unicode_legend, cube_path=cube, out_path=str(tmp_path / "unicode"))
    if blender.line == "4.2":
        # 4.2's blf cannot draw into an image buffer: the bitmap font, capitals only.
        assert found["layout"]["FONT"] == "BitmapFont"
        check_unicode_legend(found, tmp_path)
        return
    assert found["layout"]["FONT"] == "BlenderFont", "Blender 4.3 and later draw with their UI font"
    masks = check_unicode_legend(found, tmp_path)
    upper = masks[UNICODE_NAME.upper()]
    assert masks[UNICODE_NAME].shape != upper.shape or np.abs(masks[UNICODE_NAME] - upper).max() > 0.5, (
        "lower case is drawn as lower case"
    )


def legends_in_two_files(first_path, second_path, out_path):
    """(In Blender) F12 with a legend, then another file opened (Blender drops the fonts that
    scripts loaded) and F12 of another volume, with a legend of another title: each render's
    EXR."""
    from scene_helpers import add_camera, empty_scene, import_volume, write_multilayer_exr

    exrs = []
    for i, path in enumerate((first_path, second_path)):
        scene = empty_scene(320, 160)
        add_camera(scene, location=(0.0, 0.0, 10.0), ortho_scale=4.0)
        import_volume(path, legend=True)
        scene.view_layers[0].cellcast.use_pass_legend = True
        exrs.append(write_multilayer_exr(scene, f"{out_path}_{i}"))
    return exrs


def test_the_legend_draws_after_another_file_is_opened(blender, tmp_path):
    # The legend's font was kept by its id, which Blender forgets when it opens a file: F12
    # then failed with "bind_imbuf: unknown fontid" (tools/demo.sh's second scene).
    first = write_gradient_cube(tmp_path / "first.vtu", scale=1.0, name="pressure")
    second = write_gradient_cube(tmp_path / "second.vtu", scale=1.0, name="temperature")
    for exr in blender.run(legends_in_two_files, first_path=first, second_path=second, out_path=str(tmp_path / "f12")):
        assert rgba(read_channels(exr), "Legend")[..., 3].max() > 0.9, "the legend is drawn"
