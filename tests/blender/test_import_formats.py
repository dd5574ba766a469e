"""Every format of the import dialog, end to end in Blender: a file written by the format's own
writer (meshio for meshio's formats, VTK for its own formats and .vtm, a .pvd as ParaView writes
it, CGNS with h5py by the SIDS-to-HDF5 mapping, Exodus II with netCDF4, PLOT3D and Silva's
.off by their specifications), imported through bpy.ops.cellcast.import_volume, its points,
cells and field range checked, and rendered once against the closed form; a .pvd's and an
Exodus file's time steps as frames; a .vtm's blocks as objects; a missing piece named in
Blender; a collection's pieces packed for a render farm.

One Blender session per Blender line runs every format (a session costs seconds)."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from exr_files import read_channels
from fixtures.exodus_files import write_exodus
from fixtures.paraview_files import write_multiblock, write_time_series, write_vtk_cube
from fixtures.volume_files import grid_hexes, grid_points, hex_to_tets, meshio, write_gradient_cube
from volume_data.readers.formats import FORMATS

# Not importorskip: Blender imports this module too (for its scenarios), without VTK.
pytestmark = pytest.mark.skipif(importlib.util.find_spec("vtkmodules") is None, reason="VTK writes the files")

SIZE = 8  # pixels across an orthographic view 4 units wide: pixel centres at +-0.25, +-0.75...
OPACITY, DENSITY = 1.0, 0.5  # a constant medium: alpha = 1 - exp(-opacity * density * thickness)
# Formats whose writer keeps the point field "density" = x + 1; of the others, those whose
# files come with no field at all (meshio's writers drop point data), the rest with only
# their own tags (medit:ref, su2:tag...), which render as well through a constant medium.
KEEPS_FIELD = {
    ".vtu",
    ".vtk",
    ".vts",
    ".vtr",
    ".vti",
    ".pvtu",
    ".pvts",
    ".pvtr",
    ".pvti",
    ".dat",
    ".tec",
    ".xyz",
    ".x",
    ".g",
    ".grd",
    ".bin",
    ".q",
    ".off",
    ".cgns",
    ".e",
    ".exo",
    ".ex2",
    ".gen",
    ".med",
    ".xdmf",
    ".xmf",
    ".h5m",
}
NO_FIELD = {".msh", ".inp", ".bdf", ".fem", ".nas"}


def _cube(path, tets=False):
    """The cube [-1, 1]^3 of 2^3 hexahedra (or their 48 tetrahedra) with point field
    "density" = x + 1, by meshio."""
    points = grid_points(2)
    cells = ("tetra", hex_to_tets(grid_hexes(2))) if tets else ("hexahedron", grid_hexes(2))
    meshio.write(str(path), meshio.Mesh(points, [cells], point_data={"density": points[:, 0] + 1.0}))
    return str(path)


def _plot3d(grid_path, solution_path):
    """The same cube as a single-block big-endian PLOT3D grid and its Q file (density x + 1)."""
    points = grid_points(2)
    header = np.array([3, 3, 3], dtype=">i4").tobytes()
    Path(grid_path).write_bytes(header + points.T.astype(">f4").tobytes())
    n = len(points)
    q = np.vstack([points[:, 0] + 1.0, np.zeros((3, n)), np.ones(n)])
    Path(solution_path).write_bytes(
        header + np.array([0.5, 0.0, 1e6, 0.0], dtype=">f4").tobytes() + q.astype(">f4").tobytes()
    )


def _silva_off(path):
    """The cube split into 48 tetrahedra, vertices with their scalar (x + 1), as Silva's .off."""
    points, tets = grid_points(2), hex_to_tets(grid_hexes(2))
    lines = [f"{len(points)} {len(tets)}"]
    lines += [f"{x!r} {y!r} {z!r} {x + 1.0!r}" for x, y, z in points.tolist()]
    lines += [" ".join(map(str, t)) for t in tets.tolist()]
    Path(path).write_text("\n".join(lines) + "\n")
    return str(path)


def write_exodus_cube(
    path, file_format, field_name="level", values=lambda points, t: np.full(len(points), 1.0 + t), times=(0.0, 0.5, 1.0)
):
    """The cube of `_cube` as an Exodus II file (one HEX8 block) by netCDF4 in `file_format`,
    nodal variable `field_name` = values(points, t) at each of `times`."""
    points = grid_points(2)
    return write_exodus(
        path,
        points,
        [(1, "HEX8", grid_hexes(2))],
        file_format=file_format,
        times=times,
        nodal={field_name: lambda t: values(points, t)},
        title="cube",
    )


def format_files(folder):
    """{suffix: (file to import, cells, points, field)} for every suffix of the formats table."""
    files = {}
    for entry in FORMATS:
        for suffix in entry.suffixes:
            if entry.reader == "vtk":
                files[suffix] = (write_vtk_cube(folder / f"cube{suffix}"), 8, 27, "density")
            if entry.reader == "meshio":
                # meshio's ASCII UGRID writer writes numpy reprs (np.int64(5)); its binary one is sound.
                name = "cube.lb8.ugrid" if suffix == ".ugrid" else f"cube{suffix}"
                if suffix == ".h5m":  # meshio's H5M writer stores tetrahedra, not hexahedra
                    files[suffix] = (_cube(folder / name, tets=True), 48, 27, "density")
                else:
                    files[suffix] = (_cube(folder / name), 8, 27, "density")
    for number, suffix in enumerate((".xyz", ".x", ".g", ".grd")):
        _plot3d(folder / f"grid{number}{suffix}", folder / f"grid{number}.q")
        files[suffix] = (str(folder / f"grid{number}{suffix}"), 8, 27, "density")
    _plot3d(folder / "cubexyz.bin", folder / "cubeq.bin")
    files[".bin"] = (str(folder / "cubexyz.bin"), 8, 27, "density")
    _plot3d(folder / "solution_grid.xyz", folder / "solution_grid.q")
    files[".q"] = (str(folder / "solution_grid.q"), 8, 27, "density")
    files[".off"] = (_silva_off(folder / "cube.off"), 48, 27, "scalar")
    files[".pvd"] = (write_time_series(folder, times=[0.0], parts=2, n=2), 8, 27, "f")
    files[".vtm"] = (write_multiblock(folder / "assembly.vtm", n=2), 16, 54, "f")
    from fixtures.cgns_files import base_node, cgns_file, section, solution, unstructured_zone

    points, hexes = grid_points(2), grid_hexes(2)
    with cgns_file(folder / "cube.cgns") as root:
        zone = unstructured_zone(base_node(root), "Cube", points, len(hexes))
        section(zone, "Hexes", "HEXA_8", 1, hexes + 1, len(hexes))
        solution(zone, "FlowSolution", None, {"density": points[:, 0] + 1.0})
    files[".cgns"] = (str(folder / "cube.cgns"), 8, 27, "density")
    for suffix in (".e", ".exo", ".ex2", ".gen"):
        path = write_exodus_cube(
            folder / f"cube{suffix}", "NETCDF3_64BIT_OFFSET", "density", lambda p, t: p[:, 0] + 1.0, times=[0.0]
        )
        files[suffix] = (path, 8, 27, "density")
    return files


def import_and_render_each(cases, out_dir):
    """(In Blender) Each case {suffix: (path, field)} imported into an empty scene under an
    orthographic camera looking down -z, rendered with a constant medium through its field
    (else its first; with none, as a uniform medium of the ramp's top); what the Object Data
    tab shows and the render's EXR."""
    import bpy
    from scene_helpers import add_camera, constant_transfer_function, empty_scene, write_multilayer_exr

    found = {}
    for suffix, (path, field) in cases.items():
        scene = empty_scene(SIZE, SIZE)
        add_camera(scene, location=(0.0, 0.0, 10.0), ortho_scale=4.0)
        bpy.ops.cellcast.import_volume(filepath=path, frame_camera=False, vtm_blocks="MERGED")
        obj = bpy.context.object
        settings = obj.cellcast
        settings.show_legend = False
        fields = {f.name: list(f.value_range) for f in settings.fields}
        result = {
            "points": settings.point_count,
            "cells": sum(c.count for c in settings.cell_counts),
            "fields": fields,
            "objects": len(bpy.data.objects) - 1,
        }
        chosen = field if field in fields else next(iter(fields), None)
        if chosen:
            settings.field = chosen
        constant_transfer_function(obj, OPACITY, DENSITY)
        result["exr"] = write_multilayer_exr(scene, str(Path(out_dir) / suffix.strip(".")))
        found[suffix] = result
    return found


def _inside(ortho_scale=4.0, size=SIZE, half=1.0):
    """Pixels whose centre's ray crosses the square |x|, |y| < half (rows bottom to top)."""
    centres = (np.arange(size) + 0.5) / size * ortho_scale - ortho_scale / 2
    y, x = np.meshgrid(centres, centres, indexing="ij")
    return (np.abs(x) < half) & (np.abs(y) < half)


def test_every_format_of_the_dialog_imports_and_renders(blender, tmp_path):
    files = format_files(tmp_path)
    assert set(files) == {s for entry in FORMATS for s in entry.suffixes}, "a format of the dialog is not tested"
    found = blender.run(
        import_and_render_each,
        cases={s: (path, field) for s, (path, _, _, field) in files.items()},
        out_dir=str(tmp_path),
    )
    thickness = {suffix: 2.0 for suffix in files}
    thickness[".vtm"] = 4.0  # the multiblock's second cube lies on the first, along the view
    for suffix, (path, cells, points, field) in files.items():
        result = found[suffix]
        assert (result["cells"], result["points"], result["objects"]) == (cells, points, 1), suffix
        if suffix in KEEPS_FIELD:
            assert result["fields"][field] == pytest.approx([0.0, 2.0]), suffix
        if suffix in (".pvd", ".vtm"):
            # f = x + 2y + 3z over the cube; the multiblock's second cube lies at 2 <= z <= 4.
            assert result["fields"][field] == pytest.approx([-6.0, 15.0 if suffix == ".vtm" else 6.0]), suffix
        if suffix in NO_FIELD:
            assert not result["fields"], suffix  # rendered as a uniform medium: the same alpha
        channels = read_channels(result["exr"])
        alpha = channels["ViewLayer.Combined.A"]
        expected = np.where(_inside(), 1.0 - np.exp(-OPACITY * DENSITY * thickness[suffix]), 0.0)
        assert np.abs(alpha - expected).max() < 1e-4, (suffix, alpha)


def test_a_genesis_g_file_imports_as_exodus_beside_a_plot3d_g(blender, tmp_path):
    """`.g` is Genesis' suffix and PLOT3D's grid suffix: the netCDF one goes to the Exodus
    reader, the other to PLOT3D's; both are the cube with density x + 1 and render so."""
    genesis = write_exodus_cube(
        tmp_path / "mesh.g", "NETCDF3_CLASSIC", "density", lambda p, t: p[:, 0] + 1.0, times=[0.0]
    )
    _plot3d(tmp_path / "grid.g", tmp_path / "grid.q")
    cases = {"genesis.g": (genesis, "density"), "plot3d.g": (str(tmp_path / "grid.g"), "density")}
    found = blender.run(import_and_render_each, cases=cases, out_dir=str(tmp_path))
    for case, result in found.items():
        assert (result["cells"], result["points"]) == (8, 27), case
        assert result["fields"]["density"] == pytest.approx([0.0, 2.0]), case
        alpha = read_channels(result["exr"])["ViewLayer.Combined.A"]
        expected = np.where(_inside(), 1.0 - np.exp(-OPACITY * DENSITY * 2.0), 0.0)
        assert np.abs(alpha - expected).max() < 1e-4, (case, alpha)


def issue_16_files(folder):
    """The three files of issue #16 that VTK reads and the first reader refused, as the cube of
    `write_vtk_cube`: a .vtu with a vtkStringArray in its FieldData (as ParaView and VTK's CGNS
    reader write), one with a vtkBitArray cell field, a legacy .vtk with a blank line between
    its title and ASCII (as in VTK's own example data)."""
    from vtkmodules.vtkCommonCore import vtkBitArray, vtkStringArray

    def strings(data):
        family = vtkStringArray()
        family.SetName("FamilyName")
        family.InsertNextValue("Fluid")
        data.GetFieldData().AddArray(family)

    def bits(data):
        selected = vtkBitArray()
        selected.SetName("selected")
        for cell in range(data.GetNumberOfCells()):
            selected.InsertNextValue(cell % 2)
        data.GetCellData().AddArray(selected)

    blank = Path(write_vtk_cube(folder / "blank_line.vtk"))
    lines = blank.read_bytes().split(b"\n")
    blank.write_bytes(b"\n".join(lines[:2] + [b""] + lines[2:]))
    return {
        "string array": (write_vtk_cube(folder / "strings.vtu", strings), "density"),
        "bit array": (write_vtk_cube(folder / "bits.vtu", bits), "density"),
        "blank line": (str(blank), "density"),
    }


def test_the_vtk_files_the_first_reader_refused_import_and_render(blender, tmp_path):
    found = blender.run(import_and_render_each, cases=issue_16_files(tmp_path), out_dir=str(tmp_path))
    for label, result in found.items():
        assert (result["cells"], result["points"]) == (8, 27), label
        assert set(result["fields"]) == {"density"}, (label, result["fields"])  # strings and bits are no field
        alpha = read_channels(result["exr"])["ViewLayer.Combined.A"]
        expected = np.where(_inside(), 1.0 - np.exp(-OPACITY * DENSITY * 2.0), 0.0)
        assert np.abs(alpha - expected).max() < 1e-4, (label, alpha)


def show_level(settings):
    """(In Blender) The volume's field "level" through a white ramp from transparent to opaque
    over [0, 4], absolute density DENSITY, no legend: alpha = 1 - exp(-level / 4 * DENSITY * thickness)."""
    from scene_helpers import ramp_alpha_only

    settings.show_legend = False
    settings.field = "level"
    ramp = settings.color_ramp
    ramp_alpha_only(settings)
    while len(ramp.elements) > 2:
        ramp.elements.remove(ramp.elements[-1])
    ramp.interpolation = "LINEAR"
    ramp.elements[0].position, ramp.elements[0].color = 0.0, (1.0, 1.0, 1.0, 0.0)
    ramp.elements[-1].position, ramp.elements[-1].color = 1.0, (1.0, 1.0, 1.0, 1.0)
    settings.use_auto_range = False
    settings.range_min, settings.range_max = 0.0, 4.0
    settings.density_mode = "ABSOLUTE"
    settings.density = DENSITY


def level_alpha(level):
    """The closed form of `show_level`'s picture of the cube at a constant level."""
    return np.where(_inside(), 1.0 - np.exp(-(level / 4.0) * DENSITY * 2.0), 0.0)


def time_series_frames(pvd, out_dir):
    """(In Blender) A .pvd imported at start frame 1 (the scene's frames 1-250): the frame range
    and the Minimum and Maximum of "f" it leaves; field "level" (1 + t, constant per step)
    through a ramp from transparent to opaque over [0, 4]; frames 1, 2 and 9 rendered (9 is
    past the last step); the automatic range of "f" over the whole sequence and of one frame;
    imported again by its time values: the frame range and the step of frames 0 to 7."""
    from scene_helpers import add_camera, addon_module, empty_scene, import_volume, scene_snapshot, write_multilayer_exr

    scene = empty_scene(SIZE, SIZE)
    scene.frame_start, scene.frame_end = 1, 250
    add_camera(scene, location=(0.0, 0.0, 10.0), ortho_scale=4.0)
    obj = import_volume(pvd)
    settings = obj.cellcast
    result = {
        "frame_offset": settings.frame_offset,
        "filepath": settings.filepath,
        "frame_range": [scene.frame_start, scene.frame_end],
    }
    settings.field = "f"
    result["shown_range"] = [settings.range_min, settings.range_max]  # the panel's Minimum and Maximum
    settings.show_legend = True
    ranges = {}
    for scope in ("SEQUENCE", "FRAME"):
        settings.range_scope = scope
        scene.frame_set(2)
        ranges[scope] = list(scene_snapshot().volumes[0].legend.value_range)
    result["ranges"] = ranges
    show_level(settings)
    result["exr"] = {}
    for frame in (1, 2, 9):
        scene.frame_set(frame)
        result["exr"][frame] = write_multilayer_exr(scene, str(Path(out_dir) / f"frame{frame}"))
    # By their time values, 4 frames per unit of time.
    timed = import_volume(pvd, frames_per_time_unit=4.0)
    frame_read = addon_module("export.volume_meshes").frame_read
    result["timed"] = {
        "frame_range": [scene.frame_start, scene.frame_end],
        "steps": [frame_read(timed, frame).step for frame in range(0, 8)],
    }
    return result


def test_a_pvds_time_steps_are_its_frames(blender, tmp_path):
    pvd = write_time_series(tmp_path, times=[1.0, 0.0, 0.5], parts=2, n=2)
    found = blender.run(time_series_frames, pvd=pvd, out_dir=str(tmp_path))
    assert found["filepath"] == pvd and found["frame_offset"] == -1, "step 0 at the start frame"
    assert found["frame_range"] == [1, 3], "the scene's frames are the 3 steps (1-250 before)"
    assert found["shown_range"] == pytest.approx([-6.0, 16.0]), "the panel shows the sequence's range"
    # Times 0, 0.5, 1 at 4 frames per unit: frames 1 to 5, the step at or before each frame's
    # time (frame - 1) / 4: frames 0 and before step 0, 1-2 step 0, 3-4 step 1 (t = 0.5), 5 on step 2.
    assert found["timed"]["frame_range"] == [1, 5]
    assert found["timed"]["steps"] == [0, 0, 0, 1, 1, 2, 2, 2]
    # f = x + 2y + 3z + 10t: [-6, 6] at t = 0, [4, 16] at t = 1; frame 2 shows t = 0.5.
    assert found["ranges"]["SEQUENCE"] == pytest.approx([-6.0, 16.0])
    assert found["ranges"]["FRAME"] == pytest.approx([-1.0, 11.0])
    # Frame 1: t = 0 (level 1, a quarter up the ramp); frame 2: t = 0.5; frame 9: the last, t = 1.
    for frame, level in (("1", 1.0), ("2", 1.5), ("9", 2.0)):
        alpha = read_channels(found["exr"][frame])["ViewLayer.Combined.A"]
        assert np.abs(alpha - level_alpha(level)).max() < 1e-3, (frame, alpha)


def vtm_blocks_as_objects(vtm, cube):
    """(In Blender) A .vtm imported one object per block: each object's name, block and cells;
    the colour map each block's render uses, then with a cube showing the same field
    imported, then with a block's map separated."""
    import bpy
    from scene_helpers import empty_scene, scene_snapshot

    empty_scene(SIZE, SIZE)
    bpy.ops.cellcast.import_volume(filepath=vtm, frame_camera=False)
    found = {
        "objects": {
            obj.name: {
                "block": obj.cellcast.block,
                "cells": sum(c.count for c in obj.cellcast.cell_counts),
                "field": obj.cellcast.field,
            }
            for obj in bpy.data.objects
            if obj.cellcast.is_volume
        }
    }

    def shared():
        """{object: [its transfer function's name, the range its render maps]}"""
        return {
            v.name: [bpy.data.objects[v.name].cellcast.transfer_function.name, list(v.legend.value_range)]
            for v in scene_snapshot().volumes
        }

    found["blocks"] = shared()
    bpy.ops.cellcast.import_volume(filepath=cube, frame_camera=False)  # another object showing f
    found["with_cube"] = shared()
    bpy.data.objects["assembly block 3"].cellcast.share_colour_map = False
    found["separated"] = shared()
    return found


def test_a_vtm_becomes_one_object_per_block_sharing_one_colour_map(blender, tmp_path):
    cube = write_gradient_cube(tmp_path / "cube.vtu", scale=30.0, name="f")  # f = 15 (x + 1): 0 to 30
    found = blender.run(vtm_blocks_as_objects, vtm=write_multiblock(tmp_path / "assembly.vtm", n=2), cube=cube)
    assert found["objects"] == {
        "assembly left": {"block": "left", "cells": 4, "field": "f"},
        "assembly right/inner": {"block": "right/inner", "cells": 4, "field": "f"},
        "assembly block 3": {"block": "block 3", "cells": 8, "field": "f"},
    }
    # f = x + 2y + 3z: the left slab (x in [-1, 0], y, z in [-1, 1]) spans [-6, 5], the right
    # one [-5, 6], block 3 (both, 3 up in z) [3, 15]: the blocks share one map over [-6, 15].
    blocks = found["blocks"]
    assert len({group for group, _ in blocks.values()}) == 1, "one transfer function"
    assert all(r == pytest.approx([-6.0, 15.0]) for _, r in blocks.values()), blocks
    # Another object showing f (0 to 30) joins the map: [-6, 30] for all four.
    with_cube = found["with_cube"]
    assert len(with_cube) == 4 and len({group for group, _ in with_cube.values()}) == 1
    assert all(r == pytest.approx([-6.0, 30.0]) for _, r in with_cube.values()), with_cube
    # Separated on request: block 3 has a map of its own over its own range, the others keep theirs.
    separated = found["separated"]
    assert separated["assembly block 3"][1] == pytest.approx([3.0, 15.0])
    assert separated["assembly block 3"][0] != separated["cube"][0]
    assert all(separated[name][1] == pytest.approx([-6.0, 30.0]) for name in ("assembly left", "cube"))


def vtm_with_surfaces(vtm, out_dir):
    """(In Blender) A .vtm of a volume block and surface blocks imported in each Blocks mode
    and rendered as a constant medium: per mode the objects' names and blocks, their cells,
    what the import printed (its notes) and the render's EXR."""
    import bpy
    from scene_helpers import add_camera, constant_transfer_function, empty_scene, printed_by, write_multilayer_exr

    found = {}
    for mode in ("OBJECTS", "MERGED"):
        scene = empty_scene(SIZE, SIZE)
        add_camera(scene, location=(0.0, 0.0, 10.0), ortho_scale=4.0)
        error, printed = printed_by(
            lambda: bpy.ops.cellcast.import_volume(filepath=vtm, frame_camera=False, vtm_blocks=mode)
        )
        volumes = [obj for obj in bpy.data.objects if obj.cellcast.is_volume]
        for obj in volumes:
            obj.cellcast.show_legend = False
            constant_transfer_function(obj, OPACITY, DENSITY)
        found[mode] = {
            "error": error,
            "printed": printed,
            "objects": {
                obj.name: [obj.cellcast.block, sum(c.count for c in obj.cellcast.cell_counts)] for obj in volumes
            },
            "exr": write_multilayer_exr(scene, str(Path(out_dir) / mode)),
        }
    return found


def test_a_vtm_with_surface_blocks_imports_its_volume_block(blender, tmp_path):
    """A solver's multiblock (fixtures.paraview_files.write_multiblock_with_surfaces): the
    cube's 64 hexahedra, a fault surface (.vtp) and a boundary patch (quads): in both modes
    the volume block is imported, the import names what it skipped, and the render is the
    cube's: alpha = 1 - exp(-0.5 * 2) over it."""
    from fixtures.paraview_files import write_multiblock_with_surfaces

    found = blender.run(
        vtm_with_surfaces, vtm=write_multiblock_with_surfaces(tmp_path / "model.vtm"), out_dir=str(tmp_path)
    )
    assert found["OBJECTS"]["objects"] == {"model internal": ["internal", 64]}
    assert found["MERGED"]["objects"] == {"model": ["", 64]}
    for mode in ("OBJECTS", "MERGED"):
        result = found[mode]
        assert result["error"] is None, result
        for block in ("fault", "boundary/wall"):
            assert f"block '{block}'" in result["printed"] and "has no volume cells; skipped" in result["printed"], (
                mode,
                result["printed"],
            )
        alpha = read_channels(result["exr"])["ViewLayer.Combined.A"]
        expected = np.where(_inside(), 1.0 - np.exp(-OPACITY * DENSITY * 2.0), 0.0)
        assert np.abs(alpha - expected).max() < 1e-4, (mode, alpha)


def missing_piece_errors(pvd, missing):
    """(In Blender) The import of a .pvd whose piece is gone, and the render of one imported
    before the piece went: each error."""
    import os

    import bpy
    from scene_helpers import add_camera, empty_scene, import_volume, render_error

    empty_scene(SIZE, SIZE)
    found = {}
    try:
        bpy.ops.cellcast.import_volume(filepath=pvd)
    except RuntimeError as error:
        found["import"] = str(error)
    scene = empty_scene(SIZE, SIZE)
    add_camera(scene, location=(0.0, 0.0, 10.0), ortho_scale=4.0)
    os.rename(missing + ".away", missing)
    import_volume(pvd)
    os.rename(missing, missing + ".away")
    found["render"] = render_error(scene)
    return found


def test_a_pvd_with_a_missing_piece_says_which(blender, tmp_path):
    pvd = write_time_series(tmp_path, times=[0.0], parts=2, n=2)
    missing = str(tmp_path / "run" / "run_0_1.vtu")
    Path(missing).rename(missing + ".away")
    found = blender.run(missing_piece_errors, pvd=pvd, missing=missing)
    for where in ("import", "render"):
        assert f"{pvd}: its piece {missing} is missing" in (found.get(where) or ""), (where, found)


def pack_collections(pvd, vtm, blend_path, pack_dir):
    """(In Blender) A saved .blend (frames 1-2) of a .pvd and a .vtm's blocks, packed for a
    render farm: the files packed, relative to the pack folder."""
    import os

    import bpy
    from scene_helpers import add_camera, empty_scene, import_volume

    scene = empty_scene(SIZE, SIZE)
    bpy.ops.wm.save_as_mainfile(filepath=blend_path)
    add_camera(scene, location=(0.0, 0.0, 10.0), ortho_scale=4.0)
    import_volume(pvd)
    bpy.ops.cellcast.import_volume(filepath=vtm, frame_camera=False)
    scene.frame_start, scene.frame_end = 1, 2
    bpy.ops.wm.save_as_mainfile(filepath=blend_path)
    bpy.ops.cellcast.pack_render_farm(directory=pack_dir)
    return sorted(
        os.path.relpath(os.path.join(folder, name), pack_dir)
        for folder, _, names in os.walk(pack_dir)
        for name in names
    )


def render_packed_frame(blend_path, frame, out_path):
    """(In Blender) The packed .blend opened as a worker does, frame `frame` rendered, only the
    .pvd's object shown: its EXR."""
    import bpy
    from scene_helpers import write_multilayer_exr

    bpy.ops.wm.open_mainfile(filepath=blend_path)
    scene = bpy.context.scene
    for obj in bpy.data.objects:
        obj.hide_render = obj.cellcast.is_volume and obj.name != "run"
    show_level(bpy.data.objects["run"].cellcast)
    scene.frame_set(frame)
    return write_multilayer_exr(scene, out_path)


def test_pack_for_render_farm_copies_the_pieces(blender, tmp_path):
    project, pack = tmp_path / "project", tmp_path / "pack"
    pvd = write_time_series(project, times=[0.0, 0.5, 1.0], parts=2, n=2)
    vtm = write_multiblock(project / "assembly.vtm", n=2)
    packed = blender.run(
        pack_collections, pvd=pvd, vtm=vtm, blend_path=str(project / "scene.blend"), pack_dir=str(pack)
    )
    pieces = [f"run/run_{t:g}_{part}.vtu" for t in (0.0, 0.5, 1.0) for part in (0, 1)]
    assert packed == sorted(
        ["scene.blend", "run.pvd", *pieces, "assembly.vtm", *(f"assembly/assembly_{i}.vtu" for i in (0, 1, 4, 5))]
    )
    project.rename(tmp_path / "moved-away")
    exr = blender.run(
        render_packed_frame, blend_path=str(pack / "scene.blend"), frame=2, out_path=str(tmp_path / "packed")
    )
    alpha = read_channels(exr)["ViewLayer.Combined.A"]
    assert np.abs(alpha - level_alpha(1.5)).max() < 1e-3, "frame 2: the step at t = 0.5, from the pack"


def exodus_frames(path, out_dir):
    """(In Blender) An Exodus file of three time steps (field "level" = 1 + t) imported at
    start frame 1, frames 1, 2 and 7 (past the last step) rendered through `show_level`."""
    from scene_helpers import add_camera, empty_scene, import_volume, write_multilayer_exr

    scene = empty_scene(SIZE, SIZE)
    scene.frame_start = 1
    add_camera(scene, location=(0.0, 0.0, 10.0), ortho_scale=4.0)
    obj = import_volume(path)
    show_level(obj.cellcast)
    found = {"offset": obj.cellcast.frame_offset, "exr": {}}
    for frame in (1, 2, 7):
        scene.frame_set(frame)
        found["exr"][frame] = write_multilayer_exr(scene, f"{out_dir}/exo{frame}")
    return found


@pytest.mark.parametrize("file_format", ["NETCDF4", "NETCDF3_CLASSIC"])
def test_exodus_time_steps_are_frames(blender, tmp_path, file_format):
    path = write_exodus_cube(tmp_path / "cube.exo", file_format)
    found = blender.run(exodus_frames, path=path, out_dir=str(tmp_path))
    assert found["offset"] == -1
    for frame, level in (("1", 1.0), ("2", 1.5), ("7", 2.0)):
        alpha = read_channels(found["exr"][frame])["ViewLayer.Combined.A"]
        assert np.abs(alpha - level_alpha(level)).max() < 1e-3, (frame, alpha)


def cgns_base_and_solution(path, out_dir):
    """(In Blender) A CGNS file of two bases imported with base "Far" and solution "Late"
    picked in the dialog: what the object keeps and its field's range, then a render (the
    mesh read again from the file, by the object's settings) through `show_level`."""
    import bpy
    from scene_helpers import add_camera, empty_scene, write_multilayer_exr

    scene = empty_scene(SIZE, SIZE)
    add_camera(scene, location=(0.0, 0.0, 10.0), ortho_scale=4.0)
    bpy.ops.cellcast.import_volume(filepath=path, frame_camera=False, cgns_base="Far", cgns_solution="Late")
    settings = bpy.context.object.cellcast
    found = {
        "kept": [settings.cgns_base, settings.cgns_solution],
        "level": list(next(f.value_range for f in settings.fields if f.name == "level")),
    }
    show_level(settings)
    found["exr"] = write_multilayer_exr(scene, f"{out_dir}/cgns")
    return found


def test_cgns_base_and_solution_are_kept_on_the_object(blender, tmp_path):
    from fixtures.cgns_files import base_node, cgns_file, section, solution, unstructured_zone

    points, hexes = grid_points(2), grid_hexes(2)
    path = tmp_path / "bases.cgns"
    with cgns_file(path) as root:
        for b, name in enumerate(("Near", "Far")):
            zone = unstructured_zone(base_node(root, name), "Cube", points + [0.0, 0.0, 5.0 * b], len(hexes))
            section(zone, "Hexes", "HEXA_8", 1, hexes + 1, len(hexes))
            for s, step in enumerate(("Early", "Late")):
                solution(zone, step, None, {"level": np.full(len(points), 1.0 + b + s)})
    found = blender.run(cgns_base_and_solution, path=str(path), out_dir=str(tmp_path))
    assert found["kept"] == ["Far", "Late"] and found["level"] == pytest.approx([3.0, 3.0])
    alpha = read_channels(found["exr"])["ViewLayer.Combined.A"]
    assert np.abs(alpha - level_alpha(3.0)).max() < 1e-3, "the render reads base Far, solution Late again"
