"""Tiles for render farms (issue 28): the Open Job Description template farm/tiled_render.openjd.yaml,
run by `openjd run` (a farm worker's session on one machine), renders each frame of a 3-frame
animation as 4 bands of rows by separate Blender processes and assembles them into the frame's
file: every part and channel of the multilayer EXR, and a PNG, equal to the bit to the same
frames rendered by a single process. A missing tile makes the assembly fail, naming it.

The workers' `blender` is a real Blender binary, Debian's (4.3.2, whose multilayer EXR is one
part, and 5.2.2, one part per pass; test_distribution_blender.py's roots), through a wrapper
that runs it in its root: every command line is the template's as a farm runs it, and the
assembly runs in a Blender without OpenImageIO's Python module.
"""

import os
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import DISTRIBUTION_BLENDERS
from exr_files import read_channels
from fixtures.volume_files import write_gradient_cube
from test_distribution_blender import DebianBlender, skip_unless_made

REPO = Path(__file__).resolve().parents[2]
TEMPLATE = REPO / "farm" / "tiled_render.openjd.yaml"
OPENJD = Path(sys.executable).parent / "openjd"
ADDON = "bl_ext.user_default.cellcast"
FRAMES, TILES = (1, 2, 3), 4
WIDTH, HEIGHT = 32, 24


@pytest.fixture(scope="module", params=DISTRIBUTION_BLENDERS, ids=lambda suite: f"debian-{suite}")
def debian_blender(request, extension_zip, tmp_path_factory):
    """Debian's Blender of the suite, the extension installed as test_distribution_blender.py does."""
    skip_unless_made(request.param)
    blender = DebianBlender(
        request.param, tmp_path_factory.mktemp(f"debian-{request.param}-user"), tmp_path_factory.getbasetemp()
    )
    blender.extension_command("install-file", "-r", "user_default", "-e", str(extension_zip))
    return blender


def save_moving_volume(cube_path, blend_path, extension):
    """(In Blender) A .blend of a gradient cube turning and moving in front of a perspective
    camera over frames 1-3, every pass on, writing 32-bit multilayer EXR or 8-bit RGBA PNG."""
    import bpy
    from scene_helpers import add_camera, empty_scene, enable_passes, import_volume

    scene = empty_scene(WIDTH, HEIGHT)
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


def worker_blender(debian, folder):
    """An executable `blender` for the workers: Debian's binary in its root (the repository and
    pytest's temporary folders bound into it at their paths), the extension's sandbox as its
    user resources."""
    path = folder / "blender"
    command = debian.chroot("blender", env=[f"BLENDER_USER_RESOURCES={debian.user_resources}"])
    path.write_text(f'#!/bin/sh\nexec {shlex.join(command)} "$@"\n')
    path.chmod(0o755)
    return str(path)


def run_template(worker, blend, pattern, extension, frames, step_args):
    """`openjd run` of the template's job over `frames`, the workers' Blender `worker`."""
    parameters = {
        "BlendFile": blend,
        "Output": pattern,
        "Frames": f"{frames[0]}-{frames[-1]}",
        "Tiles": TILES,
        "TileIndices": f"0-{TILES - 1}",
        "Extension": extension,
        "Blender": worker,
    }
    arguments = [flag for name, value in parameters.items() for flag in ("-p", f"{name}={value}")]
    return subprocess.run(
        [str(OPENJD), "run", str(TEMPLATE), "--step", "AssembleFrames", *step_args, *arguments],
        capture_output=True,
        text=True,
    )


def tiled_job(debian, tmp_path, extension, frames):
    """(single render folder, tiled output pattern, the job's runner) after the single-process
    render of `frames` and the template's job over them."""
    if not OPENJD.exists():
        pytest.skip("openjd-cli is not installed (tools/requirements-dev.txt)")
    cube = write_gradient_cube(tmp_path / "cube.vtu", scale=1.0, n=6)
    blend = tmp_path / "scene.blend"
    debian.run(save_moving_volume, cube_path=cube, blend_path=str(blend), extension=extension)
    worker = worker_blender(debian, tmp_path)
    single = subprocess.run(
        [worker, "-b", str(blend), "--factory-startup", "--addons", ADDON, "-E", "CELLCAST"]
        + ["-o", str(tmp_path / "single" / "frame_####"), "-a"],
        capture_output=True,
        text=True,
    )
    assert single.returncode == 0, single.stdout[-3000:] + single.stderr[-3000:]
    pattern = str(tmp_path / "tiled" / "frame_####")
    job = run_template(worker, blend, pattern, extension, frames, ["--run-dependencies"])
    assert job.returncode == 0, job.stdout[-6000:] + job.stderr[-3000:]
    return tmp_path / "single", pattern, lambda frames: run_template(worker, blend, pattern, extension, frames, [])


def exr_layout(path):
    """What a reader of the file sees beside the pixels: each part's name, compression, data
    window, and its channels' types."""
    import OpenEXR

    with OpenEXR.File(str(path), separate_channels=True) as exr:
        return [
            (
                part.name(),
                str(part.header["compression"]),
                np.asarray(part.header["dataWindow"]).tolist(),
                {name: str(channel.pixels.dtype) for name, channel in part.channels.items()},
            )
            for part in exr.parts
        ]


def test_openjd_tiles_assemble_into_the_single_render(debian_blender, tmp_path):
    single, pattern, assemble = tiled_job(debian_blender, tmp_path, ".exr", FRAMES)
    tiled = Path(pattern).parent
    for frame in FRAMES:
        whole = read_channels(single / f"frame_{frame:04d}.exr")
        assembled = read_channels(tiled / f"frame_{frame:04d}.exr")
        assert set(assembled) == set(whole) and len(whole) >= 7, sorted(assembled)
        for name in whole:
            assert np.array_equal(assembled[name].view(np.uint32), whole[name].view(np.uint32)), (frame, name)
        assert exr_layout(tiled / f"frame_{frame:04d}.exr") == exr_layout(single / f"frame_{frame:04d}.exr")
        # Every block as Blender stored it.
        size = os.path.getsize(tiled / f"frame_{frame:04d}.exr")
        assert size <= 1.1 * os.path.getsize(single / f"frame_{frame:04d}.exr"), size
        assert whole["ViewLayer.Combined.A"].max() > 0.3, "the frame shows the volume"
        # Each tile drew its band of rows alone: 24 rows in ZIP's (Blender's default) 16-row blocks are
        # two blocks for 4 tiles: rows 0-16 in tile 0, 16-24 in tile 2 (ceil(2 * 2 / 4) = 1 block before it),
        # none in tiles 1 and 3, which render empty.
        for k, (top, end) in enumerate([(0, 16), (16, 16), (16, 24), (24, 24)]):
            alpha = read_channels(tiled / f"frame_{frame:04d}_tile{k}.exr")["ViewLayer.Combined.A"]
            outside = np.ones(HEIGHT, dtype=bool)
            outside[top:end] = False
            assert not alpha[outside].any() and np.array_equal(alpha[top:end], whole["ViewLayer.Combined.A"][top:end])
    # A missing tile: the template's assembly task fails, naming it, and writes nothing.
    os.remove(tiled / "frame_0002_tile2.exr")
    os.remove(tiled / "frame_0002.exr")
    failed = assemble((2,))
    assert failed.returncode != 0
    assert f"frame 2: tile 2 of 4 is missing: {tiled / 'frame_0002_tile2.exr'}" in failed.stdout, failed.stdout[-3000:]
    assert not (tiled / "frame_0002.exr").exists()


# One line: 4.3.2's PNG writer uses all five row filters (5.2.2's four), the EXR test runs on both.
@pytest.mark.parametrize("debian_blender", ["trixie"], indirect=True, ids=lambda suite: f"debian-{suite}")
def test_png_tiles_assemble_into_the_single_render(debian_blender, tmp_path):
    from PIL import Image

    single, pattern, _ = tiled_job(debian_blender, tmp_path, ".png", (2,))
    whole = np.asarray(Image.open(single / "frame_0002.png"))
    assembled = np.asarray(Image.open(Path(pattern).parent / "frame_0002.png"))
    assert whole.shape == (HEIGHT, WIDTH, 4) and assembled.dtype == whole.dtype == np.uint8
    assert np.array_equal(assembled, whole)
    assert whole[..., 3].max() > 80
    shutil.rmtree(single)
