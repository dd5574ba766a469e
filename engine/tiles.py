"""Tiles for render farms (issue 28): one frame split into n bands of rows, each rendered by
its own worker (`blender -b ... -f F -- --cellcast-tile K/N`) into a full-size image where
only its rows are drawn, and assembled into the frame's file by `assemble` (every part and
channel of a multilayer EXR, or a PNG), bit for bit the single render: a tile is the render
with a region (its own view culling), and every pixel's ray is the same.

`tile_rows` is the split both sides use: its bands are whole blocks of the output's rows
(an OpenEXR codec compresses 1, 16, 32 or 256 scanlines together, counted from the data
window's top; a PNG's block is a row), so every block of the frame's file lies in one tile and
the assembly copies it as stored, lossy codecs included. The band's pixels land where the
full render puts them; the rest of a tile's image stays empty (zero). With fewer blocks than
tiles some tiles have no rows: they render nothing (an empty image) and the assembly takes
nothing from them, so a farm job of N tiles runs whatever the frame's size.
"""

import dataclasses
import os
import re
import sys

from . import tile_images

TILE_OPTION = "--cellcast-tile"
# Blender's EXR codecs (image_settings.exr_codec) -> the OpenEXR compression it writes
# (tile_images' codes): OpenEXR's names, but HTJ2K (Blender 5.2 and later) writes HTJ2K32.
BLENDER_EXR_CODECS = {**{name: code for code, name in tile_images.EXR_CODECS.items()}, "HTJ2K": 11}


class TileError(Exception):
    """A tile that cannot be rendered or assembled, and why (final renders report it)."""


def requested_tile(argv=None):
    """(k, n) of `--cellcast-tile K/N` among Blender's arguments after `--`, or None."""
    argv = sys.argv if argv is None else argv
    extra = argv[argv.index("--") + 1 :] if "--" in argv else []
    if TILE_OPTION not in extra:
        return None
    i = extra.index(TILE_OPTION)
    value = extra[i + 1] if i + 1 < len(extra) else ""
    match = re.fullmatch(r"(\d+)/(\d+)", value)
    if not match or not int(match[1]) < int(match[2]):
        raise TileError(f"{TILE_OPTION} takes K/N, tile K of N counted from 0 (0 <= K < N), got {value!r}")
    return int(match[1]), int(match[2])


class EmptyTile(Exception):
    """A tile with no rows (the frame has fewer blocks of rows than tiles): nothing to render."""


def block_count(height, block):
    """The blocks of `block` rows an image `height` rows high is stored in (the last may be short)."""
    return -(-height // block)


def tile_rows(k, n, height, block=1):
    """(first, end) rows, from the top, of tile k of n of an image `height` rows high stored
    in blocks of `block` rows from the top: of its B blocks, ceil(k B / n) to ceil((k + 1) B / n)
    (ceil: tile 0 always has some); first == end where B < n leaves tile k none."""
    blocks = block_count(height, block)
    first, end = (min(-(-(i * blocks) // n) * block, height) for i in (k, k + 1))
    return first, end


def block_rows(image_settings):
    """The rows each block of the file Blender writes with `image_settings` (a scene's
    render.image_settings) holds: its EXR codec's scanlines, 1 for other formats. (Under a
    lossy codec Blender 5.x writes the data passes with ZIP, whose 16 rows divide its 32 or
    256: the chosen codec's blocks are the file's largest, which the assembly reads.)"""
    if image_settings.file_format not in ("OPEN_EXR", "OPEN_EXR_MULTILAYER"):
        return 1
    codec = BLENDER_EXR_CODECS.get(image_settings.exr_codec)
    if codec is None:
        raise TileError(
            f"Tiles cannot align to the EXR codec {image_settings.exr_codec!r} (its blocks' rows are not known): "
            f"choose one of {', '.join(sorted(BLENDER_EXR_CODECS))} in Output Properties > Output"
        )
    return tile_images.EXR_LINES_PER_BLOCK[codec]


def tile_view(view, tile, block):
    """The View of tile (k, n) of `view` written in blocks of `block` rows: the whole width,
    the tile's rows, as a region. Raises EmptyTile where it has no rows."""
    k, n = tile
    if view.region is not None:
        raise TileError("Tiles split the whole frame: turn the render border off to render a tile")
    first, end = tile_rows(k, n, view.height, block)
    if first == end:
        raise EmptyTile(
            f"tile {k} of {n} has no rows: the frame's {view.height} rows are {block_count(view.height, block)} blocks of {block} "
            f"(its codec's), fewer than {n} tiles; it renders empty and the assembly needs none of it"
        )
    return dataclasses.replace(view, region=(0, first, view.width, end))


def frame_path(pattern, frame):
    """Blender's output path of `frame`: the last run of '#' replaced by the zero-padded frame
    number, or four digits appended where there is none."""
    runs = list(re.finditer(r"#+", pattern))
    if not runs:
        return f"{pattern}{frame:04d}"
    run = runs[-1]
    return f"{pattern[: run.start()]}{frame:0{len(run.group())}d}{pattern[run.end() :]}"


def tile_output(pattern, k):
    """The output pattern (-o) of tile k for the frame's pattern: `_tile<k>` appended."""
    return f"{pattern}_tile{k}"


def assemble(pattern, frame, tiles, extension):
    """Writes frame `frame` of output `pattern` (as -o takes it, e.g. /out/frame_####) from
    its `tiles` tiles (tile_output's files) with `extension` (".exr", ".png"); returns the
    path written. The split is tile 0's file's: its blocks of rows (its codec's); tiles
    without rows are not read. Raises TileError naming a missing or mismatched tile."""
    paths = [frame_path(tile_output(pattern, k), frame) + extension for k in range(tiles)]
    output = frame_path(pattern, frame) + extension
    try:
        first = _tile_image(frame, 0, tiles, paths[0])
        bands = [tile_rows(k, tiles, first.height, first.block) for k in range(tiles)]
        used = [k for k, (top, end) in enumerate(bands) if top < end]
        images = {0: first, **{k: _tile_image(frame, k, tiles, paths[k]) for k in used[1:]}}
        for k, image in images.items():
            if type(image) is not type(first) or image.layout != first.layout:
                raise TileError(
                    f"frame {frame}: tile {k} ({paths[k]}) is not a tile of {paths[0]}'s image "
                    f"(other format, size, channels or compression)"
                )
        tile_images.write_rows(output, images, [k for k in used for _ in range(*bands[k])])
    except tile_images.ImageFileError as error:
        raise TileError(f"frame {frame}: {error}") from None
    except OSError as error:
        raise TileError(f"frame {frame}: cannot write {output} ({error.strerror})") from None
    return output


def _tile_image(frame, k, tiles, path):
    if not os.path.isfile(path):
        raise TileError(f"frame {frame}: tile {k} of {tiles} is missing: {path}")
    return tile_images.read(path)


def main(argv=None):
    """The assembly command: Blender's arguments after `--` are
    `OUTPUT_PATTERN FRAME TILES EXTENSION`; exits non-zero naming what is wrong."""
    argv = sys.argv if argv is None else argv
    args = argv[argv.index("--") + 1 :] if "--" in argv else []
    try:
        pattern, frame, tiles, extension = args
        written = assemble(pattern, int(frame), int(tiles), extension)
    except (ValueError, TileError) as error:
        message = (
            str(error)
            if isinstance(error, TileError)
            else (f"usage: -- OUTPUT_PATTERN FRAME TILES EXTENSION (e.g. /out/frame_#### 3 4 .exr), got {args}")
        )
        print(f"Cellcast: {message}", file=sys.stderr)
        sys.exit(1)
    print(f"Cellcast: assembled {written}")
