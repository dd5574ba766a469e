"""Where a volume's settings are (its Object Data tab, as Blender's Volume objects keep theirs),
which of Blender's mesh panels show beside them, the Threads setting reaching the core, and the
import dialog's sections."""

import types

import pytest
from test_install import CheckingLayout
from test_render_farm import _write_plot3d_pair

from fixtures.volume_files import write_cube

VOLUME_PANELS = (
    "CELLCAST_PT_volume",
    "CELLCAST_PT_field",
    "CELLCAST_PT_density",
    "CELLCAST_PT_transfer_function",
    "CELLCAST_PT_legend",
    "CELLCAST_PT_volume_data",
)
HIDDEN_MESH_PANELS = (
    "DATA_PT_vertex_groups",
    "DATA_PT_shape_keys",
    "DATA_PT_uv_texture",
    "DATA_PT_vertex_colors",
    "DATA_PT_mesh_attributes",
    "DATA_PT_customdata",
    "DATA_PT_texture_space",
)

OWN_POLLS = (
    "DATA_PT_vertex_groups",
    "DATA_PT_shape_keys",
)  # in bl_ui's properties_data_mesh; the others inherit theirs


def data_tab_panels(cube_path):
    """(In Blender's startup scene) For the cube and an imported volume, under Cellcast, Cycles
    and EEVEE: which of Blender's mesh panels and Cellcast's volume panels poll; the volume
    panels' contexts and what they draw; and the mesh panels' polls once the add-on is off."""
    import addon_utils
    import bpy
    from bl_ui import properties_data_mesh
    from scene_helpers import ADDON, ENGINE, import_volume

    bpy.ops.wm.read_homefile()
    scene = bpy.context.scene
    cube = bpy.data.objects["Cube"]
    volume = import_volume(cube_path)
    mesh_panels = [name for name in HIDDEN_MESH_PANELS if hasattr(properties_data_mesh, name)]
    found = {"contexts": {name: getattr(bpy.types, name).bl_context for name in VOLUME_PANELS}, "polls": {}}

    def polls(obj, names):
        with bpy.context.temp_override(object=obj, active_object=obj, mesh=obj.data):
            return {name: bool(getattr(bpy.types, name).poll(bpy.context)) for name in names}

    for engine in (ENGINE, "CYCLES", "BLENDER_EEVEE_NEXT" if bpy.app.version < (5, 0) else "BLENDER_EEVEE"):
        scene.render.engine = engine
        found["polls"][engine] = {
            "cube": polls(cube, mesh_panels),
            "volume": polls(volume, mesh_panels),
            "volume_panels": polls(volume, VOLUME_PANELS),
            "context_mesh": polls(volume, ["DATA_PT_context_mesh"]),
        }
    scene.render.engine = ENGINE
    context = types.SimpleNamespace(
        object=volume, scene=scene, region=None, preferences=bpy.context.preferences, engine=ENGINE
    )
    found["drawn"] = {}
    for name in VOLUME_PANELS + ("CELLCAST_PT_clip", "CELLCAST_PT_threads"):
        drawn = []
        getattr(bpy.types, name).draw(types.SimpleNamespace(layout=CheckingLayout(bpy, drawn)), context)
        found["drawn"][name] = drawn
    addon_utils.disable(ADDON)
    scene.render.engine = "CYCLES"
    found["volume_after_disable"] = polls(volume, mesh_panels)
    found["after_disable"] = {name: "poll" in getattr(properties_data_mesh, name).__dict__ for name in mesh_panels}
    return found


@pytest.mark.smoke
def test_a_volume_s_settings_are_in_its_object_data_tab_without_mesh_panels(blender, tmp_path):
    found = blender.run(data_tab_panels, cube_path=write_cube(tmp_path / "cube.vtu"))
    assert set(found["contexts"].values()) == {"data"}, found["contexts"]
    for engine, shown in found["polls"].items():
        assert all(shown["volume_panels"].values()), (engine, shown["volume_panels"])
        assert not any(shown["volume"].values()), (engine, shown["volume"])
        assert shown["context_mesh"] == {"DATA_PT_context_mesh": True}, "its mesh's name, as for any object"
        # A surface keeps them all (the Texture Space panel is Cycles' and EEVEE's, not Cellcast's).
        kept = {name for name, polled in shown["cube"].items() if polled}
        assert kept == set(shown["cube"]) - ({"DATA_PT_texture_space"} if engine == "CELLCAST" else set()), engine
    drawn = found["drawn"]
    assert {"source", "filepath", "split_tets"} <= set(drawn["CELLCAST_PT_volume"])
    assert {"field", "scale", "use_auto_range", "range_min", "range_max"} <= set(drawn["CELLCAST_PT_field"])
    assert "Cell" in drawn["CELLCAST_PT_field"], "the field's association (the cube's is one per cell), spelled out"
    assert drawn["CELLCAST_PT_density"] == ["density_mode", "density"]
    assert "color_ramp" in drawn["CELLCAST_PT_transfer_function"]
    assert drawn["CELLCAST_PT_clip"] == ["clip_object", "clip_shade_cut_face"]
    assert drawn["CELLCAST_PT_threads"] == ["threads_mode", "threads"], "Blender's own setting, as Cycles shows it"
    # Disabled: Blender's panels have their own polls back (vertex groups its own, UV maps its base's).
    assert found["after_disable"] == {name: name in OWN_POLLS for name in found["after_disable"]}
    assert all(found["volume_after_disable"].values()), "Blender's polls, which know no volume"


def threads_in_the_core(cube_path):
    """(In Blender) The thread count the core reports for a render of the scene's snapshot, with
    Render > Performance > Threads on Fixed 2, then Auto."""
    import os

    from scene_helpers import add_camera, addon_module, empty_scene, import_volume, scene_snapshot

    scene = empty_scene(16, 16)
    add_camera(scene, (0.0, 0.0, 3.0))
    import_volume(cube_path)
    render_snapshot = addon_module("engine.pipeline").render_snapshot
    views = addon_module("export.views")
    found = {"cpus": os.cpu_count()}
    for mode, count in (("FIXED", 2), ("AUTO", 1)):
        scene.render.threads_mode, scene.render.threads = mode, count
        view = views.scene_camera_view(scene.camera, scene.render, 16, 16)
        found[mode] = render_snapshot(scene_snapshot(), view).result.stats["threads"]
    return found


def test_the_threads_setting_reaches_the_core(blender, tmp_path):
    found = blender.run(threads_in_the_core, cube_path=write_cube(tmp_path / "cube.vtu"))
    assert found["FIXED"] == 2
    assert found["AUTO"] >= 1  # every core the core's pool finds (this machine: found["cpus"])


def import_dialog(paths):
    """(In Blender) The import dialog's sections per file, what it says of a PLOT3D grid's Q
    file (and of a Q file's grid), and the File > Import entry's label."""
    from scene_helpers import addon_module

    module = addon_module("ops.import_volume")
    return {
        "sections": {name: list(module.dialog_sections(path)) for name, path in paths.items()},
        "found_q": module.found_q_file(paths["plot3d"]),
        "found_grid": module.found_q_file(paths["q"]),
        "label": module.MENU_LABEL,
        "filter": module.FILE_PATTERNS.split(";"),
    }


def test_import_dialog_shows_each_format_s_options_for_its_files(blender, tmp_path):
    grid, solution = _write_plot3d_pair(tmp_path / "plot3d")
    paths = {
        "vtu": write_cube(tmp_path / "cube.vtu"),
        "cgns": str(tmp_path / "case.cgns"),
        "vtm": str(tmp_path / "blocks.vtm"),
        "plot3d": str(grid),
        "q": str(solution),
    }
    found = blender.run(import_dialog, paths=paths)
    sections = found["sections"]
    assert sections["vtu"] == ["Volume", "Scene"]
    assert sections["cgns"] == ["Volume", "CGNS", "Scene"]
    assert sections["vtm"] == ["Volume", "Blocks", "Scene"]
    assert sections["plot3d"] == sections["q"] == ["Volume", "PLOT3D", "Scene"]
    assert found["found_q"] == "Found beside the grid: wingq.bin"
    assert found["found_grid"] == "A Q file: its grid found beside it, wingxyz.bin"
    # Named as Blender names its own importers ("Wavefront (.obj)"), with formats the filter offers.
    assert found["label"] == "Unstructured Volume (.vtu, .vtk, .cgns, …)"
    assert {"*.vtu", "*.vtk", "*.cgns"} <= set(found["filter"])
