"""How a frame splits into tiles for farms (engine/tiles.py): the rows of tile k of n, the
command-line option, the output paths; the Blender and OpenJD side is tests/blender/test_tiles.py."""

import numpy as np
import pytest

from engine.tiles import EmptyTile, TileError, frame_path, requested_tile, tile_output, tile_rows, tile_view
from export.views import View


@pytest.mark.parametrize(
    "height,n,block", [(30, 4, 1), (1080, 7, 1), (5, 5, 1), (7, 1, 1), (1080, 16, 32), (45, 3, 16)]
)
def test_tiles_partition_the_rows_in_whole_blocks(height, n, block):
    rows = [tile_rows(k, n, height, block) for k in range(n)]
    assert rows[0][0] == 0 and rows[-1][1] == height
    assert all(a[1] == b[0] and a[0] < a[1] for a, b in zip(rows, rows[1:]))
    assert all(top % block == 0 for top, _ in rows), "each band starts a block"
    assert tile_rows(1, 4, 30) == (8, 15)  # rows ceil(30 * 1 / 4) to ceil(30 * 2 / 4)


def test_bands_fall_on_the_codecs_blocks_from_the_top():
    # 45 rows in 3 tiles: ZIP's 16-row blocks are rows 0-16, 16-32, 32-45 (the last one short), one a tile.
    assert [tile_rows(k, 3, 45, 16) for k in range(3)] == [(0, 16), (16, 32), (32, 45)]
    # 32-row blocks (PIZ, B44, DWAA...): two, ceil(2 * 1 / 3) = 1 and ceil(2 * 2 / 3) = 2 blocks
    # before tiles 1 and 2: tile 2 has none.
    assert [tile_rows(k, 3, 45, 32) for k in range(3)] == [(0, 32), (32, 45), (45, 45)]
    # DWAB's 256 rows: one block, tile 0's.
    assert [tile_rows(k, 3, 45, 256) for k in range(3)] == [(0, 45), (45, 45), (45, 45)]


def test_a_tile_without_rows_says_why():
    view = View(np.eye(4), "perspective", 64, 45, (-1.0, 1.0, -0.7, 0.7))
    assert tile_view(view, (1, 3), 32).region == (0, 32, 64, 45)
    with pytest.raises(EmptyTile, match=r"tile 2 of 3 has no rows: the frame's 45 rows are 2 blocks of 32"):
        tile_view(view, (2, 3), 32)


def test_the_tile_option_follows_blenders_double_dash():
    assert requested_tile(["blender", "-b", "x.blend", "-f", "3"]) is None
    assert requested_tile(["blender", "-b", "x.blend", "--", "--cellcast-tile", "2/4"]) == (2, 4)
    assert requested_tile(["blender", "--cellcast-tile", "2/4"]) is None, "Blender's own arguments are not ours"
    for bad in ("4/4", "2", "-1/4", "a/b"):
        with pytest.raises(TileError, match=rf"--cellcast-tile takes K/N.*got '{bad}'"):
            requested_tile(["blender", "--", "--cellcast-tile", bad])


def test_output_paths_are_blenders():
    assert frame_path("/out/frame_####", 3) == "/out/frame_0003"
    assert frame_path("/out/f_##_x", 12) == "/out/f_12_x"
    assert frame_path("/out/frame_", 7) == "/out/frame_0007"
    assert frame_path(tile_output("/out/frame_####", 2), 3) == "/out/frame_0003_tile2"
