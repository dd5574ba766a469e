"""A volume object's Object Data tab: its file, cells by kind, fields and core memory."""

import os

import meshio
import numpy as np

from fixtures.volume_files import grid_hexes, grid_points, write_bad_cells, write_tets, write_wedges_and_pyramids


def data_tab(paths):
    """(In Blender) For each file: what the Cellcast Volume Data panel shows after import, after
    Load, and with its file gone; and whether the panel polls for a plain mesh."""
    import bpy
    from scene_helpers import addon_module, empty_scene, import_volume

    summary = addon_module("ui.volume_summary").volume_summary
    panel = bpy.types.CELLCAST_PT_volume_data
    found = {"context": panel.bl_context}
    for path in paths:
        scene = empty_scene(8, 8)
        obj = import_volume(path)
        rows = lambda: [list(row) for row in summary(obj, scene.frame_current)]  # noqa: E731
        entry = {"imported": rows(), "polls": panel.poll(bpy.context)}
        bpy.ops.cellcast.load_volume()
        info = addon_module("export.volume_meshes").loaded_mesh(obj, scene.frame_current).mesh.info()
        entry["loaded"] = rows()
        entry["core_bytes"] = sum(info["bytes"].values())
        entry["core_cells"] = info["cells_by_type"]
        found[path] = entry
    plain = bpy.data.objects.new("plain", bpy.data.meshes.new("plain"))
    bpy.context.collection.objects.link(plain)
    bpy.context.view_layer.objects.active = plain
    found["plain_polls"] = panel.poll(bpy.context)
    os.rename(paths[-1], paths[-1] + ".moved")
    found["gone"] = rows()
    return found


def row(rows, label):
    return next(text for name, text, _icon in rows if name == label)


def test_data_tab_shows_file_cells_fields_and_memory(blender, tmp_path):
    mixed = write_wedges_and_pyramids(tmp_path / "mixed.vtu")
    tets = write_tets(tmp_path / "tets.vtu", n=2)
    written_files = {path: meshio.read(path) for path in (mixed, tets)}
    found = blender.run(data_tab, paths=[mixed, tets])
    assert found["context"] == "data" and not found["plain_polls"]
    for path, written in written_files.items():
        by_kind = {block.type: len(block.data) for block in written.cells}
        shown = found[path]
        assert shown["polls"]
        rows = shown["imported"]
        assert row(rows, "File").startswith(os.path.basename(path) + ", ")
        assert row(rows, "Points") == f"{len(written.points):,}"
        assert row(rows, "Cells") == f"{sum(by_kind.values()):,}"
        names = {"tetra": "Tetrahedra", "wedge": "Wedges", "pyramid": "Pyramids"}
        for kind, count in by_kind.items():
            assert row(rows, f"  {names[kind]}") == f"{count:,}"
        fields = [text for name, text, _ in rows if name in ("Fields", "")]
        # One row per scalar array; a vector's magnitude and components, one each.
        components = [
            1 if np.ndim(values) == 1 else 1 + np.shape(values)[1]
            for values in [*written.point_data.values(), *(v[0] for v in written.cell_data.values())]
        ]
        assert len(fields) == sum(components)
        assert sum("(rendered)" in text for text in fields) == 1
        assert row(rows, "Memory").startswith("not loaded")
        loaded = shown["loaded"]
        value, unit, *rest = row(loaded, "Memory").split()
        assert rest == ["in", "the", "core"]
        scale = {"B": 1, "KiB": 2**10, "MiB": 2**20, "GiB": 2**30}[unit]
        assert abs(float(value) * scale - shown["core_bytes"]) <= 0.05 * scale, (value, unit, shown["core_bytes"])
        # The core's structures as a user reads them (not the paper's points_vec, use_set...), each with its size.
        names = ("Points", "Cells", "Field values", "Boundary faces", "Face neighbours", "Vertex use sets")
        structures = dict(
            text.split(": ", 1)
            for name, text, _ in loaded[[r[0] for r in loaded].index("Memory") + 1 :]
            if name == "" and text.split(": ")[0] in names
        )
        assert set(structures) == set(names), structures
        assert all(size.split()[-1] in ("B", "KiB", "MiB") for size in structures.values()), structures
        assert sum(shown["core_cells"].values()) == sum(by_kind.values())
    gone = found["gone"]
    assert gone[0] == ["File", f"{os.path.basename(tets)} not found", "ERROR"]  # its name: the path is above


def write_clockwise_cube(path, every=1):
    """A 3x3x3 hexahedral cube whose every `every`-th hexahedron is ordered the other way
    round from VTK's convention (each face's corners reversed), as some writers order them."""
    hexes = grid_hexes(3)
    hexes[::every] = hexes[::every][:, [0, 3, 2, 1, 4, 7, 6, 5]]
    points = grid_points(3)
    meshio.write(str(path), meshio.Mesh(points, [("hexahedron", hexes)], point_data={"x": points[:, 0]}))
    return str(path)


def test_cell_order_is_reported_as_information(blender, tmp_path):
    every = write_clockwise_cube(tmp_path / "clockwise.vtu")
    some = write_clockwise_cube(tmp_path / "some_clockwise.vtu", every=3)  # cells 0, 3, ..., 24: 9 of 27
    found = blender.run(data_tab, paths=[every, some])
    notes = {path: [(text, icon) for name, text, icon in found[path]["loaded"] if name == ""] for path in (every, some)}
    assert ("every cell ordered the other way round from VTK's convention: mirrored on load", "INFO") in notes[every]
    assert ("9 cells ordered the other way round from VTK's convention: mirrored on load", "INFO") in notes[some]
    assert not any("inverted" in text for path in notes for text, _ in notes[path])


def failed_builds(good_path, bad_path):
    """(In Blender) What the Volume Data panel's rows say after a render could not build the
    volume (a mesh that fails to build, then an unknown field), and after each is put right."""
    import bpy
    from scene_helpers import addon_module, empty_scene, import_volume

    summary = addon_module("ui.volume_summary").volume_summary
    snapshot_scene = addon_module("export.snapshot").snapshot_scene
    SceneError = addon_module("messages").SceneError
    scene = empty_scene(8, 8)
    obj = import_volume(good_path)
    good_field = obj.cellcast.field

    def render():
        try:
            snapshot_scene(bpy.context.evaluated_depsgraph_get())
            return None
        except SceneError as error:
            return str(error)

    found = {}
    for name, prop, bad, good in (
        ("bad_mesh", "filepath", bad_path, good_path),
        ("unknown_field", "field", "no_such_field", good_field),
    ):
        setattr(obj.cellcast, prop, bad)
        found[name] = {"error": render(), "rows": [list(r) for r in summary(obj, scene.frame_current)]}
        setattr(obj.cellcast, prop, good)
        found[name]["fixed_error"] = render()
        found[name]["fixed_rows"] = [list(r) for r in summary(obj, scene.frame_current)]
    return found


def test_the_panel_says_why_a_render_could_not_build_the_volume(blender, tmp_path):
    """The error the viewport's status and F12 report shows in the Volume Data panel too, where
    the volume's memory would be, until a render builds it."""
    found = blender.run(
        failed_builds, good_path=write_tets(tmp_path / "tets.vtu"), bad_path=write_bad_cells(tmp_path / "bad_cells.vtu")
    )
    for name, problem in (
        ("bad_mesh", "bad_cells.vtu: cell 1 refers to vertex 9"),
        ("unknown_field", "no point field 'no_such_field'"),
    ):
        shown = found[name]
        assert problem in shown["error"], shown["error"]
        memory = next(row for row in shown["rows"] if row[0] == "Memory")
        assert memory[2] == "ERROR" and problem in memory[1] and str(tmp_path) not in memory[1], memory
        assert shown["fixed_error"] is None
        fixed = next(row for row in shown["fixed_rows"] if row[0] == "Memory")
        assert fixed[2] != "ERROR" and fixed[1].endswith("in the core"), fixed
