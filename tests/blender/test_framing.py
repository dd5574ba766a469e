"""Importing frames the volume: the scene's camera is aimed at it when it does not see it
whole, a camera is added when there is none, and the option leaves the camera alone."""

import pytest

from fixtures.data import data_file
from fixtures.volume_files import write_cube


def import_and_look(volume_path, startup, frame_camera):
    """(In Blender) Import into Blender's startup scene (its camera) or an empty one; whether
    the camera then sees every corner of the volume's bounding box."""
    import bpy
    from bpy_extras.object_utils import world_to_camera_view
    from mathutils import Vector

    bpy.ops.wm.read_homefile(use_empty=not startup)
    scene = bpy.context.scene
    before = scene.camera.matrix_world.copy() if scene.camera else None
    bpy.ops.cellcast.import_volume(filepath=volume_path, frame_camera=frame_camera)
    obj = bpy.context.object
    camera = scene.camera
    if camera is None:
        return {"camera": False}
    bpy.context.view_layer.update()
    corners = [world_to_camera_view(scene, camera, obj.matrix_world @ Vector(c))
               for c in obj.bound_box]
    inside = [0 <= x <= 1 and 0 <= y <= 1 and camera.data.clip_start <= z <= camera.data.clip_end
              for x, y, z in corners]
    return {"camera": True, "sees_whole": all(inside), "moved": before is not None and camera.matrix_world != before,
            "spread": max(max(x for x, _, _ in corners) - min(x for x, _, _ in corners),
                          max(y for _, y, _ in corners) - min(y for _, y, _ in corners))}


@pytest.fixture
def fire():
    return str(data_file("real/fire_ug.vtu"))


def test_import_aims_the_startup_camera_at_a_volume_it_does_not_see(blender, fire):
    unframed = blender.run(import_and_look, volume_path=fire, startup=True, frame_camera=False)
    assert unframed["sees_whole"] is False, "the startup camera does not see the room fire whole"
    done = blender.run(import_and_look, volume_path=fire, startup=True, frame_camera=True)
    assert done["sees_whole"] and done["moved"]
    assert done["spread"] > 0.4, "the volume fills a good part of the picture"


def test_import_adds_a_camera_framing_the_volume(blender, fire):
    assert blender.run(import_and_look, volume_path=fire, startup=False, frame_camera=False) == {"camera": False}
    done = blender.run(import_and_look, volume_path=fire, startup=False, frame_camera=True)
    assert done["camera"] and done["sees_whole"] and done["spread"] > 0.4


def test_a_camera_that_sees_the_volume_stays(blender, tmp_path):
    # The startup camera sees the unit cube [-1, 1]^3 at the origin whole.
    done = blender.run(import_and_look, volume_path=write_cube(tmp_path / "cube.vtu"), startup=True,
                       frame_camera=True)
    assert done["sees_whole"] and not done["moved"]
