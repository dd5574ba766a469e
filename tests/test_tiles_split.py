"""How a frame splits into tiles for farms (engine/tiles.py): the rows of tile k of n, the
command-line option, the output paths; the Blender and OpenJD side is tests/blender/test_tiles.py."""

import pytest

from engine.tiles import TileError, frame_path, requested_tile, tile_output, tile_rows


@pytest.mark.parametrize("height,n", [(30, 4), (1080, 7), (5, 5), (7, 1)])
def test_tiles_partition_the_rows(height, n):
    rows = [tile_rows(k, n, height) for k in range(n)]
    assert rows[0][0] == 0 and rows[-1][1] == height
    assert all(a[1] == b[0] and a[0] < a[1] for a, b in zip(rows, rows[1:]))
    assert tile_rows(1, 4, 30) == (7, 15)  # 30 * 1 // 4, 30 * 2 // 4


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
