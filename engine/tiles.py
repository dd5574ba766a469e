"""Tiles for render farms (issue 28): one frame split into n bands of rows, each rendered by
its own worker (`blender -b ... -f F -- --cellcast-tile K/N`) into a full-size image where
only its rows are drawn, and assembled into the frame's file by `assemble` (every part and
channel of a multilayer EXR, or a PNG), bit for bit the single render: a tile is the render
with a region (its own view culling), and every pixel's ray is the same.

`tile_rows` is the split both sides use. The band's pixels land where the full render puts
them; the rest of a tile's image stays empty (zero).
"""

import dataclasses
import os
import re
import sys

from . import tile_images

TILE_OPTION = "--cellcast-tile"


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


def tile_rows(k, n, height):
    """(first, end) rows, from the top, of tile k of n of an image `height` rows high."""
    return k * height // n, (k + 1) * height // n


def tile_view(view, tile):
    """The View of tile (k, n) of `view`: the whole width, the tile's rows, as a region."""
    k, n = tile
    if view.region is not None:
        raise TileError("Tiles split the whole frame: turn the render border off to render a tile")
    if n > view.height:
        raise TileError(f"{n} tiles do not fit in an image {view.height} pixels high")
    first, end = tile_rows(k, n, view.height)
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
    path written. Raises TileError naming a missing or mismatched tile."""
    paths = [frame_path(tile_output(pattern, k), frame) + extension for k in range(tiles)]
    for k, path in enumerate(paths):
        if not os.path.isfile(path):
            raise TileError(f"frame {frame}: tile {k} of {tiles} is missing: {path}")
    output = frame_path(pattern, frame) + extension
    try:
        images = [tile_images.read(path) for path in paths]
        for k, image in enumerate(images[1:], 1):
            if type(image) is not type(images[0]) or image.layout != images[0].layout:
                raise TileError(
                    f"frame {frame}: tile {k} ({paths[k]}) is not a tile of {paths[0]}'s image "
                    f"(other format, size, channels or compression)"
                )
        height = images[0].height
        tile_images.write_rows(output, images, [k for k in range(tiles) for _ in range(*tile_rows(k, tiles, height))])
    except tile_images.ImageFileError as error:
        raise TileError(f"frame {frame}: {error}") from None
    except OSError as error:
        raise TileError(f"frame {frame}: cannot write {output} ({error.strerror})") from None
    return output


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
