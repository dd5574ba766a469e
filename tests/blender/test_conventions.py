"""Blender's conventions: Blender's own settings drive Cellcast (threads), its settings sit
where Blender keeps them (Film), and only panels that do something show for Cellcast."""

from fixtures.volume_files import write_cube


def threads_from_blender(cube_path):
    """(In Blender) The core's thread count the snapshot hands cellcast_core.render, per
    Render > Performance. (`blender -t N` cannot be given to the bpy module; Blender's
    threads_mode getter reports 'FIXED' and threads N under it, so it reads the same.)"""
    from scene_helpers import empty_scene, import_volume, scene_snapshot

    scene = empty_scene(8, 8)
    import_volume(cube_path)
    found = {"has_own_setting": "threads" in scene.cellcast.bl_rna.properties}
    scene.render.threads_mode = 'AUTO'
    found["auto"] = scene_snapshot().options["threads"]
    scene.render.threads_mode, scene.render.threads = 'FIXED', 3
    found["fixed"] = scene_snapshot().options["threads"]
    return found


def test_blender_thread_setting_drives_the_core(blender, tmp_path):
    found = blender.run(threads_from_blender, cube_path=write_cube(tmp_path / "cube.vtu"))
    assert not found["has_own_setting"], "Cellcast has no Threads setting of its own"
    assert found["auto"] == 0, "automatic: every core"
    assert found["fixed"] == 3
