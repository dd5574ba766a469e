"""File > Import > Unstructured Volume: objects, fields, sequences, and clean failures."""

import numpy as np
import pytest

from exr_files import read_channels
from fixtures.data import data_dir
from fixtures.volume_files import (
    grid_hexes,
    grid_points,
    hex_to_tets,
    meshio,
    write_cube,
    write_surface_only,
    write_tets,
    write_wedges_and_pyramids,
)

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
    assert tets["fields"] == {
        "temperature": "POINT",
        "velocity_magnitude": "POINT",
        "velocity_x": "POINT",
        "velocity_y": "POINT",
        "velocity_z": "POINT",
        "pressure": "CELL",
    }
    assert tets["field"] == "temperature" and tets["association"] == "POINT"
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
    files["hash_in_name"] = write_cube(tmp_path / "run#3.vtu")
    found = blender.run(import_files, paths=list(files.values()))
    for key, path in files.items():
        assert found[path]["unchanged"], key
    assert "run#3.vtu: its name has a '#'" in found[files["hash_in_name"]]["error"]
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
    assert found["after"] == ["temperature", "velocity_magnitude", "velocity_x", "velocity_y", "velocity_z", "pressure"]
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
    """(In Blender) The manual's steps on a real result: import, pick the field, apply a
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
    camera.rotation_euler = (centre - location).to_track_quat("-Z", "Y").to_euler()
    obj.cellcast.field = "t"
    bpy.ops.cellcast.transfer_function_preset(preset="INFERNO")
    enable_passes(scene)
    return {
        "exr": write_multilayer_exr(scene, out_path),
        "association": obj.cellcast.field_association,
        "range": [obj.cellcast.range_min, obj.cellcast.range_max],
    }


@pytest.mark.skipif(not FIRE.is_file(), reason=f"{FIRE} is absent")
def test_readme_walkthrough_on_the_fire_simulation(blender, tmp_path):
    """Import fire_ug.vtu, pick the temperature `t`, apply a preset, render with passes."""
    done = blender.run(readme_walkthrough, path=str(FIRE), out_path=str(tmp_path / "fire"))
    assert done["association"] == "POINT" and done["range"][1] > done["range"][0]
    channels = read_channels(done["exr"])
    alpha = channels["ViewLayer.Combined.A"]
    assert (alpha > 0.05).mean() > 0.1, "the fire's volume covers part of the frame"
    assert np.all(channels["ViewLayer.Failed.X"] == 0.0)
    assert channels["ViewLayer.Cells.X"].max() > 5
    assert np.isfinite(channels["ViewLayer.Depth.Z"][alpha > 0]).all()


# --- numbered files: one file unless a sequence is chosen ----------------------------------

SIZE, DENSITY = 16, 0.5  # an orthographic view 4 units wide from above; a constant medium of extinction 0.5


def write_box(path, n, half, fields=("density",)):
    """The box [-half, half]^3 of n^3 hexahedra by meshio, point fields `fields` (all 1)."""
    points = grid_points(n, -half, half)
    meshio.write(
        str(path),
        meshio.Mesh(
            points, [("hexahedron", grid_hexes(n))], point_data={name: np.ones(len(points)) for name in fields}
        ),
    )
    return str(path)


def box_alpha(half):
    """Alpha of the box of half-side `half` seen along z, a constant medium: 1 - exp(-DENSITY
    2 half) where the pixel's centre lies over the box (centres at +-0.125, +-0.375...), 0 off it."""
    centres = (np.arange(SIZE) + 0.5) / SIZE * 4.0 - 2.0
    y, x = np.meshgrid(centres, centres, indexing="ij")
    return np.where((np.abs(x) < half) & (np.abs(y) < half), 1.0 - np.exp(-DENSITY * 2 * half), 0.0)


def render_frames(path, out_path, frames, **options):
    """(In Blender) Import `path` (with the import's `options`) under an orthographic camera
    from above, a constant medium of extinction DENSITY; render each frame to an EXR (or its
    error): what the object stores and each frame's EXR."""
    import bpy
    from scene_helpers import (
        add_camera,
        constant_transfer_function,
        empty_scene,
        import_volume,
        render_error,
        write_multilayer_exr,
    )

    scene = empty_scene(SIZE, SIZE)
    add_camera(scene, location=(0.0, 0.0, 10.0), ortho_scale=4.0)
    obj = import_volume(path, **options)
    constant_transfer_function(obj, 1.0, DENSITY)
    found = {
        "filepath": obj.cellcast.filepath,
        "cells": sum(c.count for c in obj.cellcast.cell_counts),
        "exr": {},
        "errors": {},
    }
    for frame in frames:
        scene.frame_set(frame)
        error = render_error(scene)
        if error:
            found["errors"][frame] = error
        else:
            found["exr"][frame] = write_multilayer_exr(scene, f"{out_path}_{frame}")
    bpy.ops.wm.read_homefile(use_empty=True)
    return found


def test_a_file_whose_name_ends_in_digits_renders_itself(blender, tmp_path):
    """The issue's folder: case_Re1000.vtk (the box of half-side 1, 27 cells) and
    case_Re2000.vtk (half-side 0.5, 8 cells); importing the second keeps its own path and
    every frame renders it, never the other file."""
    write_box(tmp_path / "case_Re1000.vtk", 3, 1.0)
    asked = write_box(tmp_path / "case_Re2000.vtk", 2, 0.5)
    found = blender.run(render_frames, path=asked, out_path=str(tmp_path / "re"), frames=[1, 2])
    assert found["filepath"] == asked and found["cells"] == 8 and not found["errors"], found
    for frame in (1, 2):
        alpha = read_channels(found["exr"][str(frame)])["ViewLayer.Combined.A"]
        assert np.abs(alpha - box_alpha(0.5)).max() < 1e-4, (frame, alpha)


def test_a_sequence_whose_frame_differs_from_the_first_is_reported(blender, tmp_path):
    """flow_0001 is the box of 8 cells with one field, flow_0002 one of 27 cells with two: no
    run, so the import reads flow_0001 alone; chosen as a sequence, frame 1 renders and
    frame 2 is an error naming the frame, its file and what differs."""
    write_box(tmp_path / "flow_0001.vtu", 2, 0.5)
    write_box(tmp_path / "flow_0002.vtu", 3, 0.5, ("density", "pressure"))
    first = str(tmp_path / "flow_0001.vtu")
    alone = blender.run(render_frames, path=first, out_path=str(tmp_path / "alone"), frames=[2])
    assert alone["filepath"] == first and not alone["errors"], alone
    assert np.abs(read_channels(alone["exr"]["2"])["ViewLayer.Combined.A"] - box_alpha(0.5)).max() < 1e-4
    chosen = blender.run(render_frames, path=first, out_path=str(tmp_path / "chosen"), frames=[1, 2], use_sequence=True)
    assert chosen["filepath"] == str(tmp_path / "flow_####.vtu"), chosen
    assert np.abs(read_channels(chosen["exr"]["1"])["ViewLayer.Combined.A"] - box_alpha(0.5)).max() < 1e-4
    assert list(chosen["errors"]) == ["2"], chosen
    message = chosen["errors"]["2"]
    assert (
        f"frame 2's file {tmp_path / 'flow_0002.vtu'} differs from the sequence's first file flow_0001.vtu: "
        f"27 cells, not 8; point fields density, pressure, not density"
    ) in message, message


# --- a mesh without fields ------------------------------------------------------------------


def render_uniform(path, out_path):
    """(In Blender) A .vtu without fields imported at the default transfer function (viridis,
    opacity rising to 1 at the top), absolute density DENSITY, legend on: its EXR, the ramp's
    top colour and what the field list holds."""
    from scene_helpers import add_camera, empty_scene, import_volume, write_multilayer_exr

    scene = empty_scene(SIZE, SIZE)
    add_camera(scene, location=(0.0, 0.0, 10.0), ortho_scale=4.0)
    obj = import_volume(path, legend=True)
    settings = obj.cellcast
    settings.density_mode, settings.density = "ABSOLUTE", DENSITY
    return {
        "exr": write_multilayer_exr(scene, out_path),
        "top": list(settings.color_ramp.evaluate(1.0)),
        "fields": len(settings.fields),
        "field": settings.field,
    }


def test_a_mesh_without_fields_renders_as_a_uniform_medium(blender, tmp_path):
    """The box [-1, 1]^3 in 48 tetrahedra, no field: along z every ray inside crosses a
    chord of 2, so alpha = 1 - exp(-DENSITY * top opacity 1 * 2) = 0.632, and the colour is
    the ramp's top one (premultiplied: colour * alpha); off the box nothing, and no legend."""
    path = tmp_path / "bare.vtu"
    points = grid_points(2)
    meshio.write(str(path), meshio.Mesh(points, [("tetra", hex_to_tets(grid_hexes(2)))]))
    found = blender.run(render_uniform, path=str(path), out_path=str(tmp_path / "bare"))
    assert found["fields"] == 0 and found["field"] == ""
    channels = read_channels(found["exr"])
    alpha = channels["ViewLayer.Combined.A"]
    assert found["top"][3] == pytest.approx(1.0)
    assert np.abs(alpha - box_alpha(1.0)).max() < 1e-4, alpha
    for channel, top in zip("RGB", found["top"][:3]):
        colour = channels[f"ViewLayer.Combined.{channel}"]
        assert np.abs(colour - top * box_alpha(1.0)).max() < 1e-4, (channel, colour)
