"""Tiles for render farms (issue 28): the Open Job Description template farm/tiled_render.openjd.yaml,
run by `openjd run` (a farm worker's session on one machine), renders each frame of a 3-frame
animation as 4 bands of rows by separate Blender processes and assembles them into the frame's
file: every part and channel of the multilayer EXR, and a PNG, equal to the bit to the same
frames rendered by a single process. A missing tile makes the assembly fail, naming it.

The workers' `blender` is blender_command.py (the bpy module has no command line) in the
extension's sandbox; every command line is the template's as a farm runs it.
"""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from exr_files import read_channels
from fixtures.volume_files import write_gradient_cube

REPO = Path(__file__).resolve().parents[2]
TEMPLATE = REPO / "farm" / "tiled_render.openjd.yaml"
OPENJD = Path(sys.executable).parent / "openjd"
ADDON = "bl_ext.user_default.cellcast"
FRAMES, TILES = (1, 2, 3), 4


def save_moving_volume(cube_path, blend_path, extension):
    """(In Blender) A .blend of a gradient cube turning and moving in front of a perspective
    camera over frames 1-3, every pass on, writing 32-bit multilayer EXR or 8-bit RGBA PNG."""
    import bpy
    from scene_helpers import add_camera, empty_scene, enable_passes, import_volume

    scene = empty_scene(40, 30)
    add_camera(scene, location=(0.2, -0.1, 5.0), lens=40.0)
    obj = import_volume(cube_path)
    obj.cellcast.density = 2.0
    for frame, x, turn in ((1, -0.4, 0.2), (3, 0.4, 0.8)):
        obj.location.x, obj.rotation_euler = x, (turn, 0.3, 0.0)
        obj.keyframe_insert("location", frame=frame)
        obj.keyframe_insert("rotation_euler", frame=frame)
    enable_passes(scene)
    settings = scene.render.image_settings
    if extension == ".exr":
        if bpy.app.version >= (5, 0, 0):
            settings.media_type = "MULTI_LAYER_IMAGE"
        settings.file_format = "OPEN_EXR_MULTILAYER"
        settings.color_depth = "32"
    else:
        if bpy.app.version >= (5, 0, 0):
            settings.media_type = "IMAGE"
        settings.file_format = "PNG"
        settings.color_mode = "RGBA"
    scene.frame_start, scene.frame_end = FRAMES[0], FRAMES[-1]
    bpy.ops.wm.save_as_mainfile(filepath=blend_path)
    return {}


def worker_blender(blender, folder):
    """An executable `blender` for the workers: blender_command.py in the sandbox."""
    path = folder / "blender"
    env = {
        "BLENDER_USER_RESOURCES": str(blender.user_resources),
        "PYTHONNOUSERSITE": "1",
        "PYTHONPATH": os.pathsep.join([str(Path(__file__).parent), str(REPO)]),
    }
    exports = " ".join(f"{k}='{v}'" for k, v in env.items())
    path.write_text(
        f"#!/bin/sh\nexec env {exports} '{blender.python}' '{Path(__file__).parent / 'blender_command.py'}' \"$@\"\n"
    )
    path.chmod(0o755)
    return str(path)


def tiled_job(blender, tmp_path, extension, frames):
    """(single render folder, tiled output pattern, worker blender) after the single-process
    render of `frames` and the template's job over them."""
    if not OPENJD.exists():
        pytest.skip("openjd-cli is not installed (tools/requirements-dev.txt)")
    cube = write_gradient_cube(tmp_path / "cube.vtu", scale=1.0, n=6)
    blend = tmp_path / "scene.blend"
    blender.run(save_moving_volume, cube_path=cube, blend_path=str(blend), extension=extension)
    worker = worker_blender(blender, tmp_path)
    single = subprocess.run(
        [
            worker,
            "-b",
            str(blend),
            "--factory-startup",
            "--addons",
            ADDON,
            "-E",
            "CELLCAST",
            "-o",
            str(tmp_path / "single" / "frame_####"),
            "-a",
        ],
        capture_output=True,
        text=True,
    )
    assert single.returncode == 0, single.stdout[-3000:] + single.stderr[-3000:]
    pattern = str(tmp_path / "tiled" / "frame_####")
    first, last = frames[0], frames[-1]
    job = subprocess.run(
        [
            str(OPENJD),
            "run",
            str(TEMPLATE),
            "--step",
            "AssembleFrames",
            "--run-dependencies",
            "-p",
            f"BlendFile={blend}",
            "-p",
            f"Output={pattern}",
            "-p",
            f"Frames={first}-{last}",
            "-p",
            f"Tiles={TILES}",
            "-p",
            f"TileIndices=0-{TILES - 1}",
            "-p",
            f"Extension={extension}",
            "-p",
            f"Blender={worker}",
        ],
        capture_output=True,
        text=True,
    )
    assert job.returncode == 0, job.stdout[-6000:] + job.stderr[-3000:]
    return tmp_path / "single", pattern, worker


def test_openjd_tiles_assemble_into_the_single_render(blender, tmp_path):
    single, pattern, worker = tiled_job(blender, tmp_path, ".exr", FRAMES)
    tiled = Path(pattern).parent
    for frame in FRAMES:
        whole = read_channels(single / f"frame_{frame:04d}.exr")
        assembled = read_channels(tiled / f"frame_{frame:04d}.exr")
        assert set(assembled) == set(whole) and len(whole) >= 7, sorted(assembled)
        for name in whole:
            assert np.array_equal(assembled[name].view(np.uint32), whole[name].view(np.uint32)), (frame, name)
        assert whole["ViewLayer.Combined.A"].max() > 0.3, "the frame shows the volume"
        # Each tile drew its band of rows alone (30 rows in 4: 0-7, 7-15, 15-22, 22-30).
        for k, (top, end) in enumerate([(0, 7), (7, 15), (15, 22), (22, 30)]):
            alpha = read_channels(tiled / f"frame_{frame:04d}_tile{k}.exr")["ViewLayer.Combined.A"]
            outside = np.ones(30, dtype=bool)
            outside[top:end] = False
            assert not alpha[outside].any() and np.array_equal(alpha[top:end], whole["ViewLayer.Combined.A"][top:end])
    # A missing tile: the assembly fails, naming it, and writes nothing.
    os.remove(tiled / "frame_0002_tile2.exr")
    os.remove(tiled / "frame_0002.exr")
    failed = subprocess.run(
        [
            worker,
            "-b",
            "--factory-startup",
            "--addons",
            ADDON,
            "--python-exit-code",
            "1",
            "--python-expr",
            "from bl_ext.user_default.cellcast.engine import tiles; tiles.main()",
            "--",
            pattern,
            "2",
            str(TILES),
            ".exr",
        ],
        capture_output=True,
        text=True,
    )
    assert failed.returncode != 0
    assert f"frame 2: tile 2 of 4 is missing: {tiled / 'frame_0002_tile2.exr'}" in failed.stderr, failed.stderr[-2000:]
    assert not (tiled / "frame_0002.exr").exists()


def test_png_tiles_assemble_into_the_single_render(blender, tmp_path):
    from PIL import Image

    single, pattern, _ = tiled_job(blender, tmp_path, ".png", (2,))
    whole = np.asarray(Image.open(single / "frame_0002.png"))
    assembled = np.asarray(Image.open(Path(pattern).parent / "frame_0002.png"))
    assert whole.shape == (30, 40, 4) and assembled.dtype == whole.dtype == np.uint8
    assert np.array_equal(assembled, whole)
    assert whole[..., 3].max() > 80
    shutil.rmtree(single)
