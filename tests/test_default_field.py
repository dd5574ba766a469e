"""The field a fresh import renders (volume_data/default_field.py): a physical quantity, not a
flag, an id, a mask or a blanking array, on files written by meshio and on the paper's data."""

import meshio
import numpy as np
import pytest

from fixtures.data import data_file
from fixtures.volume_files import grid_hexes, grid_points
from volume_data import default_field, read_volume


def write_fields(path, point_data, cell_data=None):
    """A 3x3x3 hexahedral cube written by meshio with the given fields (functions of the
    points, or of the cells' centres)."""
    points = grid_points(3)
    hexes = grid_hexes(3)
    centres = points[hexes].mean(axis=1)
    meshio.write(
        str(path),
        meshio.Mesh(
            points,
            [("hexahedron", hexes)],
            point_data={name: make(points) for name, make in point_data.items()},
            cell_data={name: [make(centres)] for name, make in (cell_data or {}).items()},
        ),
    )
    return read_volume(str(path))


def sign(points):
    return np.where(points[:, 0] < 0.0, -1.0, 1.0)


def test_labels_are_passed_over_for_the_first_physical_field(tmp_path):
    volume = write_fields(
        tmp_path / "labels.vtu",
        {
            "iblank": sign,  # PLOT3D's blanking, -1 and 1
            "vtkGhostType": lambda p: np.zeros(len(p)),  # named a label, and constant
            "MaterialIds": lambda p: np.arange(len(p), dtype=float),  # many whole values, but named an id
            "phase": lambda p: (p[:, 1] > 0).astype(float) + 2.0,  # no label word: two whole values
            "density": lambda p: np.ones(len(p)),  # physical, but one value: shows nothing
            "pressure": lambda p: p[:, 0] ** 2 + 0.5,
        },
        {"gmsh:physical": lambda c: np.ones(len(c))},
    )
    assert volume.field_names[0] == "iblank"
    assert default_field(volume) == "pressure"


def test_whole_numbers_with_many_values_are_a_quantity(tmp_path):
    # Temperatures written in whole kelvins: 64 distinct values are more than a label has.
    volume = write_fields(
        tmp_path / "kelvin.vtu",
        {"flag": sign, "T": lambda p: np.round(300.0 + 40.0 * p[:, 0] + 10.0 * p[:, 1] + 3.0 * p[:, 2])},
    )
    assert np.unique(volume.point_fields["T"]).size > 16
    assert default_field(volume) == "T"


def test_few_whole_values_with_negatives_are_a_quantity(tmp_path):
    # A coarse grid's temperature 10 x: -10, 0 and 10 (a label counts from 0 or 1).
    volume = write_fields(
        tmp_path / "coarse.vtu",
        {"phase": lambda p: (p[:, 0] > 0).astype(float), "temperature": lambda p: np.round(10.0 * p[:, 0])},
    )
    assert np.unique(volume.point_fields["temperature"]).size <= 16
    assert default_field(volume) == "temperature"


def test_a_frame_of_a_sequence_keeps_its_constant_fields(tmp_path):
    # One frame's constant density may vary over the frames: it is not passed over there.
    volume = write_fields(
        tmp_path / "flow_0001.vtu",
        {"iblank": sign, "density": lambda p: np.full(len(p), 0.5), "pressure": lambda p: p[:, 0]},
    )
    assert default_field(volume) == "pressure"
    assert default_field(volume, sequence=True) == "density"


def test_a_file_of_labels_renders_the_first_that_varies(tmp_path):
    volume = write_fields(tmp_path / "only_labels.vtu", {"mask": lambda p: np.zeros(len(p)), "region_id": sign})
    assert default_field(volume) == "region_id"
    constant = write_fields(
        tmp_path / "constant.vtu", {"a": lambda p: np.zeros(len(p)), "b": lambda p: np.ones(len(p))}
    )
    assert default_field(constant) == "a"


# The paper's and the real datasets, and the field each opens on (checked by hand: Oxygen
# Post's first fields are `iblank`, -1 and 1, and `density`, 1 everywhere).
DATASETS = {
    "paper/postxyz.bin": "momentum_x",
    "paper/bluntfinxyz.bin": "density",
    "paper/combxyz.bin": "density",
    "paper/spx.vtk": "scalars",
    "real/fire_ug.vtu": "t",
    "real/disk_out_ref.vtu": "Temp",
}


@pytest.mark.parametrize("relative", DATASETS)
def test_the_datasets_open_on_a_physical_quantity(relative):
    volume = read_volume(str(data_file(relative)))
    chosen = default_field(volume)
    assert chosen == DATASETS[relative]
    values = volume.field(chosen)[0]
    assert np.unique(values).size > 16, "a quantity that varies over the volume"
