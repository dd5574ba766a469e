"""File > Import > Unstructured Volume: objects, fields, sequences, and clean failures."""

import numpy as np
import pytest

from exr_files import read_channels
from fixtures.data import data_dir
from fixtures.volume_files import write_cube, write_surface_only, write_tets, write_wedges_and_pyramids

SHARED_DATA = data_dir()


def import_files(paths):
    """(In Blender) Import each file into an empty scene; failures leave the scene unchanged."""
    import bpy
    from scene_helpers import empty_scene

    found = {}
    for path in paths:
        empty_scene(8, 8)
        before = (len(bpy.data.objects), len(bpy.data.meshes), len(bpy.data.node_groups))
        try:
            bpy.ops.cellcast.import_volume(filepath=path)
        except RuntimeError as error:
            after = (len(bpy.data.objects), len(bpy.data.meshes), len(bpy.data.node_groups))
            found[path] = {"error": str(error), "unchanged": before == after}
            continue
        obj = bpy.context.object
        settings = obj.cellcast
        found[path] = {
            "name": obj.name,
            "faces": len(obj.data.polygons),
            "vertices": len(obj.data.vertices),
            "fields": {f.name: f.association for f in settings.fields},
            "field": settings.field,
            "association": settings.field_association,
            "filepath": settings.filepath,
            "frame_offset": settings.frame_offset,
            "range": [settings.range_min, settings.range_max],
        }
    return found


def test_imports_each_format_with_its_fields(blender, tmp_path):
    tets_vtu = write_tets(tmp_path / "tets.vtu")
    files = {
        "tets_vtu": tets_vtu,
        "hex_vtk": write_cube(tmp_path / "cube.vtk"),
        "hex_inp": write_cube(tmp_path / "cube.inp"),
        "mixed_msh": write_wedges_and_pyramids(tmp_path / "mixed.msh"),
    }
    found = blender.run(import_files, paths=list(files.values()))
    tets = found[files["tets_vtu"]]
    # A 2x2x2 grid: the boundary is 6 sides x 4 quads x 2 triangles; vertices all but the centre.
    assert tets["faces"] == 48 and tets["vertices"] == 26
    assert tets["fields"] == {"temperature": "POINT", "velocity_magnitude": "POINT", "pressure": "CELL"}
    assert tets["field"] == "temperature" and tets["association"] == 'POINT'
    assert tets["range"] == pytest.approx([-10.0, 10.0])
    assert tets["filepath"] == files["tets_vtu"], "an unsaved .blend keeps absolute paths"
    for key in ("hex_vtk", "hex_inp"):
        cube = found[files[key]]
        assert cube["faces"] == 6 * 9 and cube["vertices"] == 64 - 8, key
    # meshio's Abaqus writer stores no fields; the legacy VTK file keeps both kinds.
    assert found[files["hex_vtk"]]["fields"] == {"density": "POINT", "radius": "CELL"}
    mixed = found[files["mixed_msh"]]
    # Wedge (2 triangles + 2 outer quads) and pyramid (4 triangles) around their shared quad.
    assert mixed["faces"] == 8 and mixed["vertices"] == 7


def test_import_failures_leave_the_scene_unchanged(blender, tmp_path):
    corrupt = tmp_path / "corrupt.vtu"
    corrupt.write_text("<VTKFile> this is not a mesh")
    files = {
        "missing": str(tmp_path / "missing.vtu"),
        "corrupt": str(corrupt),
        "surface_only": write_surface_only(tmp_path / "triangles.vtu"),
    }
    found = blender.run(import_files, paths=list(files.values()))
    for key, path in files.items():
        assert found[path]["unchanged"], key
    assert "no such file" in found[files["missing"]]["error"]
    assert "corrupt.vtu" in found[files["corrupt"]]["error"]
    assert "no volume cells" in found[files["surface_only"]]["error"]


def reload_fields(first_path, second_path):
    """(In Blender) Pointing a volume object at another file and reloading lists that file's fields."""
    import bpy
    from scene_helpers import empty_scene, import_volume

    empty_scene(8, 8)
    obj = import_volume(first_path)
    before = [f.name for f in obj.cellcast.fields]
    obj.cellcast.filepath = second_path
    bpy.ops.cellcast.reload_fields()
    return {"before": before, "after": [f.name for f in obj.cellcast.fields], "field": obj.cellcast.field}


def test_reload_lists_the_new_files_fields(blender, tmp_path):
    tets = write_tets(tmp_path / "tets.vtu")
    found = blender.run(reload_fields, first_path=write_cube(tmp_path / "cube.vtu"), second_path=tets)
    assert found["before"] == ["density", "radius"]
    assert found["after"] == ["temperature", "velocity_magnitude", "pressure"]
    assert found["field"] == "temperature", "the old field is gone: the first new one is chosen"


def test_numbered_file_becomes_a_frame_sequence(blender, tmp_path):
    for number in (5, 6, 7):
        write_cube(tmp_path / f"flow_{number:04d}.vtu")
    found = blender.run(import_files, paths=[str(tmp_path / "flow_0006.vtu")])
    imported = found[str(tmp_path / "flow_0006.vtu")]
    assert imported["filepath"] == str(tmp_path / "flow_####.vtu")
    # The first file (5) at the scene's first frame (1).
    assert imported["frame_offset"] == 4


def _shared_datasets():
    paper = [SHARED_DATA / "paper" / name for name in ("spx.vtk", "bluntfinxyz.bin")]
    real = sorted((SHARED_DATA / "real").glob("*.vtu")) if (SHARED_DATA / "real").is_dir() else []
    return [str(p) for p in paper + real if p.is_file()]


@pytest.mark.skipif(not _shared_datasets(), reason="no datasets in ../shared/data")
def test_imports_the_shared_datasets(blender):
    paths = _shared_datasets()
    found = blender.run(import_files, paths=paths)
    for path in paths:
        assert "error" not in found[path], found[path]
        assert found[path]["faces"] > 0 and found[path]["fields"], path


FIRE = SHARED_DATA / "real" / "fire_ug.vtu"


def readme_walkthrough(path, out_path):
    """(In Blender) The README's steps on a real result: import, pick the field, apply a
    preset, turn on the passes, render (F12's operator) to a multilayer EXR."""
    import bpy
    from mathutils import Vector
    from scene_helpers import add_camera, empty_scene, enable_passes, import_volume, write_multilayer_exr

    scene = empty_scene(96, 72)
    obj = import_volume(path)
    # Frame the volume: look at its bounding box's centre from a corner direction.
    corners = [Vector(c) for c in obj.bound_box]
    centre = sum(corners, Vector()) / 8
    size = max((c - centre).length for c in corners)
    location = centre + Vector((1.0, -1.2, 0.8)).normalized() * 3.0 * size
    camera = add_camera(scene, location=location, lens=35.0)
    camera.rotation_euler = (centre - location).to_track_quat('-Z', 'Y').to_euler()
    obj.cellcast.field = "t"
    bpy.ops.cellcast.transfer_function_preset(preset='INFERNO')
    enable_passes(scene)
    return {"exr": write_multilayer_exr(scene, out_path), "association": obj.cellcast.field_association,
            "range": [obj.cellcast.range_min, obj.cellcast.range_max]}


@pytest.mark.skipif(not FIRE.is_file(), reason=f"{FIRE} is absent")
def test_readme_walkthrough_on_the_fire_simulation(blender, tmp_path):
    """Import fire_ug.vtu, pick the temperature `t`, apply a preset, render with passes."""
    done = blender.run(readme_walkthrough, path=str(FIRE), out_path=str(tmp_path / "fire"))
    assert done["association"] == 'POINT' and done["range"][1] > done["range"][0]
    channels = read_channels(done["exr"])
    alpha = channels["ViewLayer.Combined.A"]
    assert (alpha > 0.05).mean() > 0.1, "the fire's volume covers part of the frame"
    assert np.all(channels["ViewLayer.Failed.X"] == 0.0)
    assert channels["ViewLayer.Cells.X"].max() > 5
    assert np.isfinite(channels["ViewLayer.Depth.Z"][alpha > 0]).all()
