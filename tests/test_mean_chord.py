"""The mean chord 4 V / S the relative density is across (volume_data/mean_chord.py), on meshes
written by meshio and read by the readers, against volumes and areas worked by hand."""

import math

import numpy as np

from fixtures.volume_files import write_box, write_tets, write_wedges_and_pyramids
from volume_data import MeanChord, read_volume


def test_a_box_of_hexahedra_and_its_transforms(tmp_path):
    chord = MeanChord.of(read_volume(write_box(tmp_path / "box.vtu", (0, 0, 0), (2, 1, 3), (2, 3, 4))))
    # V = 6, S = 2 (2 + 3 + 6) = 22: 24 / 22.
    assert math.isclose(chord.volume, 6.0) and math.isclose(chord.length(), 12.0 / 11.0)
    # Scaled by (1, 2, 2/3) it is the cube of side 2 (2/3 of its side), rotated it stays.
    assert math.isclose(chord.length(np.diag([1.0, 2.0, 2.0 / 3.0])), 4.0 / 3.0)
    c, s = math.cos(0.7), math.sin(0.7)
    assert math.isclose(chord.length([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]), 12.0 / 11.0)
    assert chord.length(np.diag([1.0, 0.0, 1.0])) == 0.0, "flattened: no volume"


def test_a_slab_has_about_twice_its_thickness(tmp_path):
    chord = MeanChord.of(read_volume(write_box(tmp_path / "slab.vtu", (0, 0, 0), (100, 100, 1), (3, 3, 1))))
    # V = 10^4, S = 2 (10^4 + 2 * 100): 4 * 10^4 / 20400 = 1.96.
    assert math.isclose(chord.length(), 4e4 / 20400.0)


def test_tetrahedra_and_inverted_cells(tmp_path):
    volume = read_volume(write_tets(tmp_path / "tets.vtu"))  # the cube [-1, 1]^3 in 48 tetrahedra
    assert math.isclose(MeanChord.of(volume).length(), 4.0 * 8.0 / 24.0)
    volume.cells = volume.cells[:, [1, 0, 2, 3]]  # every cell inverted: the same volume
    assert math.isclose(MeanChord.of(volume).volume, 8.0)


def test_wedges_and_pyramids(tmp_path):
    chord = MeanChord.of(read_volume(write_wedges_and_pyramids(tmp_path / "mixed.vtu")))
    # A pyramid of unit square base and height 1 (1/3) under a wedge, the right triangle of
    # legs 1 extruded by 1 (1/2). Surface: 4 pyramid sides of base 1 and slant height
    # sqrt(1.25), the wedge's 2 triangles (1/2 each), its back (1) and slope (sqrt 2); the
    # shared square is inside.
    surface = 4 * 0.5 * math.sqrt(1.25) + 2 * 0.5 + 1.0 + math.sqrt(2.0)
    assert math.isclose(chord.volume, 5.0 / 6.0)
    assert math.isclose(chord.length(), 4.0 * (5.0 / 6.0) / surface)
