"""Importing frames the volume: the scene's camera is aimed at it when it does not see it whole
or shows it over less than 60 % of the frame's width and height, so that its projection fills
the frame; a camera is added when there is none; a camera already showing it well stays, and
the option leaves the camera alone. Measured on the F12 image: the Depth pass is finite exactly
where a ray meets the volume, whatever its opacity (the factory cube may hide part of it)."""

import numpy as np
import pytest

from exr_files import read_channels
from fixtures.data import data_file
from fixtures.volume_files import write_box, write_cube

MISS_DEPTH = 1e10  # compositing.MISS_DEPTH: what Depth holds where no volume was hit


def import_and_render(volume_path, out_path, startup, frame_camera=True, camera=None):
    """(In Blender) Import into Blender's startup scene (its camera and cube) or an empty one
    (with `camera`: (location, rotation, ortho scale or None) added first), render F12 at 10 %
    of the scene's 1920 x 1080 with the Depth pass; the EXR and whether the camera moved."""
    import bpy
    from scene_helpers import ENGINE, add_camera, write_multilayer_exr

    bpy.ops.wm.read_homefile(use_empty=not startup)
    scene = bpy.context.scene
    if camera is not None:
        location, rotation, ortho_scale = camera
        add_camera(scene, location=location, rotation=rotation, ortho_scale=ortho_scale)
    scene.render.engine = ENGINE
    scene.render.resolution_percentage = 10
    scene.view_layers[0].use_pass_z = True
    bpy.context.view_layer.update()  # the added camera's world matrix
    before = scene.camera.matrix_world.copy() if scene.camera else None
    bpy.ops.cellcast.import_volume(filepath=volume_path, frame_camera=frame_camera)
    if scene.camera is None:
        return {"camera": False}
    moved = before is None or scene.camera.matrix_world != before
    return {"camera": True, "moved": moved, "exr": write_multilayer_exr(scene, out_path)}


def volume_extent(exr):
    """(share of the width, share of the height) the volume spans in the image, and whether
    it touches the image's edge (cut off)."""
    seen = read_channels(exr)["ViewLayer.Depth.Z"] < MISS_DEPTH
    assert seen.any(), "the volume is in the picture"
    rows, cols = np.flatnonzero(seen.any(axis=1)), np.flatnonzero(seen.any(axis=0))
    height, width = seen.shape
    spans = ((cols[-1] - cols[0] + 1) / width, (rows[-1] - rows[0] + 1) / height)
    edge = seen[0].any() or seen[-1].any() or seen[:, 0].any() or seen[:, -1].any()
    return spans, edge


def assert_fills_the_frame(found, name="the volume"):
    assert found["camera"] and found["moved"], name
    spans, cut_off = volume_extent(found["exr"])
    assert max(spans) >= 0.6, f"{name} spans {spans[0]:.0%} of the width, {spans[1]:.0%} of the height"
    assert not cut_off, f"{name} touches the frame's edge ({spans[0]:.0%} x {spans[1]:.0%})"
    return spans


# Made volumes, centred 2.5 m above the startup scene's origin (clear of its cube, 10.4 m from
# its camera): a 7 cm antenna (a pixel or two before), a 1 m cube (3.6 % of the image before), a
# 10 m pipe 10 cm thick (a bounding sphere would leave it at the frame's height: under half its
# width).
LIFT = 2.5
MADE = {
    name: ((x0, y0, z0 + LIFT), (x1, y1, z1 + LIFT), cells)
    for name, ((x0, y0, z0), (x1, y1, z1), cells) in {
        "antenna": ((-0.035, -0.002, -0.002), (0.035, 0.002, 0.002), (4, 1, 1)),
        "cube": ((-0.5, -0.5, -0.5), (0.5, 0.5, 0.5), (2, 2, 2)),
        "pipe": ((-5.0, -0.05, -0.05), (5.0, 0.05, 0.05), (20, 1, 1)),
    }.items()
}


def import_and_render_each(volume_paths, out_dir):
    """(In Blender) import_and_render of each file into the startup scene (read afresh for each)."""
    return [import_and_render(path, f"{out_dir}/f12_{i}", startup=True) for i, path in enumerate(volume_paths)]


def test_each_made_volume_fills_the_startup_cameras_frame(blender, tmp_path):
    paths = [str(write_box(tmp_path / f"{name}.vtu", *MADE[name])) for name in MADE]
    found = blender.run(import_and_render_each, volume_paths=paths, out_dir=str(tmp_path))
    for name, each in zip(MADE, found, strict=True):
        assert_fills_the_frame(each, name)


DATASETS = ["real/fire_ug.vtu", "paper/bluntfinxyz.bin", "paper/combxyz.bin", "paper/postxyz.bin", "paper/spx.vtk"]


# What differs from dataset to dataset is the add-on's Python reading a file and framing its
# bounds, the same on every line (the made volumes above are framed and rendered on every full
# line): one session on one full line.
@pytest.mark.one_full_line
def test_each_dataset_fills_the_startup_cameras_frame(blender, tmp_path):
    found = blender.run(
        import_and_render_each, volume_paths=[str(data_file(d)) for d in DATASETS], out_dir=str(tmp_path)
    )
    for dataset, each in zip(DATASETS, found, strict=True):
        assert_fills_the_frame(each, dataset)


def test_the_option_leaves_the_camera_alone(blender, tmp_path):
    found = blender.run(
        import_and_render,
        volume_path=str(data_file("real/fire_ug.vtu")),
        out_path=str(tmp_path / "f12"),
        startup=True,
        frame_camera=False,
    )
    assert found["camera"] and not found["moved"]
    assert volume_extent(found["exr"])[1], "the startup camera does not see the room fire whole"


def test_import_adds_a_camera_framing_the_volume(blender, tmp_path):
    pipe = write_box(tmp_path / "pipe.vtu", *MADE["pipe"])
    assert blender.run(
        import_and_render, volume_path=pipe, out_path=str(tmp_path / "none"), startup=False, frame_camera=False
    ) == {"camera": False}
    assert_fills_the_frame(
        blender.run(import_and_render, volume_path=pipe, out_path=str(tmp_path / "f12"), startup=False)
    )


def test_an_orthographic_camera_is_scaled_to_the_volume(blender, tmp_path):
    # Looking down -Z from above with a 100-unit-wide view: the 10 m pipe spans 10 % of it.
    pipe = write_box(tmp_path / "pipe.vtu", *MADE["pipe"])
    found = blender.run(
        import_and_render,
        volume_path=pipe,
        out_path=str(tmp_path / "f12"),
        startup=False,
        camera=((30.0, 20.0, 10.0), (0.0, 0.0, 0.0), 100.0),
    )
    width, _ = assert_fills_the_frame(found)
    assert 0.8 <= width <= 0.9, "the pipe's length fills FILL (85 %) of the width"


def test_a_camera_that_shows_the_volume_well_stays(blender, tmp_path):
    # Looking along +Y from 7 units at the cube [-1, 1]^3: its front face, 6 away, spans
    # 2 / (2 * 6 * tan) of the height with tan = 18 / 50 * 1080 / 1920 (50 mm lens, 36 mm
    # sensor across): 82 %, inside the frame, so the camera stays.
    cube = write_cube(tmp_path / "cube.vtu")
    found = blender.run(
        import_and_render,
        volume_path=cube,
        out_path=str(tmp_path / "f12"),
        startup=False,
        camera=((0.0, -7.0, 0.0), (np.pi / 2, 0.0, 0.0), None),
    )
    assert found["camera"] and not found["moved"]
    spans, cut_off = volume_extent(found["exr"])
    assert not cut_off and abs(spans[1] - 2 / (2 * 6 * 18 / 50 * 1080 / 1920)) < 0.03, spans


def test_the_blocks_of_a_multiblock_are_framed_together(blender, tmp_path):
    # Two blocks, two objects, 4 units apart: framed one by one, the camera would end up on
    # the last alone.
    for name, x in (("left", -3.0), ("right", 2.0)):
        write_box(tmp_path / f"{name}.vtu", (x, -0.5, -0.5), (x + 1.0, 0.5, 0.5))
    vtm = tmp_path / "blocks.vtm"
    vtm.write_text(
        '<?xml version="1.0"?>\n<VTKFile type="vtkMultiBlockDataSet" version="1.0">\n'
        '  <vtkMultiBlockDataSet>\n    <DataSet index="0" name="left" file="left.vtu"/>\n'
        '    <DataSet index="1" name="right" file="right.vtu"/>\n  </vtkMultiBlockDataSet>\n</VTKFile>\n'
    )
    found = blender.run(import_and_render, volume_path=str(vtm), out_path=str(tmp_path / "f12"), startup=False)
    assert_fills_the_frame(found)
    seen = read_channels(found["exr"])["ViewLayer.Depth.Z"] < MISS_DEPTH
    columns = np.flatnonzero(seen.any(axis=0))
    assert len(np.flatnonzero(np.diff(columns) > 1)) == 1, "both blocks, a gap between them"
