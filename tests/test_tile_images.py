"""Putting a frame together from its tiles' files (engine/tile_images.py), against files the
real libraries write: OpenEXR's (every scanline codec, lossy ones included, half and float
channels, one part and several) and Pillow's PNG, read back with the same libraries; the
Blender side is tests/blender/test_tiles.py and test_tiles_codecs.py."""

import numpy as np
import OpenEXR
import pytest
from PIL import Image

from engine import tile_images, tiles

HEIGHT, WIDTH = 37, 11  # 37 rows: ZIP's 16-row blocks straddle the bands below
BANDS = [(0, 5), (5, 20), (20, 21), (21, 37)]  # rows split as PNG's, and OpenEXR's 1-row codecs', may be
CODECS = [
    *[OpenEXR.NO_COMPRESSION, OpenEXR.RLE_COMPRESSION, OpenEXR.ZIPS_COMPRESSION, OpenEXR.ZIP_COMPRESSION],
    *[OpenEXR.PIZ_COMPRESSION, OpenEXR.PXR24_COMPRESSION, OpenEXR.B44_COMPRESSION, OpenEXR.B44A_COMPRESSION],
    *[OpenEXR.DWAA_COMPRESSION, OpenEXR.DWAB_COMPRESSION, OpenEXR.HTJ2K256_COMPRESSION, OpenEXR.HTJ2K32_COMPRESSION],
]


def row_source(bands=BANDS):
    return np.concatenate([np.full(end - top, k) for k, (top, end) in enumerate(bands)])


def tile_pixels(seed, dtype):
    """Each tile's own pixels everywhere (so a row from the wrong tile shows), with NaN, inf and
    -0 among them (bit for bit, not only equal as numbers)."""
    values = np.random.default_rng(seed).normal(size=(HEIGHT, WIDTH)).astype(dtype)
    values[seed % HEIGHT, :3] = [np.nan, np.inf, -0.0]
    return values


def write_exr(path, seed, compression, pixels=tile_pixels):
    parts = [
        OpenEXR.Part(
            {"compression": compression, "type": OpenEXR.scanlineimage, "RenderTime": f"{seed} s"},
            {f"ViewLayer.{name}.{c}": pixels(seed * 7 + i, dtype) for i, (name, c, dtype) in enumerate(passes)},
            name,
        )
        for name, passes in {
            "Combined": [("Combined", c, np.float32) for c in "RGBA"],
            "Depth": [("Depth", "Z", np.float16)],
        }.items()
    ]
    with OpenEXR.File(parts) as exr:
        exr.write(str(path))


def read_parts(path):
    with OpenEXR.File(str(path), separate_channels=True) as exr:
        return [
            (
                part.name(),
                part.header["compression"],
                np.asarray(part.header["dataWindow"]).tolist(),
                {name: channel.pixels for name, channel in part.channels.items()},
            )
            for part in exr.parts
        ]


@pytest.mark.parametrize("compression", CODECS, ids=lambda codec: codec.name)
def test_exr_parts_take_each_block_from_its_tile(tmp_path, compression):
    paths = [tmp_path / f"tile{k}.exr" for k in range(len(BANDS))]
    for k, path in enumerate(paths):
        write_exr(path, k, compression)
    images = [tile_images.read(path) for path in paths]
    assert all(image.layout == images[0].layout for image in images)
    # The split of tiles.py: whole blocks (16 rows for ZIP: 0-16, 16-32, 32-37 and an empty tile 3).
    bands = [tiles.tile_rows(k, len(BANDS), HEIGHT, images[0].block) for k in range(len(BANDS))]
    tile_images.write_rows(tmp_path / "frame.exr", images, row_source(bands))
    tiles_read = [read_parts(path) for path in paths]
    assembled = read_parts(tmp_path / "frame.exr")
    assert [part[:3] for part in assembled] == [part[:3] for part in tiles_read[0]], "names, codec, data window"
    assert [part[3][name].dtype for part in assembled for name in part[3]] == [np.float32] * 4 + [np.float16]
    for number, (_, _, _, channels) in enumerate(assembled):
        for name, pixels in channels.items():
            for k, (top, end) in enumerate(bands):
                # What the tile's file holds (a lossy codec's values as it decodes them), bit for bit.
                expected = tiles_read[k][number][3][name][top:end]
                assert np.array_equal(pixels[top:end].view(np.uint8), expected.view(np.uint8)), (name, k)
    frame = tile_images.read(tmp_path / "frame.exr")
    lines = frame.parts[0].lines
    for number, part in enumerate(frame.parts):
        owners = [row_source(bands)[block * lines] for block in range(len(part.chunks))]
        assert part.chunks == [images[k].parts[number].chunks[b] for b, k in enumerate(owners)], "blocks as stored"
    with OpenEXR.File(str(tmp_path / "frame.exr")) as exr:
        assert exr.parts[0].header["RenderTime"] == "0 s", "the first tile's header, as stored"


def test_exr_block_of_rows_from_several_tiles_is_refused(tmp_path):
    paths = [tmp_path / f"tile{k}.exr" for k in range(len(BANDS))]
    for k, path in enumerate(paths):
        write_exr(path, k, OpenEXR.PIZ_COMPRESSION)
    images = [tile_images.read(path) for path in paths]
    # Rows 0-5 of tile 0 and 5-20 of tile 1 in PIZ's first block (rows 0-32).
    with pytest.raises(
        tile_images.ImageFileError,
        match=r"tile0\.exr: the block of rows 0 to 32 of part 'Combined' \(PIZ\) would take rows of several tiles",
    ):
        tile_images.write_rows(tmp_path / "frame.exr", images, row_source())
    assert not (tmp_path / "frame.exr").exists()


@pytest.mark.parametrize("mode,dtype", [("RGBA", np.uint8), ("RGB", np.uint8), ("I;16", np.uint16)])
def test_png_rows_from_each_tile(tmp_path, mode, dtype):
    rng = np.random.default_rng(3)
    paths, tiles = [], []
    for k in range(len(BANDS)):
        channels = {"RGBA": 4, "RGB": 3}.get(mode)
        shape = (HEIGHT, WIDTH, channels) if channels else (HEIGHT, WIDTH)
        pixels = rng.integers(0, np.iinfo(dtype).max, shape, endpoint=True).astype(dtype)
        pixels[HEIGHT // 2 :] //= 8  # smooth rows too, so that libpng picks every filter
        paths.append(tmp_path / f"tile{k}.png")
        Image.fromarray(pixels).save(paths[-1])
        tiles.append(pixels)
    images = [tile_images.read(path) for path in paths]
    tile_images.write_rows(tmp_path / "frame.png", images, row_source())
    assembled = np.asarray(Image.open(tmp_path / "frame.png"))
    assert assembled.dtype == dtype and assembled.shape == tiles[0].shape
    for k, (top, end) in enumerate(BANDS):
        assert np.array_equal(assembled[top:end], tiles[k][top:end]), k


def test_not_an_image(tmp_path):
    path = tmp_path / "tile0.exr"
    path.write_bytes(b"\x76\x2f\x31\x01\x02\x00")
    with pytest.raises(tile_images.ImageFileError, match=r"tile0\.exr: the file ends early"):
        tile_images.read(path)
    path.write_text("hello")
    with pytest.raises(tile_images.ImageFileError, match=r"tile0\.exr: neither an OpenEXR file nor a PNG"):
        tile_images.read(path)


def test_a_tile_of_another_image_is_named(tmp_path):
    for k, height in enumerate((24, 24, 23)):
        Image.fromarray(np.zeros((height, 8, 4), np.uint8)).save(tmp_path / f"frame_0005_tile{k}.png")
    with pytest.raises(tiles.TileError, match=r"frame 5: tile 2 \(.*frame_0005_tile2\.png\) is not a tile of"):
        tiles.assemble(str(tmp_path / "frame_####"), 5, 3, ".png")
    assert not (tmp_path / "frame_0005.png").exists()
