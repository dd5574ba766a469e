"""CGNS and Exodus II readers, on files written here by the formats' real libraries.

CGNS files are written with h5py node by node, following the SIDS-to-HDF5 file mapping
(groups with name/label/type attributes, data in " data" datasets, Fortran arrays with
their dimensions reversed, 1-based element numbers); Exodus II files with netCDF4, in
netCDF-4 (HDF5) and the classic formats (CDF-1, CDF-2, CDF-5), following the Exodus II
netCDF mapping. Cells, points and fields read back are compared with what was written
(analytic fields such as x + 2y); every cell must come out positively oriented in the
core (VTK's vertex order), which checks the wedge's reordering.
"""

from __future__ import annotations

import functools

import cellcast_core
import h5py
import netCDF4
import numpy as np
import pytest

from fixtures.cgns_files import (
    CGNS_CODE,
    CUBE,
    base_node,
    cgns_file,
    field_x2y,
    node,
    section,
    solution,
    structured_zone,
    unstructured_zone,
    write_tets_and_hexes,
)
from fixtures.exodus_files import write_exodus as write_exodus_file
from volume_data import ReaderError, read_volume
from volume_data.readers import cgns_bases_and_solutions, exodus_time_steps, read_cgns, read_exodus, time_steps
from volume_data.volume import VTK_HEXAHEDRON, VTK_PYRAMID, VTK_TETRA, VTK_WEDGE

# --- cells, in CGNS/Exodus vertex order, each on points of its own --------------------------

# CGNS/Exodus corner lists: the pyramid's base and the wedge's first triangle face their
# apex / second triangle (counter-clockwise seen from above).
SHAPES = {
    "HEXA_8": CUBE,
    "TETRA_4": np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float),
    "PYRA_5": np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0.5, 0.5, 1]], float),
    "PENTA_6": np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [0, 1, 1]], float),
}
VTK_OF = {"HEXA_8": VTK_HEXAHEDRON, "TETRA_4": VTK_TETRA, "PYRA_5": VTK_PYRAMID, "PENTA_6": VTK_WEDGE}
# Outward faces of each element in the SIDS's local (0-based) numbering.
SIDS_FACES = {
    "TETRA_4": [[0, 2, 1], [0, 1, 3], [1, 2, 3], [2, 0, 3]],
    "PYRA_5": [[0, 3, 2, 1], [0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]],
    "PENTA_6": [[0, 1, 4, 3], [1, 2, 5, 4], [2, 0, 3, 5], [0, 2, 1], [3, 4, 5]],
    "HEXA_8": [[0, 3, 2, 1], [0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [0, 4, 7, 3], [4, 5, 6, 7]],
}


def cells_apart(names):
    """(points, [(name, 0-based corners)]) of one element of each name, 3 apart along x."""
    points, cells = [], []
    for i, name in enumerate(names):
        cells.append((name, np.arange(len(SHAPES[name])) + sum(len(p) for p in points)))
        points.append(SHAPES[name] + [3.0 * i, 0, 0])
    return np.concatenate(points), cells


def core_info(volume):
    return cellcast_core.Mesh(**volume.core_mesh_args()).info()


def test_cgns_tets_and_hexes_with_vertex_and_cell_solutions(tmp_path):
    path = tmp_path / "mixed.cgns"
    points = write_tets_and_hexes(path)
    volume = read_volume(path)
    assert volume.cell_counts() == {"tetrahedra": 1, "hexahedra": 1}
    np.testing.assert_array_equal(volume.points, points)
    np.testing.assert_array_equal(volume.cells, [*range(8), 1, 8, 2, 5])
    np.testing.assert_array_equal(volume.point_fields["f"], field_x2y(points))
    assert volume.cell_fields == {}, "solution=None reads the first solution only"
    assert any("QUAD_4" in w for w in volume.warnings)
    assert any("'CellData'" in w and "solution=" in w for w in volume.warnings)
    assert core_info(volume)["inverted_cells"] == 0

    cell_centred = read_cgns(path, solution="CellData")
    np.testing.assert_array_equal(cell_centred.cell_fields["element"], [10.0, 20.0])
    assert cgns_bases_and_solutions(path) == {"Base": ["FlowSolution", "CellData"]}


def mixed_connectivity(cells):
    """A MIXED section's array (each element's type code, then its 1-based vertices) and offsets."""
    entries, offsets = [], [0]
    for name, corners in cells:
        entries += [CGNS_CODE[name], *(corners + 1)]
        offsets.append(len(entries))
    return np.array(entries), np.array(offsets)


@pytest.mark.parametrize("cgns4", [True, False], ids=["ElementStartOffset", "CGNS3-walked"])
def test_cgns_mixed_section_of_every_kind(tmp_path, cgns4):
    points, cells = cells_apart(["HEXA_8", "TETRA_4", "PYRA_5", "PENTA_6"])
    tri = len(points) + np.arange(3)
    points = np.vstack([points, [[0, 0, 5], [1, 0, 5], [0, 1, 5]]])
    entries, offsets = mixed_connectivity(cells + [("TRI_3", tri)])
    path = tmp_path / "mixed.cgns"
    with cgns_file(path) as root:
        zone = unstructured_zone(base_node(root), "Zone", points, 4)
        section(zone, "All", "MIXED", 1, entries, 5, offsets if cgns4 else None)
        solution(zone, "Cells", "CellCenter", {"number": [1.0, 2.0, 3.0, 4.0]})
    volume = read_cgns(path)
    assert volume.cell_counts() == {"tetrahedra": 1, "hexahedra": 1, "wedges": 1, "pyramids": 1}
    by_type = {int(t): volume.cells[volume.offsets[c] : volume.offsets[c + 1]] for c, t in enumerate(volume.cell_types)}
    for name, corners in cells:
        order = [0, 2, 1, 3, 5, 4] if name == "PENTA_6" else list(range(len(corners)))
        np.testing.assert_array_equal(by_type[VTK_OF[name]], corners[order], err_msg=name)
    numbers = {int(t): volume.cell_fields["number"][c] for c, t in enumerate(volume.cell_types)}
    assert numbers == {VTK_HEXAHEDRON: 1.0, VTK_TETRA: 2.0, VTK_PYRAMID: 3.0, VTK_WEDGE: 4.0}
    info = core_info(volume)
    assert info["inverted_cells"] == 0 and info["flat_cells"] == 0


def test_cgns_higher_order_reduced_to_corners(tmp_path):
    corners = SHAPES["TETRA_4"]
    edges = [(0, 1), (1, 2), (2, 0), (0, 3), (1, 3), (2, 3)]
    points = np.vstack([corners, [(corners[a] + corners[b]) / 2 for a, b in edges]])
    path = tmp_path / "tet10.cgns"
    with cgns_file(path) as root:
        zone = unstructured_zone(base_node(root), "Zone", points, 1)
        section(zone, "Tet10", "TETRA_10", 1, np.arange(1, 11), 1)
    volume = read_cgns(path)
    np.testing.assert_array_equal(volume.cells, [[0, 1, 2, 3]])
    assert any("1 TETRA_10 elements reduced to their corner vertices" in w for w in volume.warnings)


def ngon_nface(cells, shared=()):
    """NGON_n faces and NFACE_n cells (signed 1-based face numbers) of the cells; a face
    listed in `shared` as (cell, face, other cell, other face) is stored once, for the first
    cell, and the other refers to it negated."""
    faces, cell_faces = [], []
    alias = {(c2, f2): (c1, f1) for c1, f1, c2, f2 in shared}
    number = {}
    for c, (name, corners) in enumerate(cells):
        refs = []
        for f, local in enumerate(SIDS_FACES[name]):
            if (c, f) in alias:
                refs.append(-number[alias[(c, f)]])
                continue
            faces.append(corners[local] + 1)
            number[(c, f)] = len(faces)
            refs.append(len(faces))
        cell_faces.append(refs)
    return faces, cell_faces


def write_ngon(path, points, faces, cell_faces, cgns4=True):
    def layout(rows):
        if cgns4:
            return np.concatenate(rows), np.concatenate([[0], np.cumsum([len(r) for r in rows])])
        return np.concatenate([[len(r), *r] for r in rows]), None

    with cgns_file(path) as root:
        zone = unstructured_zone(base_node(root), "Poly", points, len(cell_faces))
        conn, offsets = layout(faces)
        section(zone, "Faces", "NGON_n", 1, conn, len(faces), offsets)
        conn, offsets = layout(cell_faces)
        section(zone, "Cells", "NFACE_n", len(faces) + 1, conn, len(cell_faces), offsets)
        solution(zone, "Solution", None, {"f": field_x2y(points)})


@pytest.mark.parametrize("cgns4", [True, False], ids=["ElementStartOffset", "CGNS3-counted"])
def test_cgns_ngon_nface_rebuilt_as_the_four_kinds(tmp_path, cgns4):
    points, cells = cells_apart(["HEXA_8", "TETRA_4", "PYRA_5", "PENTA_6"])
    # A second hexahedron on the first one's x = 1 face (face 2 of HEXA_8: 1-2-6-5 in the SIDS,
    # face 4 of the other: 0-4-7-3 local), stored once and referred to negated.
    points = np.vstack([points, CUBE[[1, 2, 5, 6]] + [1, 0, 0]])
    extra = len(points) - 4
    second = np.array([1, extra, extra + 1, 2, 5, extra + 2, extra + 3, 6])
    cells.append(("HEXA_8", second))
    faces, cell_faces = ngon_nface(cells, shared=[(0, 2, 4, 4)])
    assert any(ref < 0 for ref in cell_faces[4])
    path = tmp_path / "poly.cgns"
    write_ngon(path, points, faces, cell_faces, cgns4)
    volume = read_cgns(path)
    assert volume.cell_counts() == {"tetrahedra": 1, "hexahedra": 2, "wedges": 1, "pyramids": 1}
    got = sorted(
        sorted(volume.cells[volume.offsets[c] : volume.offsets[c + 1]].tolist()) for c in range(volume.n_cells)
    )
    assert got == sorted(sorted(corners.tolist()) for _name, corners in cells)
    info = core_info(volume)
    assert info["inverted_cells"] == 0 and info["flat_cells"] == 0
    assert info["boundary_faces"] == 6 + 6 + 4 + 5 + 5 - 2, "the two hexahedra share their face"
    np.testing.assert_array_equal(volume.point_fields["f"], field_x2y(points))


def test_cgns_other_polyhedra_refused_naming_zone_and_cell(tmp_path):
    angles = np.linspace(0, 2 * np.pi, 6)[:-1]
    ring = np.stack([np.cos(angles), np.sin(angles), np.zeros(5)], axis=1)
    points = np.vstack([ring, ring + [0, 0, 1]])
    bottom, top = np.arange(5)[::-1] + 1, np.arange(5, 10) + 1
    sides = [[i + 1, (i + 1) % 5 + 1, (i + 1) % 5 + 6, i + 6] for i in range(5)]
    path = tmp_path / "prism5.cgns"
    write_ngon(path, points, [bottom, top, *map(np.array, sides)], [np.arange(1, 8)])
    with pytest.raises(ReaderError, match=r"prism5\.cgns.*zone 'Poly'.*cell 8 is a polyhedron with 7 faces"):
        read_cgns(path)


def test_cgns_structured_zone_vertex_and_cell_fields(tmp_path):
    dims = (4, 3, 2)
    path = tmp_path / "grid.cgns"
    with cgns_file(path) as root:
        zone, xyz = structured_zone(base_node(root), "Block", dims)
        flat = xyz.reshape(-1, 3)
        solution(zone, "Nodes", "Vertex", {"f": field_x2y(flat).reshape(xyz.shape[:3])})
        # Cell (i, j, k) holds i + 10 j + 100 k, stored (nk-1, nj-1, ni-1) as the SIDS says.
        k, j, i = np.meshgrid(np.arange(1), np.arange(2), np.arange(3), indexing="ij")
        solution(zone, "Centres", "CellCenter", {"ijk": i + 10 * j + 100 * k})
    volume = read_cgns(path)
    np.testing.assert_array_equal(volume.points, flat, "point i + ni (j + nj k) is grid point (i, j, k)")
    np.testing.assert_array_equal(volume.point_fields["f"], field_x2y(flat))
    assert volume.cell_counts() == {"hexahedra": 6}
    np.testing.assert_array_equal(volume.cells[1], [1, 2, 6, 5, 13, 14, 18, 17])
    cells = read_cgns(path, solution="Centres")
    np.testing.assert_array_equal(cells.cell_fields["ijk"], [0, 1, 2, 10, 11, 12])
    tets = read_cgns(path, solution="Centres", tets=True)
    assert tets.cell_counts() == {"tetrahedra": 30}
    np.testing.assert_array_equal(tets.cell_fields["ijk"], np.repeat([0, 1, 2, 10, 11, 12], 5))
    assert core_info(volume)["inverted_cells"] == 0 and core_info(tets)["inverted_cells"] == 0


def test_cgns_two_zones_merged_each_with_its_points(tmp_path):
    path = tmp_path / "zones.cgns"
    with cgns_file(path) as root:
        base = base_node(root)
        hex_zone = unstructured_zone(base, "Inner", CUBE, 1)
        section(hex_zone, "Hex", "HEXA_8", 1, np.arange(1, 9), 1)
        solution(hex_zone, "FlowSolution", None, {"p": field_x2y(CUBE), "q": CUBE[:, 2]})
        grid_zone, xyz = structured_zone(base, "Outer", (3, 2, 2))
        solution(grid_zone, "FlowSolution", None, {"p": field_x2y(xyz.reshape(-1, 3)).reshape(xyz.shape[:3])})
    volume = read_cgns(path)
    points = np.vstack([CUBE, xyz.reshape(-1, 3)])
    np.testing.assert_array_equal(volume.points, points, "no point merged across zones")
    assert volume.cell_counts() == {"hexahedra": 3}
    np.testing.assert_array_equal(volume.point_fields["p"], field_x2y(points))
    q = volume.point_fields["q"]
    np.testing.assert_array_equal(q[:8], CUBE[:, 2])
    assert np.isnan(q[8:]).all()
    assert any("zone 'Outer' has no point field 'q'" in w for w in volume.warnings)


def test_cgns_bases_and_solutions_by_name(tmp_path):
    path = tmp_path / "bases.cgns"
    with cgns_file(path) as root:
        for b, name in enumerate(("Coarse", "Fine")):
            zone = unstructured_zone(base_node(root, name), "Zone", CUBE + b, 1)
            section(zone, "Hex", "HEXA_8", 1, np.arange(1, 9), 1)
            for s, step in enumerate(("Step1", "Step2")):
                solution(zone, step, None, {"p": np.full(8, 10.0 * b + s)})
    assert read_cgns(path).point_fields["p"][0] == 0.0
    assert read_cgns(path, base="Fine").points[0, 0] == 1.0
    assert read_cgns(path, base="Fine", solution="Step2").point_fields["p"][0] == 11.0
    with pytest.raises(ReaderError, match=r"bases\.cgns.*no base \(CGNSBase_t\) 'Medium'; available: 'Coarse', 'Fine'"):
        read_cgns(path, base="Medium")
    with pytest.raises(ReaderError, match=r"bases\.cgns.*no solution 'Step3'; available: 'Step1', 'Step2'"):
        read_cgns(path, solution="Step3")


def test_cgns_adf_file_gets_the_way_to_convert_it(tmp_path):
    path = tmp_path / "cfx.cgns"
    path.write_bytes(b"@(#)ADF Database Version A02011>" + bytes(600))
    with pytest.raises(ReaderError, match=r"cfx\.cgns.*ADF.*adf2hdf cfx\.cgns.*cgnsconvert -h cfx\.cgns"):
        read_volume(path)


def write_one_hex(path, connectivity=np.arange(1, 9), coordinates_z=True):
    with cgns_file(path) as root:
        zone = unstructured_zone(base_node(root), "Zone", CUBE, 1)
        if not coordinates_z:
            del zone["GridCoordinates"]["CoordinateZ"]
        section(zone, "Hex", "HEXA_8", 1, connectivity, 1)


def test_cgns_bad_input_names_the_file_and_what_is_wrong(tmp_path):
    good = tmp_path / "good.cgns"
    write_one_hex(good)
    cut = tmp_path / "cut.cgns"
    cut.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    with pytest.raises(ReaderError, match=r"cut\.cgns.*truncated or corrupt"):
        read_cgns(cut)
    write_one_hex(tmp_path / "no_z.cgns", coordinates_z=False)
    with pytest.raises(ReaderError, match=r"no_z\.cgns.*zone 'Zone'.*no CoordinateZ"):
        read_cgns(tmp_path / "no_z.cgns")
    write_one_hex(tmp_path / "short.cgns", connectivity=np.arange(1, 7))
    with pytest.raises(ReaderError, match=r"short\.cgns.*section 'Hex'.*6 entries, 1 HEXA_8 elements need 8"):
        read_cgns(tmp_path / "short.cgns")
    write_one_hex(tmp_path / "range.cgns", connectivity=[1, 2, 3, 4, 5, 6, 7, 99])
    with pytest.raises(ReaderError, match=r"range\.cgns.*zone 'Zone', section 'Hex'.*element 1 refers to vertex 99"):
        read_cgns(tmp_path / "range.cgns")
    text = tmp_path / "text.cgns"
    text.write_text("CGNS? no\n")
    with pytest.raises(ReaderError, match=r"text\.cgns.*neither the HDF5 nor the ADF"):
        read_cgns(text)


# --- Exodus II -------------------------------------------------------------------------------

TIMES = [0.0, 0.5, 1.0]
EXODUS_BLOCKS = [
    (10, "HEX8", "HEXA_8"),
    (20, "TETRA", "TETRA_4"),
    (30, "WEDGE6", "PENTA_6"),
    (40, "PYRAMID5", "PYRA_5"),
]


def write_exodus(path, file_format, drop=()):
    """Volume blocks of each kind, a shell block, nodal variable temp = x + 2y + 10 t,
    element variable stress = block id + element + t on every block, and hex_only defined
    on the hexahedron block alone (truth table), at 3 time steps."""
    points, cells = cells_apart([shape for _id, _type, shape in EXODUS_BLOCKS])
    shell = np.array([[0, 1, 2, 3]])  # the cube's bottom face
    blocks = [
        (block_id, elem_type, corners[None, :])
        for (block_id, elem_type, _s), (_n, corners) in zip(EXODUS_BLOCKS, cells)
    ] + [(50, "SHELL4", shell)]

    def element_values(j):
        return {
            b: (lambda t, block_id=block_id, n=len(conn): block_id + np.arange(1, n + 1) + t + 1000 * j)
            for b, (block_id, _type, conn) in enumerate(blocks)
        }

    hex_only = element_values(1)
    write_exodus_file(
        path,
        points,
        blocks,
        file_format=file_format,
        times=TIMES,
        drop=drop,
        nodal={"temp": lambda t: field_x2y(points) + 10 * t},
        element={"stress": element_values(0), "hex_only": {0: hex_only[0]}},
    )
    return points, cells


EXODUS_FORMATS = ["NETCDF4", "NETCDF3_CLASSIC", "NETCDF3_64BIT_OFFSET", "NETCDF3_64BIT_DATA"]


@pytest.mark.parametrize("file_format", EXODUS_FORMATS)
def test_exodus_blocks_variables_and_time_steps(tmp_path, file_format):
    path = tmp_path / "mesh.exo"
    points, cells = write_exodus(path, file_format)
    magic = path.read_bytes()[:4]
    assert (
        magic
        == {
            "NETCDF4": b"\x89HDF",
            "NETCDF3_CLASSIC": b"CDF\x01",
            "NETCDF3_64BIT_OFFSET": b"CDF\x02",
            "NETCDF3_64BIT_DATA": b"CDF\x05",
        }[file_format]
    )
    assert exodus_time_steps(path) == TIMES
    volume = read_exodus(path, step=2)
    np.testing.assert_array_equal(volume.points, points)
    assert volume.cell_counts() == {"tetrahedra": 1, "hexahedra": 1, "wedges": 1, "pyramids": 1}
    np.testing.assert_array_equal(volume.cell_types, [VTK_HEXAHEDRON, VTK_TETRA, VTK_WEDGE, VTK_PYRAMID])
    wedge = volume.cells[volume.offsets[2] : volume.offsets[3]]
    np.testing.assert_array_equal(wedge, cells[2][1][[0, 2, 1, 3, 5, 4]])
    np.testing.assert_allclose(volume.point_fields["temp"], field_x2y(points) + 10.0)
    np.testing.assert_allclose(volume.cell_fields["stress"], [12.0, 22.0, 32.0, 42.0])
    hex_only = volume.cell_fields["hex_only"]
    assert hex_only[0] == 1012.0 and np.isnan(hex_only[1:]).all()
    assert any("'hex_only' is not defined on element block 20" in w for w in volume.warnings)
    assert any("element block 50 ('block_50'): SHELL4" in w for w in volume.warnings)
    np.testing.assert_allclose(read_exodus(path).point_fields["temp"], field_x2y(points))
    info = core_info(volume)
    assert info["inverted_cells"] == 0 and info["flat_cells"] == 0
    assert read_volume(path).n_cells == 4


def test_exodus_higher_order_blocks_reduced_to_corners(tmp_path):
    corners = SHAPES["HEXA_8"]
    edges = [(0, 1), (1, 2), (2, 3), (3, 0), (0, 4), (1, 5), (2, 6), (3, 7), (4, 5), (5, 6), (6, 7), (7, 4)]
    points = np.vstack([corners, [(corners[a] + corners[b]) / 2 for a, b in edges]])
    path = tmp_path / "hex20.e"
    with netCDF4.Dataset(path, "w", format="NETCDF3_64BIT_OFFSET") as f:
        f.createDimension("num_nodes", len(points))
        f.createDimension("num_el_blk", 1)
        f.createDimension("num_el_in_blk1", 1)
        f.createDimension("num_nod_per_el1", 20)
        for axis, name in enumerate(("coordx", "coordy", "coordz")):
            f.createVariable(name, "f4", ("num_nodes",))[:] = points[:, axis]
        f.createVariable("eb_prop1", "i4", ("num_el_blk",))[:] = [7]
        connect = f.createVariable("connect1", "i4", ("num_el_in_blk1", "num_nod_per_el1"))
        connect.elem_type = "HEX20"
        connect[:] = np.arange(1, 21)[None, :]
    assert exodus_time_steps(path) == []
    volume = read_exodus(path)
    np.testing.assert_array_equal(volume.cells, [np.arange(8)])
    assert any("1 HEX20 elements reduced to their 8 corners" in w for w in volume.warnings)


@pytest.mark.parametrize("file_format", ["NETCDF4", "NETCDF3_CLASSIC"])
def test_exodus_bad_input_names_the_file_and_what_is_wrong(tmp_path, file_format):
    good = tmp_path / "good.exo"
    write_exodus(good, file_format)
    cut = tmp_path / "cut.exo"
    cut.write_bytes(good.read_bytes()[: good.stat().st_size * 2 // 3])
    with pytest.raises(ReaderError, match=r"cut\.exo.*truncated"):
        read_exodus(cut, step=2)
    with pytest.raises(ReaderError, match=r"good\.exo: no time step 3; the file has 3 \(0 to 2\)"):
        read_exodus(good, step=3)
    write_exodus(tmp_path / "flat.exo", file_format, drop={"coordz"})
    with pytest.raises(ReaderError, match=r"flat\.exo: a 2-D mesh"):
        read_exodus(tmp_path / "flat.exo")
    write_exodus(tmp_path / "lost.exo", file_format, drop={"vals_elem_var1eb3"})
    with pytest.raises(ReaderError, match=r"lost\.exo: element variable 'stress' has no values on element block 30"):
        read_exodus(tmp_path / "lost.exo")
    bad = tmp_path / "bad.exo"
    write_exodus(bad, file_format)
    with netCDF4.Dataset(bad, "a") as f:
        f["connect2"][0, 3] = 999
    with pytest.raises(ReaderError, match=r"bad\.exo: element block 20 \('block_20'\) element 1 refers to node 999"):
        read_exodus(bad)
    junk = tmp_path / "junk.e"
    junk.write_bytes(b"\x00" * 64)
    with pytest.raises(ReaderError, match=r"junk\.e: not an Exodus II file"):
        read_volume(junk)


def test_cgns_bad_fields_and_polyhedra_name_zone_solution_and_field(tmp_path):
    short = tmp_path / "short_field.cgns"
    with cgns_file(short) as root:
        zone = unstructured_zone(base_node(root), "Zone", CUBE, 1)
        section(zone, "Hex", "HEXA_8", 1, np.arange(1, 9), 1)
        solution(zone, "Cells", "CellCenter", {"p": [1.0, 2.0]})
    with pytest.raises(
        ReaderError,
        match=r"short_field\.cgns.*zone 'Zone', solution 'Cells': field 'p' has 2 values, "
        r"the zone has 1 cells",
    ):
        read_cgns(short)
    points, cells = cells_apart(["TETRA_4"])
    faces, cell_faces = ngon_nface(cells)
    cell_faces[0][2] = 17
    dangling = tmp_path / "dangling.cgns"
    write_ngon(dangling, points, faces, cell_faces)
    with pytest.raises(
        ReaderError, match=r"dangling\.cgns.*section 'Cells'.*cell 5 refers to face 17, which no NGON_n"
    ):
        read_cgns(dangling)
    hex_points, hex_cells = cells_apart(["HEXA_8"])
    faces, cell_faces = ngon_nface(hex_cells)
    faces[1] = np.array([0, 1, 6, 4]) + 1  # a side across the diagonal 1-6: six quads, no hexahedron
    unclosed = tmp_path / "unclosed.cgns"
    write_ngon(unclosed, hex_points, faces, cell_faces)
    with pytest.raises(
        ReaderError, match=r"unclosed\.cgns.*cell 7 has the faces of a hexahedron, but they do not close"
    ):
        read_cgns(unclosed)
    entries, offsets = mixed_connectivity(cells)
    entries[0] = 99
    unknown = tmp_path / "unknown_type.cgns"
    with cgns_file(unknown) as root:
        zone = unstructured_zone(base_node(root), "Zone", points, 1)
        section(zone, "All", "MIXED", 1, entries, 1, offsets)
    with pytest.raises(ReaderError, match=r"unknown_type\.cgns.*section 'All'.*element 1 has unknown element type 99"):
        read_cgns(unknown)


# --- the classic netCDF reader against netCDF4's own reading ----------------------------------


@pytest.mark.parametrize("file_format", ["NETCDF3_CLASSIC", "NETCDF3_64BIT_OFFSET", "NETCDF3_64BIT_DATA"])
def test_netcdf_classic_reads_what_netcdf4_wrote(tmp_path, file_format):
    """Record variables whose slabs need padding (3 int16 = 6 bytes), several record variables
    interleaved, bytes and doubles, text and numeric attributes."""
    from volume_data.readers.netcdf_classic import NetCDFClassic

    path = tmp_path / "data.nc"
    rng = np.random.default_rng(3)
    with netCDF4.Dataset(path, "w", format=file_format) as f:
        f.createDimension("t", None)
        f.createDimension("three", 3)
        f.createDimension("five", 5)
        f.note = "global text"
        f.weights = np.array([1.5, 2.5])
        shorts = f.createVariable("shorts", "i2", ("t", "three"))
        shorts.units = "counts"
        floats = f.createVariable("floats", "f4", ("t",))
        f.createVariable("bytes", "i1", ("five",))[:] = np.arange(-2, 3)
        f.createVariable("grid", "f8", ("five", "three"))[:] = rng.random((5, 3))
        for r in range(4):
            shorts[r] = rng.integers(-1000, 1000, 3)
            floats[r] = rng.random()
    with netCDF4.Dataset(path) as expected, NetCDFClassic(path) as mine:
        assert mine.version == {"NETCDF3_CLASSIC": 1, "NETCDF3_64BIT_OFFSET": 2, "NETCDF3_64BIT_DATA": 5}[file_format]
        assert mine.dimensions == {"t": 4, "three": 3, "five": 5}
        assert mine.attributes["note"] == "global text"
        np.testing.assert_array_equal(mine.attributes["weights"], [1.5, 2.5])
        assert mine.variables["shorts"].attributes == {"units": "counts"}
        for name in ("shorts", "floats", "bytes", "grid"):
            np.testing.assert_array_equal(mine.read(name), expected[name][:], err_msg=name)


def test_cgns_linked_grid_in_another_file(tmp_path):
    """A zone's GridCoordinates kept in a grid file, as CGNS link nodes (type LK) point to it:
    the HDF5 external link " link" beside the target's " file" and " path"."""
    grid = tmp_path / "grid.cgns"
    with cgns_file(grid) as root:
        unstructured_zone(base_node(root), "Zone", CUBE, 1)
    path = tmp_path / "solution.cgns"
    with cgns_file(path) as root:
        zone = node(base_node(root), "Zone", "Zone_t", np.array([[8], [1], [0]], dtype=np.int64))
        node(zone, "ZoneType", "ZoneType_t", "Unstructured")
        link = zone.create_group("GridCoordinates")
        for key, value in (("name", "GridCoordinates"), ("label", ""), ("type", "LK")):
            link.attrs.create(key, np.bytes_(value), dtype="S33")
        link.create_dataset(" file", data=np.frombuffer(b"grid.cgns", dtype=np.int8))
        link.create_dataset(" path", data=np.frombuffer(b"/Base/Zone/GridCoordinates", dtype=np.int8))
        link[" link"] = h5py.ExternalLink("grid.cgns", "/Base/Zone/GridCoordinates")
        section(zone, "Hex", "HEXA_8", 1, np.arange(1, 9), 1)
        solution(zone, "FlowSolution", None, {"f": field_x2y(CUBE)})
    volume = read_cgns(path)
    np.testing.assert_array_equal(volume.points, CUBE)
    np.testing.assert_array_equal(volume.point_fields["f"], field_x2y(CUBE))
    grid.unlink()
    with pytest.raises(
        ReaderError,
        match=r"solution\.cgns: node 'GridCoordinates' links to '/Base/Zone/GridCoordinates'"
        r" in grid\.cgns, which cannot be opened",
    ):
        read_cgns(path)


@pytest.mark.parametrize("kind", ["cgns", "NETCDF4", "NETCDF3_CLASSIC"])
def test_damaged_files_fail_with_reader_errors_only(tmp_path, kind):
    """Cut at 25 places and with 8 bytes overwritten 25 times, a file reads or fails with a
    ReaderError naming it; never another exception (h5py's checksum errors included)."""
    path = tmp_path / ("good.cgns" if kind == "cgns" else "good.exo")
    if kind == "cgns":
        write_tets_and_hexes(path)
        read = read_cgns
    else:
        write_exodus(path, kind)
        read = functools.partial(read_exodus, step=2)
    data = np.frombuffer(path.read_bytes(), dtype=np.uint8)
    rng = np.random.default_rng(7)
    damaged = [data[:cut] for cut in np.linspace(0, len(data) - 1, 25).astype(int)]
    for _ in range(25):
        flipped = data.copy()
        flipped[rng.integers(0, len(data), 8)] = rng.integers(0, 256, 8)
        damaged.append(flipped)
    for i, content in enumerate(damaged):
        bad = tmp_path / f"damaged{i}{path.suffix}"
        bad.write_bytes(content.tobytes())
        try:
            read(bad)
        except ReaderError as error:
            assert str(bad) in str(error)


def test_cgns_structured_rind_planes_cut_off(tmp_path):
    """Rind_t [i below, i above, j below, j above, k below, k above]: ghost layers stored around
    the grid's arrays, here one i layer on each side and one k layer above."""
    dims = (4, 3, 2)
    path = tmp_path / "rind.cgns"
    with cgns_file(path) as root:
        zone, xyz = structured_zone(base_node(root), "Block", dims)
        inner = field_x2y(xyz.reshape(-1, 3)).reshape(xyz.shape[:3])
        padded = np.full((2 + 1, 3, 4 + 2), -99.0)
        padded[:2, :, 1:5] = inner
        flow = solution(zone, "Nodes", "Vertex", {"f": padded})
        node(flow, "Rind", "Rind_t", np.array([1, 1, 0, 0, 0, 1], dtype=np.int32))
    volume = read_cgns(path)
    np.testing.assert_array_equal(volume.point_fields["f"], inner.ravel())


# --- what a file is, by its content --------------------------------------------------------


@pytest.mark.parametrize("suffix", [".g", ".gen", ".e", ".exo", ".ex2"])
@pytest.mark.parametrize("file_format", ["NETCDF4", "NETCDF3_CLASSIC", "NETCDF3_64BIT_DATA"])
def test_genesis_and_exodus_read_by_content_whatever_the_suffix(tmp_path, suffix, file_format):
    """A Genesis mesh (`.g`, `.gen`: an Exodus file of the mesh alone) goes to the Exodus
    reader; `.g` is also PLOT3D's grid suffix, and a netCDF file is never a PLOT3D grid."""
    path = tmp_path / f"mesh{suffix}"
    points, _cells = write_exodus(path, file_format)
    volume = read_volume(path)
    assert volume.cell_counts() == {"tetrahedra": 1, "hexahedra": 1, "wedges": 1, "pyramids": 1}
    np.testing.assert_array_equal(volume.points, points)
    assert time_steps(path) == TIMES, "its time steps are frames, as any Exodus file's"


def test_a_plot3d_g_grid_still_goes_to_the_plot3d_reader(tmp_path):
    dims = (3, 2, 2)
    points = np.stack(np.meshgrid(np.arange(3.0), np.arange(2.0), np.arange(2.0), indexing="ij"), -1)
    points = points.transpose(2, 1, 0, 3).reshape(-1, 3)  # i fastest, as PLOT3D stores them
    path = tmp_path / "wing.g"
    path.write_bytes(np.array(dims, ">i4").tobytes() + points.T.astype(">f4").tobytes())
    volume = read_volume(path)
    assert volume.cell_counts() == {"hexahedra": 2}
    np.testing.assert_array_equal(volume.points, points)


def test_a_g_file_neither_plot3d_nor_netcdf_is_a_plot3d_error(tmp_path):
    path = tmp_path / "junk.g"
    path.write_bytes(b"CDF\x07" + bytes(60))  # "CDF" with no netCDF version after it
    with pytest.raises(ReaderError, match=r"junk\.g"):
        read_volume(path)


# CGNS 3.0's ElementType_t codes (cgnslib.h of 3.0: PYRA_13 was 13, so the types after it
# were one higher than today's up to MIXED, 21; PYRA_13 is 21 since 3.1).
CGNS_30_CODE = {
    "TETRA_4": 10,
    "PYRA_5": 12,
    "PYRA_13": 13,
    "PYRA_14": 14,
    "PENTA_6": 15,
    "HEXA_8": 18,
    "HEXA_20": 19,
    "MIXED": 21,
}


def write_cgns_version(path, version, code, connectivity, count, points):
    with cgns_file(path, version) as root:
        zone = unstructured_zone(base_node(root), "Zone", points, count)
        elements = node(zone, "Cells", "Elements_t", np.array([code, 0], dtype=np.int32))
        node(elements, "ElementRange", "IndexRange_t", np.array([1, count], dtype=np.int64))
        node(elements, "ElementConnectivity", "DataArray_t", np.asarray(connectivity, dtype=np.int64).ravel())


@pytest.mark.parametrize("version", [3.0, 3.04])
def test_cgns_30_element_codes_read_as_the_cgns_library_reads_them(tmp_path, version):
    """A HEXA_8 section of a CGNS 3.0 file carries code 18 (today's HEXA_20): the CGNS
    library renumbers it (cgi_read_section), so the file holds one hexahedron."""
    path = tmp_path / "v30.cgns"
    write_cgns_version(path, version, CGNS_30_CODE["HEXA_8"], np.arange(1, 9), 1, CUBE)
    volume = read_cgns(path)
    assert volume.cell_counts() == {"hexahedra": 1}
    np.testing.assert_array_equal(volume.cells[0], np.arange(8))
    # The same bytes in a 3.1 file are a HEXA_20 section, 12 vertices short.
    write_cgns_version(path, 3.1, CGNS_30_CODE["HEXA_8"], np.arange(1, 9), 1, CUBE)
    with pytest.raises(ReaderError, match=r"8 entries, 1 HEXA_20 elements need 20"):
        read_cgns(path)


def test_cgns_30_mixed_section_codes_renumbered(tmp_path):
    """A 3.0 MIXED section (code 21) of a wedge (15), a hexahedron (18) and a PYRA_13 (13,
    today's 21) reads as the three kinds, each on points of its own."""
    points, cells = cells_apart(["PENTA_6", "HEXA_8", "PYRA_5"])
    pyramid_13 = np.concatenate([cells[2][1] + 1, np.full(8, cells[2][1][0] + 1)])  # corners first, then mid-edges
    connectivity = np.concatenate(
        [
            [CGNS_30_CODE["PENTA_6"]],
            cells[0][1] + 1,
            [CGNS_30_CODE["HEXA_8"]],
            cells[1][1] + 1,
            [CGNS_30_CODE["PYRA_13"]],
            pyramid_13,
        ]
    )
    path = tmp_path / "mixed30.cgns"
    write_cgns_version(path, 3.0, CGNS_30_CODE["MIXED"], connectivity, 3, points)
    volume = read_cgns(path)
    assert volume.cell_counts() == {"wedges": 1, "hexahedra": 1, "pyramids": 1}
    assert any("1 PYRA_13 elements reduced to their corner vertices" in w for w in volume.warnings)
    assert core_info(volume)["inverted_cells"] == 0


@pytest.mark.parametrize("what", [b"@(#)", b"    ", b"\0\0\0\0", b"#ADF"])
def test_cgns_adf_file_recognised_by_its_header_whatever_its_first_bytes(tmp_path, what):
    """The CGNS library knows ADF by "ADF Database Version" after the "what" string's
    first four bytes (cgio_check_file), not by "@(#)"."""
    path = tmp_path / "old.cgns"
    path.write_bytes(what + b"ADF Database Version A02011>" + b"AdF0" + bytes(600))
    with pytest.raises(ReaderError, match=r"old\.cgns.*older ADF format.*adf2hdf old\.cgns"):
        read_volume(path)
