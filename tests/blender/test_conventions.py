"""Blender's conventions: Blender's own settings drive Cellcast (threads), its settings sit
where Blender keeps them (Film), and only panels that do something show for Cellcast."""

import pytest

from fixtures.volume_files import write_cube


def threads_from_blender(cube_path):
    """(In Blender) The core's thread count the snapshot hands cellcast_core.render, per
    Render > Performance. (`blender -t N` cannot be given to the bpy module; Blender's
    threads_mode getter reports 'FIXED' and threads N under it, so it reads the same.)"""
    from scene_helpers import empty_scene, import_volume, scene_snapshot

    scene = empty_scene(8, 8)
    import_volume(cube_path)
    found = {"has_own_setting": "threads" in scene.cellcast.bl_rna.properties}
    scene.render.threads_mode = "AUTO"
    found["auto"] = scene_snapshot().options["threads"]
    scene.render.threads_mode, scene.render.threads = "FIXED", 3
    found["fixed"] = scene_snapshot().options["threads"]
    return found


def test_blender_thread_setting_drives_the_core(blender, tmp_path):
    found = blender.run(threads_from_blender, cube_path=write_cube(tmp_path / "cube.vtu"))
    assert not found["has_own_setting"], "Cellcast has no Threads setting of its own"
    assert found["auto"] == 0, "automatic: every core"
    assert found["fixed"] == 3


def surface_panels(cube_path):
    """(In Blender's startup scene, Cellcast the engine) Which panels of the surfaces' settings
    poll: material slots and surface for the cube and for a volume object, the light's, the
    World's surface; and the engine names the add-on shows."""
    import bpy
    from scene_helpers import ENGINE, addon_module, import_volume

    bpy.ops.wm.read_homefile()
    scene = bpy.context.scene
    cube, light = bpy.data.objects["Cube"], bpy.data.objects["Light"]
    found = {"startup_engine_name": addon_module("ops.surface_composite").engine_name(scene)}
    scene.render.engine = ENGINE
    volume = import_volume(cube_path)
    panels = {
        "slots": "CELLCAST_PT_material_slots",
        "surface": "CELLCAST_PT_material_surface",
        "light": "DATA_PT_EEVEE_light",
        "light_context": "DATA_PT_context_light",
        "spot": "DATA_PT_spot",
        "world": "EEVEE_WORLD_PT_surface",
        "world_context": "WORLD_PT_context_world",
        "light_shadow": "DATA_PT_EEVEE_light_shadow",
    }

    def polls(obj):
        light_data = obj.data if obj.type == "LIGHT" else None
        with bpy.context.temp_override(object=obj, material=obj.active_material, light=light_data, world=scene.world):
            return {
                key: bool(getattr(bpy.types, name).poll(bpy.context))
                for key, name in panels.items()
                if hasattr(bpy.types, name)
            }

    found["cube"] = polls(cube)
    found["volume"] = polls(volume)
    light.data.type = "SPOT"
    found["light"] = polls(light)
    found["surfaces_panel_before"] = bpy.types.CELLCAST_PT_surfaces.poll(bpy.context)
    bpy.ops.cellcast.composite_surfaces(engine="EEVEE")
    found["surfaces_panel_after"] = bpy.types.CELLCAST_PT_surfaces.poll(bpy.context)
    found["eevee_name"] = addon_module("ops.surface_composite").engine_name(scene.cellcast.surface_scene)
    return found


@pytest.mark.smoke
def test_surface_settings_show_under_cellcast_but_not_on_volumes(blender, tmp_path):
    assert_surface_panels(blender.run(surface_panels, cube_path=write_cube(tmp_path / "cube.vtu")))


def assert_surface_panels(found):
    assert found["cube"]["slots"] and found["cube"]["surface"], "the cube's material slots and surface"
    assert found["cube"]["world"] and found["cube"]["world_context"], "the World's surface"
    assert not found["volume"]["slots"] and not found["volume"]["surface"], "a material does nothing on a volume"
    assert found["volume"]["world"], "the World's panels do not depend on the active object"
    light = found["light"]
    assert light["light"] and light["light_context"] and light["spot"], light
    assert not light["light_shadow"], "EEVEE's own shadow settings stay EEVEE's"
    # Blender's names for its engines, not their ids ("Blender_Eevee"), in 4.x and 5.x alike.
    assert found["startup_engine_name"] == "EEVEE" and found["eevee_name"] == "EEVEE"
    # The Surfaces scene's samples sit under the Cellcast panel once there is one.
    assert not found["surfaces_panel_before"] and found["surfaces_panel_after"]


def recreate_transfer_function(cube_path):
    """(In Blender) Delete a volume's transfer-function group; whether the button that makes a
    new one polls before and after, and what the new ramp maps."""
    import bpy
    from scene_helpers import empty_scene, import_volume

    empty_scene(8, 8)
    volume = import_volume(cube_path)
    found = {"polls_with_ramp": bpy.ops.cellcast.transfer_function_new.poll()}
    bpy.data.node_groups.remove(volume.cellcast.transfer_function)
    found["lost"] = volume.cellcast.color_ramp is None
    found["polls_without"] = bpy.ops.cellcast.transfer_function_new.poll()
    bpy.ops.cellcast.transfer_function_new()
    found["ends"] = volume.cellcast.transfer_function_table(2).tolist()  # the ramp's colours, the curve's opacity
    found["fake_user"] = volume.cellcast.transfer_function.use_fake_user
    return found


def test_a_deleted_transfer_function_can_be_recreated(blender, tmp_path):
    found = blender.run(recreate_transfer_function, cube_path=write_cube(tmp_path / "cube.vtu"))
    assert not found["polls_with_ramp"] and found["lost"] and found["polls_without"]
    low, high = found["ends"]
    # viridis (#440154 at 0, #fde725 at 1, as linear RGB within 1/255), opacity 0 to 1 (the default curve's ends).
    assert low[3] == 0.0 and abs(high[3] - 1.0) < 1e-6  # Blender's curve, read through its table
    assert abs(high[0] - 0.9823) < 0.01 and abs(high[1] - 0.7991) < 0.01 and low[2] > low[1]
    assert found["fake_user"]


def import_into_startup(path, blend_path):
    """(In Blender's startup scene, saved, so that the volume's path is stored '//'-relative)
    Import `path` with the dialog's defaults; the paths stored."""
    import bpy

    bpy.ops.wm.read_homefile()
    bpy.ops.wm.save_as_mainfile(filepath=blend_path)
    bpy.ops.cellcast.import_volume(filepath=path)
    return {"filepath": bpy.context.object.cellcast.filepath}


def _printed_warnings(blender, tmp_path):
    done = blender.session(
        import_into_startup, path=write_cube(tmp_path / "cube.vtu"), blend_path=str(tmp_path / "scene.blend")
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert '"filepath": "//cube.vtu"' in done.stdout, done.stdout[-2000:]
    return [line for line in (done.stdout + done.stderr).splitlines() if "warning" in line.lower()]


@pytest.mark.smoke
def test_import_prints_no_warning(blender, tmp_path):
    """No RuntimeWarning (a '//' path on a FILE_PATH property) nor any other, on every line."""
    assert _printed_warnings(blender, tmp_path) == []
