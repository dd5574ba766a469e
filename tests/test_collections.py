"""ParaView collections (volume_data/readers/paraview_collections.py): .pvd time series and
.vtm multiblock files written by VTK's own writers (a .pvd by hand, as ParaView writes it),
read through read_volume; the formats table (volume_data/readers/formats.py)."""

import re
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("vtkmodules")

from fixtures.paraview_files import (
    linear_field,
    write_cube_piece,
    write_multiblock,
    write_multiblock_with_surfaces,
    write_pvd,
    write_time_series,
)
from fixtures.volume_files import grid_points
from volume_data import ReaderError, boundary_surface, read_volume
from volume_data.frame_sequences import time_step
from volume_data.readers import files_read, read_vtm_blocks, time_steps, vtm_blocks
from volume_data.readers.formats import FORMATS, file_patterns, format_of

REPO = Path(__file__).resolve().parents[1]


def test_pvd_steps_are_its_timesteps_sorted_and_parts_merge_into_one_volume(tmp_path):
    pvd = write_time_series(tmp_path, times=[0.5, 0.0, 0.25], parts=2, n=4)
    assert time_steps(pvd) == [0.0, 0.25, 0.5]
    for step, t in enumerate([0.0, 0.25, 0.5]):
        volume = read_volume(pvd, step=step)
        # The two slabs share the plane x = 0: merged, the cube has each grid point once.
        assert volume.n_cells == 4**3 and volume.n_points == 5**3
        assert np.allclose(volume.point_fields["f"], linear_field(volume.points, t))
        assert sorted(np.unique(volume.cell_fields["part"])) == [0.0, 1.0]
        assert np.allclose(np.sort(volume.points, axis=0), np.sort(grid_points(4), axis=0))
        assert not volume.warnings
    assert read_volume(pvd).point_fields["f"].max() == pytest.approx(6.0), "no step: the first"
    assert [p.name for p in files_read(pvd, step=2)] == ["run.pvd", "run_0.5_0.vtu", "run_0.5_1.vtu"]


def test_frames_show_their_time_step_held_at_the_ends():
    assert [time_step(number, 3) for number in (-2, 0, 1, 2, 3, 40)] == [0, 0, 1, 2, 2, 2]
    assert time_step(5, 1) == 0


def test_merged_pieces_are_one_connected_mesh(tmp_path):
    """Rays cross the slabs' shared plane inside one mesh: no boundary faces lie on it."""
    volume = read_volume(write_time_series(tmp_path, times=[0.0], parts=2, n=4))
    vertices, sizes, loops = boundary_surface(volume)
    assert len(sizes) == 6 * 4 * 4 and np.all(sizes == 4), "the cube's six sides of 4 x 4 quads alone"
    on_cut = np.abs(vertices[loops.reshape(-1, 4)][:, :, 0]).max(axis=1) == 0.0
    assert not on_cut.any()


def test_vtm_blocks_nested_empty_and_multipiece(tmp_path):
    vtm = write_multiblock(tmp_path / "assembly.vtm", n=4)
    blocks = vtm_blocks(vtm)
    assert [b.name for b in blocks] == ["left", "right/inner", "block 3"]
    assert [len(b.files) for b in blocks] == [1, 1, 2]
    assert all(f.parent.name == "assembly" for b in blocks for f in b.files), "pieces in the writer's sub-folder"
    left = read_volume(vtm, block="left")
    assert left.n_cells == 32 and np.all(left.points[:, 0] <= 0.0)
    assert np.allclose(left.point_fields["f"], linear_field(left.points))
    multipiece = read_volume(vtm, block="block 3")
    assert multipiece.n_cells == 64 and multipiece.n_points == 125 and np.all(multipiece.points[:, 2] >= 2.0)
    merged = read_volume(vtm)
    # Left and inner share x = 0: one cube of 125 points; the shifted cube has its own.
    assert merged.n_cells == 128 and merged.n_points == 250
    assert np.allclose(merged.point_fields["f"], linear_field(merged.points))
    with pytest.raises(ReaderError, match=r"assembly\.vtm: no block 'nope'; its blocks: 'left', 'right/inner'"):
        read_volume(vtm, block="nope")


def test_a_missing_piece_names_the_collection_and_the_piece(tmp_path):
    pvd = write_time_series(tmp_path, times=[0.0, 1.0], parts=2, n=2)
    (tmp_path / "run" / "run_1_1.vtu").unlink()
    assert read_volume(pvd, step=0).n_cells == 8, "the other step still reads"
    with pytest.raises(ReaderError, match=r"run\.pvd: its piece .*run_1_1\.vtu is missing"):
        read_volume(pvd, step=1)
    vtm = write_multiblock(tmp_path / "assembly.vtm", n=2)
    (tmp_path / "assembly" / "assembly_0.vtu").unlink()
    with pytest.raises(ReaderError, match=r"assembly\.vtm: its piece .*assembly_0\.vtu is missing"):
        read_volume(vtm)


def test_an_unreadable_piece_names_both(tmp_path):
    pvd = write_time_series(tmp_path, times=[0.0], parts=1, n=2)
    (tmp_path / "run" / "run_0_0.vtu").write_text("<VTKFile> cut")
    with pytest.raises(ReaderError, match=r"run\.pvd: its piece run_0_0\.vtu cannot be read: .*run_0_0\.vtu"):
        read_volume(pvd)


@pytest.mark.parametrize(
    "text, message",
    [
        ('<VTKFile type="Collection"><Collection><DataSet file="a.vtu"', "bad XML"),
        ('<VTKFile type="Collection"><Collection></Collection></VTKFile>', "has no DataSet"),
        (
            '<VTKFile type="UnstructuredGrid"><UnstructuredGrid/></VTKFile>',
            "expected <VTKFile type='Collection'>, found <VTKFile type='UnstructuredGrid'>",
        ),
        (
            '<VTKFile type="Collection"><Collection><DataSet timestep="soon" file="a.vtu"/></Collection></VTKFile>',
            "timestep='soon', not a number",
        ),
        ('<VTKFile type="Collection"><Collection><DataSet timestep="0"/></Collection></VTKFile>', "names no file"),
    ],
)
def test_bad_pvd_files_are_refused_by_name(tmp_path, text, message):
    pvd = tmp_path / "bad.pvd"
    pvd.write_text(text)
    with pytest.raises(ReaderError, match=re.escape(message)) as raised:
        read_volume(pvd)
    assert str(pvd) in str(raised.value)


def test_a_vtm_of_empty_blocks_is_refused(tmp_path):
    vtm = tmp_path / "empty.vtm"
    vtm.write_text(
        '<VTKFile type="vtkMultiBlockDataSet"><vtkMultiBlockDataSet><DataSet index="0"/>'
        '<Block index="1"><DataSet index="0"/></Block></vtkMultiBlockDataSet></VTKFile>'
    )
    with pytest.raises(ReaderError, match=r"empty\.vtm: the multiblock file has no DataSet naming a file"):
        read_volume(vtm)


def test_steps_and_blocks_outside_the_file_are_errors(tmp_path):
    pvd = write_time_series(tmp_path, times=[0.0, 1.0], parts=1, n=2)
    with pytest.raises(ReaderError, match=r"run\.pvd: no time step 2; the collection has 2 \(0 to 1\)"):
        read_volume(pvd, step=2)
    piece = write_cube_piece(tmp_path / "one.vtu", n=2)
    with pytest.raises(ReaderError, match=r"one\.vtu: asked for time step 1, but a \.vtu file holds one"):
        read_volume(piece, step=1)
    with pytest.raises(ReaderError, match=r"one\.vtu: asked for block 'a', but only a \.vtm file has blocks"):
        read_volume(piece, block="a")
    assert time_steps(piece) is None


def test_a_field_missing_in_one_piece_is_nan_there_and_said(tmp_path):
    write_cube_piece(tmp_path / "a.vtu", 0, 2, n=2, point_fields={"f": linear_field, "g": linear_field})
    write_cube_piece(tmp_path / "b.vtu", 1, 2, n=2)
    pvd = write_pvd(tmp_path / "mixed.pvd", [(0.0, 0, "a.vtu"), (0.0, 1, "b.vtu")])
    volume = read_volume(pvd)
    g = volume.point_fields["g"]
    assert np.isnan(g[volume.points[:, 0] > 0]).all() and np.isfinite(g[volume.points[:, 0] <= 0]).all()
    assert any("point field 'g' is missing in b.vtu; NaN there" in w for w in volume.warnings)


def test_disagreeing_shared_points_are_said(tmp_path):
    write_cube_piece(tmp_path / "a.vtu", 0, 2, n=2)
    write_cube_piece(tmp_path / "b.vtu", 1, 2, n=2, point_fields={"f": lambda p: p[:, 0] + 100.0})
    volume = read_volume(write_pvd(tmp_path / "jump.pvd", [(0.0, 0, "a.vtu"), (0.0, 1, "b.vtu")]))
    assert any("point field 'f' differs between pieces at 9 shared points" in w for w in volume.warnings)


def test_the_dialogs_patterns_are_the_tables_suffixes():
    patterns = file_patterns().split(";")
    suffixes = [s for entry in FORMATS for s in entry.suffixes]
    assert patterns == [f"*{s}" for s in suffixes] and len(set(suffixes)) == len(suffixes)
    for required in (".pvd", ".vtm", ".vtu", ".vtk", ".off", ".xyz", ".q"):
        assert f"*{required}" in patterns
    # Formats of surfaces only are not offered: they hold no volume.
    for absent in (".stl", ".obj", ".ply"):
        assert format_of(f"x{absent}") is None, absent
    assert format_of("RUN.PVD").reader == "pvd"


def test_the_manual_lists_every_format_of_the_table():
    manual = (REPO / "docs" / "MANUAL.md").read_text()
    section = manual[manual.index("## Formats") :]
    section = section[: section.index("\n## ", 1)]
    for entry in FORMATS:
        row = next((line for line in section.splitlines() if line.startswith(f"| {entry.name} |")), None)
        assert row is not None, f"docs/MANUAL.md's Formats section lacks {entry.name}"
        for suffix in entry.suffixes:
            assert f"`{suffix}`" in row, (entry.name, suffix)


def test_a_pvd_of_multiblock_pieces(tmp_path):
    """ParaView writes a time series of multiblocks as a .pvd naming .vtm files: each step is
    its multiblock, every block merged."""
    for t in (0, 1):
        write_multiblock(tmp_path / f"assembly_{t}.vtm", n=2)
    pvd = write_pvd(tmp_path / "series.pvd", [(1.0, 0, "assembly_1.vtm"), (0.0, 0, "assembly_0.vtm")])
    assert time_steps(pvd) == [0.0, 1.0]
    volume = read_volume(pvd, step=1)
    assert volume.n_cells == 16 and volume.n_points == 54
    # What Pack for Render Farm copies and the mesh cache watches: the multiblock's pieces too.
    assert [str(p.relative_to(tmp_path)) for p in files_read(pvd, step=1)] == [
        "series.pvd",
        "assembly_1.vtm",
        *(f"assembly_1/assembly_1_{i}.vtu" for i in (0, 1, 4, 5)),
    ]


def test_a_multiblock_keeps_its_volume_blocks_and_names_the_surface_blocks_it_skips(tmp_path):
    """A solver's .vtm: a volume block, a fault surface (.vtp) and a boundary patch (a .vtu of
    quads): merged, the volume is the cube's 64 hexahedra and the notes name the two others;
    one object per block, only the volume block is kept."""
    vtm = write_multiblock_with_surfaces(tmp_path / "model.vtm")
    merged = read_volume(vtm)
    assert merged.n_cells == 64 and merged.n_points == 125
    assert np.allclose(merged.point_fields["f"], linear_field(merged.points))
    assert "model.vtm: block 'fault' (model_1.vtp) has no volume cells; skipped" in merged.warnings
    assert "model.vtm: block 'boundary/wall' (model_2.vtu) has no volume cells; skipped" in merged.warnings
    blocks, notes = read_vtm_blocks(vtm)
    assert [(name, volume.n_cells) for name, volume in blocks] == [("internal", 64)]
    assert notes == [
        "model.vtm: block 'fault' has no volume cells; skipped",
        "model.vtm: block 'boundary/wall' has no volume cells; skipped",
    ]
    with pytest.raises(
        ReaderError,
        match=r"block 'fault' of .*model\.vtm: no volume cells in any of its pieces "
        r"\(.*model_1\.vtp: a VTK PolyData file holds surfaces",
    ):
        read_volume(vtm, block="fault")


def test_a_multiblock_without_volume_cells_is_refused_naming_it(tmp_path):
    vtm = write_multiblock_with_surfaces(tmp_path / "surfaces.vtm", volume=False)
    with pytest.raises(
        ReaderError,
        match=r"surfaces\.vtm: no volume cells in any of its pieces \(.*surfaces_0\.vtp: a VTK PolyData "
        r"file holds surfaces.*; .*surfaces_1\.vtu: no volume cells.*found quad",
    ):
        read_volume(vtm)
    with pytest.raises(
        ReaderError, match=r"surfaces\.vtm: no volume cells in any of its blocks \('fault', 'boundary/wall'\)"
    ):
        read_vtm_blocks(vtm)


def test_pieces_a_packer_moved_are_read_where_their_folder_is_now(tmp_path):
    """A render-farm packer may move a collection's pieces away from where it names them
    (BAT puts files outside its project under _outside_project/): `piece_folders` says
    where each folder of pieces is now, also for the pieces of a nested collection, and the
    read gives the same volume."""
    for t in (0, 1):
        write_multiblock(tmp_path / "series" / f"assembly_{t}.vtm", n=2)
    pvd = write_pvd(tmp_path / "series.pvd", [(0.0, 0, "series/assembly_0.vtm"), (1.0, 0, "series/assembly_1.vtm")])
    expected = read_volume(pvd, step=1)
    moved = tmp_path / "elsewhere"
    (tmp_path / "series").rename(moved)
    with pytest.raises(ReaderError, match="its piece .*assembly_1.vtm is missing"):
        read_volume(pvd, step=1)
    # The .vtm names its pieces in assembly_1/ beside it: relative to the .pvd, series/assembly_1.
    folders = {"series": str(moved), "series/assembly_1": str(moved / "assembly_1")}
    volume = read_volume(pvd, step=1, piece_folders=folders)
    assert np.array_equal(volume.points, expected.points) and np.array_equal(volume.cells, expected.cells)
    assert np.array_equal(volume.point_fields["f"], expected.point_fields["f"])
    assert [str(p.relative_to(tmp_path)) for p in files_read(pvd, step=1, piece_folders=folders)] == [
        "series.pvd",
        "elsewhere/assembly_1.vtm",
        *(f"elsewhere/assembly_1/assembly_1_{i}.vtu" for i in (0, 1, 4, 5)),
    ]
