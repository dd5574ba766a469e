"""Batch rendering an animation from a saved .blend, as a render farm worker would."""

import numpy as np
import pytest

from exr_files import read_channels
from fixtures.volume_files import write_cube, write_gradient_cube


def save_animation(sequence_pattern, blend_path, frames):
    """(In Blender) scene_helpers.save_animation's .blend; the path the volume stores."""
    from scene_helpers import save_animation

    obj = save_animation(sequence_pattern, blend_path, frames)
    return {"filepath": obj.cellcast.filepath, "frame_offset": obj.cellcast.frame_offset}


def render_animation(blend_path):
    """(In Blender) What `blender -b scene.blend -a` does, with the extension enabled
    explicitly as on --factory-startup workers."""
    import bpy
    from scene_helpers import mesh_builds

    bpy.ops.wm.open_mainfile(filepath=blend_path)
    try:
        bpy.ops.render.render(animation=True)
    except RuntimeError as error:
        return {"error": str(error), "builds": mesh_builds()}
    return {"error": None, "builds": mesh_builds()}


@pytest.mark.smoke
def test_animation_renders_each_frame_of_a_sequence(blender, tmp_path):
    for frame in (1, 2):
        write_cube(tmp_path / f"flow_{frame:04d}.vtu", value=0.3 * frame)
    blend = tmp_path / "scene.blend"
    saved = blender.run(
        save_animation, sequence_pattern=str(tmp_path / "flow_####.vtu"), blend_path=str(blend), frames=[1, 2]
    )
    assert saved["filepath"] == "//flow_####.vtu", "a saved .blend stores relative paths"
    done = blender.run(render_animation, blend_path=str(blend))
    assert done["error"] is None
    assert done["builds"] == 2, "one mesh per frame file"
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["frame_0001.png", "frame_0002.png"]


def test_failing_animation_raises_and_writes_nothing(blender, tmp_path):
    write_cube(tmp_path / "flow_0001.vtu")
    write_cube(tmp_path / "flow_0002.vtu")
    blend = tmp_path / "scene.blend"
    blender.run(save_animation, sequence_pattern=str(tmp_path / "flow_####.vtu"), blend_path=str(blend), frames=[1, 2])
    (tmp_path / "flow_0001.vtu").unlink()
    done = blender.run(render_animation, blend_path=str(blend))
    assert "flow_0001.vtu" in done["error"] and "not found" in done["error"]
    assert not (tmp_path / "out").exists() or not list((tmp_path / "out").iterdir())


def render_sequence_frames(sequence_pattern, out_path, range_scope):
    """(In Blender) Each frame of a sequence whose field grows from frame to frame, with the
    automatic range over `range_scope`; the alpha of every frame."""
    import bpy
    from scene_helpers import add_camera, empty_scene, import_volume, write_multilayer_exr

    scene = empty_scene(16, 16)
    add_camera(scene, location=(0.0, 0.0, 10.0), ortho_scale=4.0)
    obj = import_volume(sequence_pattern.replace("####", "0001"))
    obj.cellcast.range_scope = range_scope
    frames = []
    for frame in (1, 2, 3):
        scene.frame_set(frame)
        frames.append(write_multilayer_exr(scene, f"{out_path}_{range_scope}_{frame}"))
    return {"frames": frames, "view_layer": bpy.context.view_layer.name}


@pytest.mark.parametrize("range_scope", ["SEQUENCE", "FRAME"])
def test_the_automatic_range_spans_the_whole_sequence_by_default(blender, tmp_path, range_scope):
    # The field of frame k is k times the first's (a gradient along x): over the whole
    # sequence the frames differ; per frame each maps to the whole ramp and they look alike.
    for scale, frame in zip((0.5, 1.0, 2.0), (1, 2, 3)):
        write_gradient_cube(tmp_path / f"flow_{frame:04d}.vtu", scale)
    done = blender.run(
        render_sequence_frames,
        sequence_pattern=str(tmp_path / "flow_####.vtu"),
        out_path=str(tmp_path / "frame"),
        range_scope=range_scope,
    )
    alpha = dict(zip((1, 2, 3), (read_channels(path)[f"{done['view_layer']}.Combined.A"] for path in done["frames"])))
    assert alpha[2].max() > 0.05
    if range_scope == "SEQUENCE":
        assert alpha[1].max() < alpha[2].max() - 0.02 < alpha[3].max() - 0.04
    else:
        assert np.allclose(alpha[1], alpha[3], atol=1e-4)


def save_keyed_density(cube_path, blend_path):
    """(In Blender) A .blend whose volume's density is keyed 0.2 at frame 1 and 2.0 at frame 2,
    rendering both frames to //out/frame_####.exr."""
    import bpy
    from scene_helpers import add_camera, constant_transfer_function, empty_scene, import_volume

    scene = empty_scene(16, 16)
    add_camera(scene, location=(0.0, 0.0, 10.0), ortho_scale=4.0)
    obj = import_volume(cube_path)
    constant_transfer_function(obj, 1.0, 0.2)
    obj.cellcast.keyframe_insert("density", frame=1)
    obj.cellcast.density = 2.0
    obj.cellcast.keyframe_insert("density", frame=2)
    scene.frame_set(1)
    scene.frame_start, scene.frame_end = 1, 2
    if bpy.app.version >= (5, 0, 0):
        scene.render.image_settings.media_type = "IMAGE"
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.filepath = "//out/frame_####"
    bpy.ops.wm.save_as_mainfile(filepath=blend_path)
    return {}


def test_keyed_density_renders_in_each_frame_of_an_animation(blender, tmp_path):
    # The cube's chord is 2: alpha = 1 - exp(-density * 2) in each frame.
    cube = write_cube(tmp_path / "cube.vtu")
    blend = tmp_path / "keyed.blend"
    blender.run(save_keyed_density, cube_path=cube, blend_path=str(blend))
    assert blender.run(render_animation, blend_path=str(blend))["error"] is None
    for frame, density in ((1, 0.2), (2, 2.0)):
        alpha = read_channels(str(tmp_path / "out" / f"frame_{frame:04d}.exr"))
        alpha = next(v for k, v in alpha.items() if k.endswith("A"))
        assert np.isclose(alpha[8, 8], 1 - np.exp(-2.0 * density), atol=1e-3), (frame, alpha[8, 8])
