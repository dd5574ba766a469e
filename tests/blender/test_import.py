"""File > Import > Unstructured Volume: objects, fields, sequences, and clean failures."""


import numpy as np
import pytest

from exr_files import read_channels
from fixtures.data import data_dir
from fixtures.volume_files import write_cube, write_surface_only, write_tets, write_wedges_and_pyramids

SHARED_DATA = data_dir()


def test_imports_each_format_with_its_fields(blender, tmp_path):
    tets_vtu = write_tets(tmp_path / "tets.vtu")
    files = {
        "tets_vtu": tets_vtu,
        "hex_vtk": write_cube(tmp_path / "cube.vtk"),
        "hex_inp": write_cube(tmp_path / "cube.inp"),
        "mixed_msh": write_wedges_and_pyramids(tmp_path / "mixed.msh"),
    }
    found = blender.run("import_files", paths=list(files.values()))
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
    found = blender.run("import_files", paths=list(files.values()))
    for key, path in files.items():
        assert found[path]["unchanged"], key
    assert "no such file" in found[files["missing"]]["error"]
    assert "corrupt.vtu" in found[files["corrupt"]]["error"]
    assert "no volume cells" in found[files["surface_only"]]["error"]


def test_reload_lists_the_new_files_fields(blender, tmp_path):
    tets = write_tets(tmp_path / "tets.vtu")
    found = blender.run("reload_fields", first_path=write_cube(tmp_path / "cube.vtu"), second_path=tets)
    assert found["before"] == ["density", "radius"]
    assert found["after"] == ["temperature", "velocity_magnitude", "pressure"]
    assert found["field"] == "temperature", "the old field is gone: the first new one is chosen"


def test_numbered_file_becomes_a_frame_sequence(blender, tmp_path):
    for number in (5, 6, 7):
        write_cube(tmp_path / f"flow_{number:04d}.vtu")
    found = blender.run("import_files", paths=[str(tmp_path / "flow_0006.vtu")])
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
    found = blender.run("import_files", paths=paths)
    for path in paths:
        assert "error" not in found[path], found[path]
        assert found[path]["faces"] > 0 and found[path]["fields"], path


FIRE = SHARED_DATA / "real" / "fire_ug.vtu"


@pytest.mark.skipif(not FIRE.is_file(), reason=f"{FIRE} is absent")
def test_readme_walkthrough_on_the_fire_simulation(blender, tmp_path):
    """Import fire_ug.vtu, pick the temperature `t`, apply a preset, render with passes."""
    done = blender.run("readme_walkthrough", path=str(FIRE), out_path=str(tmp_path / "fire"))
    assert done["association"] == 'POINT' and done["range"][1] > done["range"][0]
    channels = read_channels(done["exr"])
    alpha = channels["ViewLayer.Combined.A"]
    assert (alpha > 0.05).mean() > 0.1, "the fire's volume covers part of the frame"
    assert np.all(channels["ViewLayer.Failed.X"] == 0.0)
    assert channels["ViewLayer.Cells.X"].max() > 5
    assert np.isfinite(channels["ViewLayer.Depth.Z"][alpha > 0]).all()
