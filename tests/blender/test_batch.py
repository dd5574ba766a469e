"""Batch rendering an animation from a saved .blend, as a render farm worker would."""

from fixtures.volume_files import write_cube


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


def test_animation_renders_each_frame_of_a_sequence(blender, tmp_path):
    for frame in (1, 2):
        write_cube(tmp_path / f"flow_{frame:04d}.vtu", value=0.3 * frame)
    blend = tmp_path / "scene.blend"
    saved = blender.run(save_animation, sequence_pattern=str(tmp_path / "flow_####.vtu"),
                        blend_path=str(blend), frames=[1, 2])
    assert saved["filepath"] == "//flow_####.vtu", "a saved .blend stores relative paths"
    done = blender.run(render_animation, blend_path=str(blend))
    assert done["error"] is None
    assert done["builds"] == 2, "one mesh per frame file"
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["frame_0001.png", "frame_0002.png"]


def test_failing_animation_raises_and_writes_nothing(blender, tmp_path):
    write_cube(tmp_path / "flow_0001.vtu")
    write_cube(tmp_path / "flow_0002.vtu")
    blend = tmp_path / "scene.blend"
    blender.run(save_animation, sequence_pattern=str(tmp_path / "flow_####.vtu"),
                blend_path=str(blend), frames=[1, 2])
    (tmp_path / "flow_0001.vtu").unlink()
    done = blender.run(render_animation, blend_path=str(blend))
    assert "flow_0001.vtu" in done["error"] and "not found" in done["error"]
    assert not (tmp_path / "out").exists() or not list((tmp_path / "out").iterdir())
