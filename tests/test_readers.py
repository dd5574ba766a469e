"""Tests of ops/readers: synthetic files written here, then the real datasets when present.

The real data (formats and expected counts: ../shared/data/README.md) is looked for in
$CELLCAST_DATA, else ../shared/data next to the repository; tests that need it skip with
a message saying where they looked.
"""

from __future__ import annotations


import meshio
import numpy as np
import pytest

from fixtures.data import data_file
from fixtures.grids import delta_wing_standin
from volume_data import ReaderError, VolumeData, read_volume, refine_tets
from volume_data.readers import read_meshio, read_off, read_plot3d
from volume_data.structured import (
    hex_parity,
    split_hexes_into_five_tets,
    structured_hexes,
    structured_volume,
    tet_signed_volumes,
)


def tet_faces(tets: np.ndarray) -> tuple[int, int, int]:
    """(distinct triangles, boundary triangles, most cells sharing one triangle)."""
    faces = np.sort(tets[:, [[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 3]]].reshape(-1, 3), axis=1)
    _, counts = np.unique(faces, axis=0, return_counts=True)
    return len(counts), int(np.sum(counts == 1)), int(counts.max())


def hex_volumes(points: np.ndarray, hexes: np.ndarray) -> np.ndarray:
    """Signed hexahedron volumes (x6) as the sum of their split-A tetrahedra."""
    return tet_signed_volumes(points, split_hexes_into_five_tets(hexes, np.zeros(len(hexes), bool)))


def box_grid(dims, spacing=(1.0, 1.0, 1.0)) -> np.ndarray:
    """Points of an axis-aligned grid in PLOT3D order (i fastest)."""
    ni, nj, nk = dims
    k, j, i = np.meshgrid(np.arange(nk), np.arange(nj), np.arange(ni), indexing="ij")
    return np.column_stack([i.ravel() * spacing[0], j.ravel() * spacing[1], k.ravel() * spacing[2]]).astype(float)


# ---------------------------------------------------------------- structured grids


def test_five_tet_split_of_unit_cube_is_positive_and_fills_it():
    cube = box_grid((2, 2, 2))
    hexes = structured_hexes((2, 2, 2))
    assert hexes.tolist() == [[0, 1, 3, 2, 4, 5, 7, 6]]  # VTK order in PLOT3D numbering
    for odd in (False, True):
        volumes = tet_signed_volumes(cube, split_hexes_into_five_tets(hexes, np.array([odd])))
        assert np.all(volumes > 0)
        assert volumes.sum() == pytest.approx(6.0)  # 6 x unit volume


def test_alternating_split_is_conforming():
    dims = (4, 3, 5)
    tets = split_hexes_into_five_tets(structured_hexes(dims), hex_parity(dims))
    faces, boundary, most = tet_faces(tets)
    cells = 3 * 2 * 4
    assert len(tets) == 5 * cells
    assert most == 2  # no face shared by three cells: the diagonals match
    assert boundary == 2 * 2 * (3 * 2 + 2 * 4 + 3 * 4)  # 2 triangles per boundary quad
    assert faces == (4 * len(tets) + boundary) // 2


def test_left_handed_grid_is_reoriented():
    points = box_grid((3, 3, 3)) * np.array([1.0, 1.0, -1.0])  # mirror: (i, j, k) left-handed
    for tets in (False, True):
        volume = structured_volume(points, (3, 3, 3), {}, "mirrored", tets=tets)
        signed = tet_signed_volumes(points, volume.cells) if tets else hex_volumes(points, volume.cells)
        assert np.all(signed > 0)


def test_delta_wing_standin_has_table1_counts():
    volume = delta_wing_standin()
    assert (volume.n_points, volume.n_cells) == (211_680, 1_005_675)
    assert tet_faces(volume.cells)[:2] == (2_032_084, 41_468)
    assert np.all(tet_signed_volumes(volume.points, volume.cells) > 0)
    assert np.all(np.isfinite(volume.point_fields["vorticity"]))


# ---------------------------------------------------------------- PLOT3D


def write_plot3d(tmp_path, dims, order=">", iblank=None, trailing=b"", name="tiny"):
    """A PLOT3D pair (grid as box_grid * (1, 2, 3), solution with known values)."""
    n = int(np.prod(dims))
    points = box_grid(dims, spacing=(1.0, 2.0, 3.0))
    header = np.array(dims, dtype=order + "i4").tobytes()
    grid = header + points.T.astype(order + "f4").tobytes()
    if iblank is not None:
        grid += np.asarray(iblank, dtype=order + "i4").tobytes()
    density = np.linspace(1.0, 2.0, n)
    momentum = np.stack([3 * density, 4 * density, np.zeros(n)])  # |m| / rho = 5
    q = np.vstack([density, momentum, np.full(n, 7.0)])
    solution = header + np.array([2.95, 0.0, 2.1e6, 0.0], dtype=order + "f4").tobytes()
    solution += q.astype(order + "f4").tobytes() + trailing
    xyz_path, q_path = tmp_path / f"{name}xyz.bin", tmp_path / f"{name}q.bin"
    xyz_path.write_bytes(grid)
    q_path.write_bytes(solution)
    return xyz_path, q_path, points, density


@pytest.mark.parametrize("order", [">", "<"])
def test_plot3d_pair_with_trailing_bytes(tmp_path, order):
    dims = (4, 3, 2)
    xyz_path, q_path, points, density = write_plot3d(tmp_path, dims, order=order, trailing=b"\0" * 484)
    volume = read_volume(xyz_path)  # tinyq.bin found from tinyxyz.bin
    assert volume.cells.shape == (3 * 2 * 1, 8)
    np.testing.assert_allclose(volume.points, points)
    np.testing.assert_allclose(volume.point_fields["density"], density, rtol=1e-6)
    np.testing.assert_allclose(volume.point_fields["momentum_y"], 4 * density, rtol=1e-6)
    np.testing.assert_allclose(volume.point_fields["energy"], 7.0)
    np.testing.assert_allclose(volume.point_fields["velocity_magnitude"], 5.0, rtol=1e-6)
    assert "iblank" not in volume.point_fields
    assert volume.warnings == []
    # 5 tets per hex on request; the Q file given explicitly or as the opened file.
    assert read_plot3d(xyz_path, q_path, tets=True).cells.shape == (5 * 6, 4)
    assert read_volume(q_path).point_fields.keys() == volume.point_fields.keys()


def test_plot3d_iblank(tmp_path):
    dims = (3, 3, 3)
    iblank = np.ones(27, dtype=int)
    iblank[[0, 13]] = [-1, 0]
    xyz_path, q_path, points, _ = write_plot3d(tmp_path, dims, iblank=iblank)
    volume = read_plot3d(xyz_path, q_path, tets=True)
    np.testing.assert_array_equal(volume.point_fields["iblank"], iblank)
    np.testing.assert_allclose(volume.points, points)
    assert volume.n_cells == 5 * 8


def test_plot3d_grid_without_solution_warns(tmp_path):
    xyz_path, q_path, _, _ = write_plot3d(tmp_path, (2, 2, 2))
    q_path.unlink()
    volume = read_volume(xyz_path)
    assert volume.point_fields == {}
    assert "tinyq.bin" in volume.warnings[0]


def test_plot3d_errors_name_the_file(tmp_path):
    xyz_path, q_path, _, _ = write_plot3d(tmp_path, (4, 4, 4))
    truncated = tmp_path / "cutxyz.bin"
    truncated.write_bytes(xyz_path.read_bytes()[:200])
    with pytest.raises(ReaderError, match="cutxyz.bin"):
        read_volume(truncated)
    (tmp_path / "cutq.bin").write_bytes(q_path.read_bytes()[:100])
    with pytest.raises(ReaderError, match="cutq.bin"):
        read_plot3d(xyz_path, tmp_path / "cutq.bin")
    other_xyz, _, _, _ = write_plot3d(tmp_path, (3, 4, 4), name="other")
    with pytest.raises(ReaderError, match="do not match"):
        read_plot3d(other_xyz, q_path)
    flat_xyz, _, _, _ = write_plot3d(tmp_path, (4, 4, 1), name="flat")
    with pytest.raises(ReaderError, match="no volume cells"):
        read_plot3d(flat_xyz)


# ---------------------------------------------------------------- Silva's .off


def test_off_with_scalar_and_comments(tmp_path):
    path = tmp_path / "two.off"
    path.write_text(
        "# two tets sharing a face\n5 2\n"
        "0 0 0 1.5\n1 0 0 2.5\n0 1 0 3.5\n0 0 1 4.5\n0 0 -1 5.5\n"
        "0 1 2 3\n0 2 1 4   # second tet\n"
    )
    volume = read_volume(path)
    assert volume.cells.tolist() == [[0, 1, 2, 3], [0, 2, 1, 4]]
    np.testing.assert_allclose(volume.point_fields["scalar"], [1.5, 2.5, 3.5, 4.5, 5.5])
    np.testing.assert_allclose(volume.points[4], [0, 0, -1])
    assert volume.warnings == []


def test_off_one_based_without_scalar_and_counted_tets(tmp_path):
    path = tmp_path / "one.off"
    path.write_text("OFF\n4 1\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n4 1 2 3 4\n")
    volume = read_off(path)
    assert volume.cells.tolist() == [[0, 1, 2, 3]]
    assert volume.point_fields == {}
    assert "1-based" in volume.warnings[0]


@pytest.mark.parametrize(
    "text, message",
    [
        ("4 1\n0 0 0 1\n1 0 0 1\n0 1 0 1\n0 0 1 1\n0 1 2 7\n", "out of range"),
        ("4 2\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n0 1 2 3\n", "truncated"),
        ("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", "Geomview surface"),
        ("4 1\n0 0 0\n1 0 0\n0 1 zero\n0 0 1\n0 1 2 3\n", "non-numeric"),
    ],
)
def test_off_errors_name_the_file(tmp_path, text, message):
    path = tmp_path / "bad.off"
    path.write_text(text)
    with pytest.raises(ReaderError, match=message) as error:
        read_volume(path)
    assert "bad.off" in str(error.value)


# ---------------------------------------------------------------- meshio formats

UNIT_TET_POINTS = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1]])


def test_vtu_tets_with_point_vector_and_cell_fields(tmp_path):
    path = tmp_path / "tets.vtu"
    meshio.write(
        path,
        meshio.Mesh(
            UNIT_TET_POINTS,
            [("tetra", np.array([[0, 1, 2, 3], [1, 2, 3, 4]]))],
            point_data={"T": np.arange(5.0), "vel": np.tile([3.0, 0.0, 4.0], (5, 1))},
            cell_data={"mat": [np.array([7, 9])]},
        ),
    )
    volume = read_volume(path)
    assert volume.cells.shape == (2, 4) and volume.cell_types is None and volume.offsets is None
    np.testing.assert_allclose(volume.point_fields["T"], np.arange(5.0))
    np.testing.assert_allclose(volume.point_fields["vel_magnitude"], 5.0)
    assert volume.field("mat")[1] == "cell"
    np.testing.assert_array_equal(volume.field("mat")[0], [7.0, 9.0])
    # The vector (3, 0, 4) as ParaView offers it: its magnitude, then each component.
    for component, value in zip("xyz", (3.0, 0.0, 4.0)):
        np.testing.assert_array_equal(volume.point_fields[f"vel_{component}"], value)
    assert volume.field_names == ["T", "vel_magnitude", "vel_x", "vel_y", "vel_z", "mat"]


def test_vtu_hexes(tmp_path):
    points = box_grid((2, 2, 3))
    hexes = structured_hexes((2, 2, 3))
    path = tmp_path / "hexes.vtu"
    meshio.write(path, meshio.Mesh(points, [("hexahedron", hexes)], point_data={"z": points[:, 2]}))
    volume = read_volume(path)
    np.testing.assert_array_equal(volume.cells, hexes)
    assert volume.n_cells == 2


def mixed_mesh() -> meshio.Mesh:
    """A hex, a wedge on top of it, a pyramid beside it, plus boundary triangles to drop."""
    points = np.array(
        [
            [0.0, 0, 0],
            [1, 0, 0],
            [1, 1, 0],
            [0, 1, 0],
            [0, 0, 1],
            [1, 0, 1],
            [1, 1, 1],
            [0, 1, 1],
            [0, 0, 2],
            [0, 1, 2],
            [2, 0.5, 0.5],
        ]
    )
    cells = [
        ("triangle", np.array([[0, 1, 2], [4, 5, 8]])),
        ("hexahedron", np.array([[0, 1, 2, 3, 4, 5, 6, 7]])),
        ("wedge", np.array([[4, 5, 8, 7, 6, 9]])),
        ("pyramid", np.array([[1, 2, 6, 5, 10]])),
    ]
    cell_data = {"id": [np.array([90.0, 91.0]), np.array([1.0]), np.array([2.0]), np.array([3.0])]}
    return meshio.Mesh(points, cells, cell_data=cell_data)


def test_vtu_mixed_cells_flat_layout(tmp_path):
    path = tmp_path / "mixed.vtu"
    meshio.write(path, mixed_mesh())
    volume = read_volume(path)
    assert volume.cell_types.tolist() == [12, 13, 14]
    assert volume.cell_types.dtype == np.uint8 and volume.offsets.dtype == np.int64
    assert volume.offsets.tolist() == [0, 8, 14, 19]
    # meshio writes its wedges (Gmsh's vertex order) mirrored into VTK's order; the file
    # holds [4, 8, 5, 7, 9, 6], which the VTK reader gives as it is.
    assert volume.cells[8:14].tolist() == [4, 8, 5, 7, 9, 6]
    np.testing.assert_array_equal(volume.cell_fields["id"], [1.0, 2.0, 3.0])  # triangles' values dropped
    assert any("triangle" in w for w in volume.warnings)


def test_gmsh_msh_tets_with_boundary_triangles(tmp_path):
    path = tmp_path / "tets.msh"
    mesh = meshio.Mesh(
        UNIT_TET_POINTS,
        [("triangle", np.array([[0, 1, 2]])), ("tetra", np.array([[0, 1, 2, 3], [1, 2, 3, 4]]))],
        cell_data={
            "gmsh:physical": [np.array([1]), np.array([5, 6])],
            "gmsh:geometrical": [np.array([1]), np.array([2, 2])],
        },
    )
    meshio.write(path, mesh, file_format="gmsh22", binary=False)
    volume = read_volume(path)
    assert volume.cells.tolist() == [[0, 1, 2, 3], [1, 2, 3, 4]]
    np.testing.assert_array_equal(volume.cell_fields["gmsh:physical"], [5.0, 6.0])


def test_abaqus_inp_hexes(tmp_path):
    path = tmp_path / "block.inp"
    points = box_grid((3, 2, 2))
    meshio.write(path, meshio.Mesh(points, [("hexahedron", structured_hexes((3, 2, 2)))]))
    volume = read_volume(path)
    assert volume.cells.shape == (2, 8)
    assert np.all(hex_volumes(volume.points, volume.cells) > 0)


def test_higher_order_cells_keep_corners(tmp_path):
    edges = [(0, 1), (1, 2), (0, 2), (0, 3), (1, 3), (2, 3)]  # VTK tetra10 mid-edge order
    points = np.vstack([UNIT_TET_POINTS[:4], [UNIT_TET_POINTS[[a, b]].mean(axis=0) for a, b in edges]])
    path = tmp_path / "quadratic.vtu"
    meshio.write(path, meshio.Mesh(points, [("tetra10", np.arange(10)[None])]))
    volume = read_volume(path)
    assert volume.cells.tolist() == [[0, 1, 2, 3]]
    assert "corner" in volume.warnings[0]


def test_meshio_errors_name_the_file(tmp_path):
    with pytest.raises(ReaderError, match="missing.vtu"):
        read_volume(tmp_path / "missing.vtu")
    corrupt = tmp_path / "corrupt.vtu"
    meshio.write(corrupt, mixed_mesh())
    corrupt.write_bytes(corrupt.read_bytes()[:300])
    with pytest.raises(ReaderError, match="corrupt.vtu"):
        read_volume(corrupt)
    surface = tmp_path / "surface.vtu"
    meshio.write(surface, meshio.Mesh(UNIT_TET_POINTS, [("triangle", np.array([[0, 1, 2]]))]))
    with pytest.raises(ReaderError, match="surface.vtu.*no volume cells.*triangle"):
        read_meshio(surface)


# ---------------------------------------------------------------- refinement and VolumeData


def one_tet(point_values) -> VolumeData:
    return VolumeData(
        points=UNIT_TET_POINTS[:4].copy(),
        cells=np.array([[0, 1, 2, 3]]),
        cell_types=None,
        offsets=None,
        point_fields={"s": np.asarray(point_values, float)},
        cell_fields={"c": np.array([4.0])},
        source="one tet",
    )


def test_refine_one_tet_is_exact_and_positive():
    coefficients = np.array([2.0, -1.0, 0.5])
    volume = one_tet(UNIT_TET_POINTS[:4] @ coefficients + 1.0)
    refined = refine_tets(volume)
    assert (refined.n_points, refined.n_cells) == (10, 8)
    volumes = tet_signed_volumes(refined.points, refined.cells)
    assert np.all(volumes > 0) and volumes.sum() == pytest.approx(1.0)
    # a linear field stays exactly linear at the new points
    np.testing.assert_allclose(refined.point_fields["s"], refined.points @ coefficients + 1.0)
    np.testing.assert_array_equal(refined.cell_fields["c"], np.full(8, 4.0))


def test_refine_shares_midpoints_between_neighbours():
    two = VolumeData(
        points=UNIT_TET_POINTS,
        cells=np.array([[0, 1, 2, 3], [1, 2, 3, 4]]),
        cell_types=None,
        offsets=None,
        point_fields={},
        cell_fields={},
        source="two tets",
    )
    refined = refine_tets(two, levels=2)
    assert refined.n_cells == 2 * 64
    assert tet_faces(refined.cells)[2] == 2  # conforming across the shared face
    assert refined.n_points == len(np.unique(refined.points.round(12), axis=0))


def test_refine_rejects_other_cells():
    hexes = structured_volume(box_grid((2, 2, 2)), (2, 2, 2), {}, "cube")
    with pytest.raises(ReaderError, match="cube"):
        refine_tets(hexes)


def test_field_lookup_and_core_arguments():
    volume = one_tet([1, 2, 3, 4])
    values, where = volume.field("s")
    assert where == "point" and values.tolist() == [1, 2, 3, 4]
    with pytest.raises(ReaderError, match=r"one tet.*'nope'.*available fields: s, c"):
        volume.field("nope")
    args = volume.core_mesh_args("c")
    assert args["cell_scalars"] is volume.cell_fields["c"] and args["point_scalars"] is None
    with pytest.raises(ReaderError, match="shape"):
        VolumeData(volume.points, volume.cells, None, None, {"bad": np.zeros(3)}, {}, "bad field")


# ---------------------------------------------------------------- the real datasets

TABLE1 = {  # dataset: (xyz file, vertices, faces, boundary faces, tets)
    "Blunt Fin": ("paper/bluntfinxyz.bin", 40_960, 381_548, 13_516, 187_395),
    "Combustion Chamber": ("paper/combxyz.bin", 47_025, 437_888, 15_616, 215_040),
    "Oxygen Post": ("paper/postxyz.bin", 109_744, 1_040_588, 27_676, 513_375),
}


@pytest.mark.parametrize("dataset", TABLE1)
def test_paper_plot3d_datasets_match_table1(dataset):
    relative, vertices, faces, boundary, tets = TABLE1[dataset]
    volume = read_volume(data_file(relative), tets=True)
    assert (volume.n_points, volume.n_cells) == (vertices, tets)
    assert tet_faces(volume.cells)[:2] == (faces, boundary)
    assert {"density", "momentum_x", "momentum_y", "momentum_z", "energy", "velocity_magnitude"} <= set(
        volume.point_fields
    )
    assert np.all(tet_signed_volumes(volume.points, volume.cells) >= 0)


def test_blunt_fin_solution_header_values():
    volume = read_volume(data_file("paper/bluntfinxyz.bin"))
    assert volume.cells.shape == (39 * 31 * 31, 8)
    assert 0.19 < volume.point_fields["density"].min() < volume.point_fields["density"].max() < 5.0


def test_oxygen_post_iblank():
    volume = read_volume(data_file("paper/postxyz.bin"))
    assert int(np.sum(volume.point_fields["iblank"] == -1)) == 4_332
    np.testing.assert_allclose(volume.point_fields["density"], 1.0)


def test_spx_refined_twice_matches_table1():
    base = read_volume(data_file("paper/spx.vtk"))
    assert (base.n_points, base.n_cells) == (2_896, 12_936)
    refined = refine_tets(base, levels=2)
    assert (refined.n_points, refined.n_cells) == (149_224, 827_904)
    assert tet_faces(refined.cells)[:2] == (1_677_888, 44_160)
    lo, hi = base.point_fields["scalars"].min(), base.point_fields["scalars"].max()
    assert lo <= refined.point_fields["scalars"].min() and refined.point_fields["scalars"].max() <= hi


def test_fire_ug():
    volume = read_volume(data_file("real/fire_ug.vtu"))
    assert (volume.n_points, volume.n_cells) == (12_323, 10_462)
    assert volume.cells.shape == (10_462, 8)
    assert set(volume.point_fields) == {"t", "u", "v", "w", "uvw_magnitude", "uvw_x", "uvw_y", "uvw_z", "mfrac"}
    speed = np.sqrt(sum(volume.point_fields[c] ** 2 for c in "uvw"))
    np.testing.assert_allclose(volume.point_fields["uvw_magnitude"], speed, rtol=1e-5, atol=1e-6)
    for component, c in zip("xyz", "uvw"):  # the file's uvw is its u, v, w together
        np.testing.assert_allclose(volume.point_fields[f"uvw_{component}"], volume.point_fields[c], rtol=1e-6)


def test_disk_out_ref():
    volume = read_volume(data_file("real/disk_out_ref.vtu"))
    assert (volume.n_points, volume.n_cells) == (8_499, 7_472)
    assert set(volume.point_fields) == {
        "Temp",
        "V_magnitude",
        "V_x",
        "V_y",
        "V_z",
        "Pres",
        "AsH3",
        "GaMe3",
        "CH4",
        "H2",
    }


@pytest.mark.parametrize("dataset", TABLE1)
def test_core_mesh_info_matches_table1(dataset):
    """The core's own face counting agrees with Table 1 on the meshes the readers build."""
    cellcast_core = pytest.importorskip("cellcast_core", reason="cellcast_core (the compiled core) is not installed")
    relative, vertices, faces, boundary, tets = TABLE1[dataset]
    volume = read_volume(data_file(relative), tets=True)
    # Blunt Fin's grid collapses a row of points: 77 of Table 1's tets are flat.
    info = cellcast_core.Mesh(**volume.core_mesh_args("density"), flat_cells="keep").info()
    assert (info["vertices"], info["cells"]) == (vertices, tets)
    assert (info["faces"], info["boundary_faces"]) == (faces, boundary)
    assert info["flat_cells"] == int(np.sum(tet_signed_volumes(volume.points, volume.cells) == 0))
