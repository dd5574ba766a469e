"""Farm tiles with every codec Blender offers (issue 28): a 64x45 frame rendered whole and as
3 tiles (`-- --cellcast-tile K/3`, as a farm worker's command line passes it) for each EXR
codec of the multilayer and the single-layer format at half and full float (and a multilayer
file's passes interleaved in one part, Blender 5.2's option), and as a PNG; the
tiles assembled by the extension's own assembly are the single render, every block of every
part as stored (the lossy codecs' too) and every channel's pixels bit for bit.

Without the split's alignment the bands would be rows 0-15, 15-30 and 30-45, inside ZIP's
16-row and the 32-row blocks (PIZ, B44, DWAA...): with it they are whole blocks from the top,
the data window's first scanline (Blender writes the image's top row there), and a frame of
fewer blocks than tiles leaves tiles without rows (DWAB's one 256-row block: tiles 1 and 2).
"""

import os
import re

import numpy as np
import pytest

from engine import tile_images, tiles
from fixtures.volume_files import write_gradient_cube

WIDTH, HEIGHT, TILES, FRAME = 64, 45, 3, 1
FORMATS = ("OPEN_EXR_MULTILAYER", "OPEN_EXR")


def render_every_codec(cube_path, out):
    """(In Blender) For each EXR format, depth and codec offered (and PNG), the frame rendered
    whole, then as each tile, then assembled by engine.tiles; the runs' paths, and what an
    empty tile's render printed."""
    import sys

    import bpy
    from scene_helpers import add_camera, addon_module, empty_scene, enable_passes, import_volume, printed_by

    tiling = addon_module("engine.tiles")
    scene = empty_scene(WIDTH, HEIGHT)
    add_camera(scene, location=(0.2, -0.1, 4.0), lens=40.0)
    obj = import_volume(cube_path)
    obj.cellcast.density = 2.0
    obj.rotation_euler = (0.2, 0.3, 0.0)
    enable_passes(scene)
    scene.frame_set(FRAME)
    settings = scene.render.image_settings
    argv = list(sys.argv)

    def render(pattern, tile=None):
        sys.argv = argv + (["--", tiling.TILE_OPTION, f"{tile}/{TILES}"] if tile is not None else [])
        # A still's path is taken as it is ('#' stays): the frame's file as -f names it.
        scene.render.filepath = tiling.frame_path(pattern if tile is None else tiling.tile_output(pattern, tile), FRAME)
        try:
            return printed_by(lambda: bpy.ops.render.render(write_still=True))[1]
        finally:
            sys.argv = argv

    def run(name, extension):
        pattern = f"{out}/{name}/frame_####"
        render(pattern)
        printed = [render(pattern, k) for k in range(TILES)]
        assembled = tiling.assemble(pattern, FRAME, TILES, extension)
        single = tiling.frame_path(pattern, FRAME) + extension
        return {"name": name, "single": single, "assembled": assembled, "pattern": pattern, "printed": printed}

    runs = []
    for file_format in FORMATS:
        if bpy.app.version >= (5, 0, 0):
            settings.media_type = "MULTI_LAYER_IMAGE" if file_format == "OPEN_EXR_MULTILAYER" else "IMAGE"
        settings.file_format = file_format
        for depth in ("16", "32"):
            settings.color_depth = depth
            # The codecs offered at this depth (B44 and B44A at half float only).
            for codec in [item.identifier for item in settings.bl_rna.properties["exr_codec"].enum_items]:
                try:
                    settings.exr_codec = codec
                except TypeError:
                    continue
                runs.append(dict(run(f"{file_format}-{depth}-{codec}", ".exr"), codec=codec))
    if hasattr(settings, "use_exr_interleave"):  # 5.2+: a multilayer file's passes in one part
        settings.media_type, settings.file_format = "MULTI_LAYER_IMAGE", "OPEN_EXR_MULTILAYER"
        settings.color_depth, settings.use_exr_interleave = "16", True
        for codec in ("DWAB", "B44"):
            settings.exr_codec = codec
            runs.append(dict(run(f"OPEN_EXR_MULTILAYER-16-{codec}-interleaved", ".exr"), codec=codec))
    if bpy.app.version >= (5, 0, 0):
        settings.media_type = "IMAGE"
    settings.file_format, settings.color_mode, settings.color_depth = "PNG", "RGBA", "8"
    return {"exr": runs, "png": run("PNG", ".png"), "version": bpy.app.version_string}


_sessions = {}


@pytest.fixture
def codec_runs(blender, tmp_path_factory):
    """render_every_codec's result in the line's session, run once for this module's tests."""
    if blender.line not in _sessions:
        folder = tmp_path_factory.mktemp(f"codecs-{blender.line}")
        cube = write_gradient_cube(folder / "cube.vtu", scale=1.0, n=6)
        _sessions[blender.line] = blender.run(render_every_codec, cube_path=cube, out=str(folder))
    return _sessions[blender.line]


def exr_pixels(path):
    """{(part, channel): pixels as stored (half, float or uint), rows top down} of every part."""
    import OpenEXR

    with OpenEXR.File(str(path), separate_channels=True) as exr:
        return {
            (part.name(), name): np.asarray(channel.pixels)
            for part in exr.parts
            for name, channel in part.channels.items()
        }


@pytest.mark.smoke
def test_every_exr_codec_assembles_into_the_single_render(codec_runs):
    runs = codec_runs["exr"]
    codecs = {run["codec"] for run in runs}
    # Blender's codecs (4.2: no HTJ2K), each at half and full float but B44 and B44A (half only), in both formats.
    assert {"NONE", "RLE", "ZIPS", "ZIP", "PIZ", "PXR24", "B44", "B44A", "DWAA", "DWAB"} <= codecs
    assert len([run for run in runs if "interleaved" not in run["name"]]) == len(FORMATS) * (2 * len(codecs) - 2)
    for run in runs:
        single, assembled = tile_images.read(run["single"]), tile_images.read(run["assembled"])
        # The codec chosen (5.x writes data passes, Depth, Cells, Failed, with ZIP where it is lossy), whose
        # blocks are the file's largest: the split the tile renders used is the one the assembly reads.
        written = {tile_images.EXR_CODECS[part.layout[3]] for part in single.parts}
        assert tile_images.EXR_CODECS[tiles.BLENDER_EXR_CODECS[run["codec"]]] in written, (run["name"], written)
        assert single.block == tile_images.EXR_LINES_PER_BLOCK[tiles.BLENDER_EXR_CODECS[run["codec"]]], run["name"]
        assert assembled.layout == single.layout, run["name"]
        for number, part in enumerate(single.parts):
            assert assembled.parts[number].chunks == part.chunks, (run["name"], part.layout[0], "every block's bytes")
        whole, frame = exr_pixels(run["single"]), exr_pixels(run["assembled"])
        assert frame.keys() == whole.keys() and len(whole) >= (7 if "MULTILAYER" in run["name"] else 4), run["name"]
        for key, pixels in whole.items():
            assert frame[key].dtype == pixels.dtype and frame[key].tobytes() == pixels.tobytes(), (run["name"], key)
        alpha = next(pixels for (_, name), pixels in whole.items() if name.endswith("A"))
        # The volume crosses every band's edge (rows 15-30 hold it), so a row from the wrong tile shows.
        assert alpha.shape == (HEIGHT, WIDTH) and (alpha[10:35].max(axis=1) > 0.2).all(), run["name"]


@pytest.mark.smoke
def test_tiles_are_whole_blocks_and_tiles_past_the_blocks_render_empty(codec_runs):
    for run in codec_runs["exr"]:
        block = tile_images.read(run["single"]).block
        bands = [tiles.tile_rows(k, TILES, HEIGHT, block) for k in range(TILES)]
        whole = exr_pixels(run["single"])
        for k, (top, end) in enumerate(bands):
            tile = exr_pixels(tiles.frame_path(tiles.tile_output(run["pattern"], k), FRAME) + ".exr")
            for key, pixels in tile.items():
                outside = np.ones(HEIGHT, dtype=bool)
                outside[top:end] = False
                if key[1] in "RGBA" or ".Combined." in key[1]:  # (Depth starts at Blender's 1e10)
                    assert not pixels[outside].any(), (run["name"], k, key, "nothing drawn outside the band")
                if run["codec"] in ("NONE", "ZIP", "PIZ"):  # lossless: the band's rows are the frame's
                    assert pixels[top:end].tobytes() == whole[key][top:end].tobytes(), (run["name"], k, key)
            if top == end:
                assert f"tile {k} of {TILES} has no rows: the frame's {HEIGHT} rows are" in run["printed"][k]
    dwab = next(run for run in codec_runs["exr"] if run["codec"] == "DWAB")
    assert "has no rows: the frame's 45 rows are 1 blocks of 256" in dwab["printed"][2], dwab["printed"][2][-2000:]


@pytest.mark.smoke
def test_png_tiles_assemble_into_the_single_render(codec_runs):
    from PIL import Image

    run = codec_runs["png"]
    whole, assembled = np.asarray(Image.open(run["single"])), np.asarray(Image.open(run["assembled"]))
    assert whole.shape == (HEIGHT, WIDTH, 4) and assembled.dtype == whole.dtype == np.uint8
    assert np.array_equal(assembled, whole) and whole[..., 3].max() > 80


@pytest.mark.smoke
def test_a_missing_tile_fails_naming_it_an_empty_one_is_not_needed(codec_runs):
    run = next(run for run in codec_runs["exr"] if run["name"] == "OPEN_EXR_MULTILAYER-32-PIZ")
    # PIZ's 32-row blocks: rows 0-32 in tile 0, 32-45 in tile 1, none in tile 2.
    empty, needed = (tiles.frame_path(tiles.tile_output(run["pattern"], k), FRAME) + ".exr" for k in (2, 1))
    os.remove(empty)
    os.remove(run["assembled"])
    assert tiles.assemble(run["pattern"], FRAME, TILES, ".exr") == run["assembled"]
    os.remove(needed)
    os.remove(run["assembled"])
    with pytest.raises(tiles.TileError, match=rf"frame 1: tile 1 of 3 is missing: {re.escape(needed)}"):
        tiles.assemble(run["pattern"], FRAME, TILES, ".exr")
    assert not os.path.exists(run["assembled"])
