"""Frame sequences (volume_data/frame_sequences.py): the import, the render and the
sequence's range agree on which file is which frame."""

import meshio

from fixtures.volume_files import grid_hexes, grid_points
from volume_data import read_volume
from volume_data.frame_sequences import (
    frame_file,
    frame_files,
    frame_sequence,
    is_run_of_one_mesh,
    is_sequence,
    mesh_differences,
)


def touch(folder, *names):
    for name in names:
        (folder / name).write_text("")


def test_frame_file_zero_pads_to_the_placeholder_and_grows_past_it(tmp_path):
    pattern = str(tmp_path / "flow_####.vtu")
    assert frame_file(pattern, 7) == str(tmp_path / "flow_0007.vtu")
    assert frame_file(pattern, 12345) == str(tmp_path / "flow_12345.vtu")
    assert frame_file(str(tmp_path / "single.vtu"), 3) == str(tmp_path / "single.vtu")
    assert is_sequence(pattern) and not is_sequence(str(tmp_path / "single.vtu"))


def test_frame_files_are_exactly_the_files_frame_file_names(tmp_path):
    touch(
        tmp_path,
        "flow_0002.vtu",
        "flow_0001.vtu",
        "flow_12345.vtu",
        "flow_00003.vtu",
        "flow_01.vtu",
        "flow_0004.vtk",
        "other_0005.vtu",
    )
    found = frame_files(str(tmp_path / "flow_####.vtu"))
    assert found == [
        (1, str(tmp_path / "flow_0001.vtu")),
        (2, str(tmp_path / "flow_0002.vtu")),
        (12345, str(tmp_path / "flow_12345.vtu")),
    ]


def test_a_numbered_file_with_a_sibling_is_a_sequence_from_its_first_number(tmp_path):
    touch(tmp_path, "run_0003.vtu", "run_0004.vtu", "lone_0001.vtu", "plain.vtu")
    assert frame_sequence(str(tmp_path / "run_0004.vtu")) == (str(tmp_path / "run_####.vtu"), 3)
    assert frame_sequence(str(tmp_path / "lone_0001.vtu")) is None
    assert frame_sequence(str(tmp_path / "plain.vtu")) is None


# --- which numbered files are a run of one mesh ---------------------------------------------


def write_grid(path, n, fields=("f",)):
    """The cube [-1, 1]^3 of n^3 hexahedra by meshio, with point fields `fields` (x + i)."""
    points, hexes = grid_points(n), grid_hexes(n)
    meshio.write(
        str(path),
        meshio.Mesh(
            points, [("hexahedron", hexes)], point_data={name: points[:, 0] + i for i, name in enumerate(fields)}
        ),
    )
    return str(path)


def test_two_meshes_whose_names_end_in_digits_are_no_run(tmp_path):
    """The issue's folder: case_Re1000.vtk and case_Re2000.vtk, two different meshes; their
    numbers are no neighbours, and each reads as itself."""
    first, second = write_grid(tmp_path / "case_Re1000.vtk", 3), write_grid(tmp_path / "case_Re2000.vtk", 2)
    for path, cells in ((first, 27), (second, 8)):
        volume = read_volume(path)
        assert volume.n_cells == cells
        assert not is_run_of_one_mesh(path, volume, read_volume)


def test_a_run_of_one_mesh_is_a_run_and_a_neighbour_of_another_mesh_is_not(tmp_path):
    for number in (1, 2, 3):
        write_grid(tmp_path / f"flow_{number:04d}.vtu", 2)
    for number in (1, 3):  # the first and the last have one neighbour each
        path = str(tmp_path / f"flow_{number:04d}.vtu")
        assert is_run_of_one_mesh(path, read_volume(path), read_volume)
    read = []
    path = str(tmp_path / "flow_0002.vtu")
    assert is_run_of_one_mesh(path, read_volume(path), lambda file: read.append(file) or read_volume(file))
    assert read == [str(tmp_path / "flow_0003.vtu")], "one neighbour is read, nothing more"
    # Neighbours of other cells, or of other fields, make no run.
    write_grid(tmp_path / "cells_0001.vtu", 2), write_grid(tmp_path / "cells_0002.vtu", 3)
    write_grid(tmp_path / "fields_0001.vtu", 2), write_grid(tmp_path / "fields_0002.vtu", 2, ("f", "g"))
    for path in (tmp_path / "cells_0001.vtu", tmp_path / "fields_0001.vtu"):
        assert not is_run_of_one_mesh(str(path), read_volume(path), read_volume)
    assert mesh_differences(read_volume(tmp_path / "cells_0001.vtu"), read_volume(tmp_path / "cells_0002.vtu")) == [
        "27 cells, not 8"
    ]
    assert mesh_differences(read_volume(tmp_path / "fields_0001.vtu"), read_volume(tmp_path / "fields_0002.vtu")) == [
        "point fields f, g, not f"
    ]
    # A neighbour that cannot be read is no frame of the mesh.
    (tmp_path / "broken_0002.vtu").write_text("not a VTK file")
    write_grid(tmp_path / "broken_0001.vtu", 2)
    assert not is_run_of_one_mesh(
        str(tmp_path / "broken_0001.vtu"), read_volume(tmp_path / "broken_0001.vtu"), read_volume
    )
