"""VTK's own formats read by the core (cellcast_core.read_vtk, volume_data/readers/vtk_files.py).

Every file is written by VTK's own writers (the `vtk` module of the build environment) in
each of the forms they write, read back by VTK's own readers, and compared with what the
core reads: points, cells and every numeric array, value for value. The files of issue #16
that the meshio-based reader refused are among them.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from fixtures.vtk_writers import COMPRESSORS, write_legacy, write_xml
from volume_data import ReaderError, read_volume
from volume_data.readers import read_meshio

vtk = pytest.importorskip("vtk", reason="the vtk module writes the files these tests read")
cc = pytest.importorskip("cellcast_core", reason="cellcast_core (the compiled core) is not installed")
from vtk.util.numpy_support import numpy_to_vtk, vtk_to_numpy  # noqa: E402

# ---------------------------------------------------------------- datasets made with VTK

# One cell of each kind the core renders, a voxel, a quadratic tetra and a triangle, on
# VTK's own reference points (vtkCell parametric coordinates, positively oriented).
MIXED_POINTS = np.array(
    [
        [0, 0, 0],
        [1, 0, 0],
        [1, 1, 0],
        [0, 1, 0],
        [0, 0, 1],
        [1, 0, 1],
        [1, 1, 1],
        [0, 1, 1],  # hexahedron
        [2, 0, 0],
        [2, 1, 0],
        [3, 0, 0],
        [2, 0, 1],
        [2, 1, 1],
        [3, 0, 1],  # wedge
        [4, 0, 0],
        [5, 0, 0],
        [5, 1, 0],
        [4, 1, 0],
        [4.5, 0.5, 1],  # pyramid
        [6, 0, 0],
        [7, 0, 0],
        [6, 1, 0],
        [6, 0, 1],
    ],  # tetra
    dtype=float,
)
HEX = list(range(8))
WEDGE = [8, 9, 10, 11, 12, 13]  # (0, 1, 2) facing out, as vtkWedge defines it
PYRAMID = [14, 15, 16, 17, 18]
TETRA = [19, 20, 21, 22]
VOXEL = [0, 1, 3, 2, 4, 5, 7, 6]  # the hexahedron's corners in voxel order
QUADRATIC_TETRA = TETRA + [0, 1, 2, 3, 4, 5]  # mid-edge nodes: any points, they are dropped
TRIANGLE = [0, 1, 2]
MIXED_CELLS = [
    (vtk.VTK_HEXAHEDRON, HEX),
    (vtk.VTK_TRIANGLE, TRIANGLE),
    (vtk.VTK_WEDGE, WEDGE),
    (vtk.VTK_PYRAMID, PYRAMID),
    (vtk.VTK_TETRA, TETRA),
    (vtk.VTK_VOXEL, VOXEL),
    (vtk.VTK_QUADRATIC_TETRA, QUADRATIC_TETRA),
]


def array(values, name, vtk_type=None):
    values = np.ascontiguousarray(values)
    a = numpy_to_vtk(values, deep=True, array_type=vtk_type)
    a.SetName(name)
    return a


def string_array(name, n):
    a = vtk.vtkStringArray()
    a.SetName(name)
    for i in range(n):
        a.InsertNextValue(f"label {i}")
    return a


def bit_array(name, n):
    a = vtk.vtkBitArray()
    a.SetName(name)
    for i in range(n):
        a.InsertNextValue(i % 2)
    return a


def add_arrays(data, n_points, n_cells, non_numeric=True):
    """Point and cell arrays of several types and components, plus string and bit arrays."""
    pd, cd = data.GetPointData(), data.GetCellData()
    pd.AddArray(array(np.linspace(-1.5, 2.5, n_points).astype(np.float32), "T"))
    pd.AddArray(array(np.column_stack([np.arange(n_points) * 3.0, np.zeros(n_points), np.full(n_points, 4.0)]), "vel"))
    pd.AddArray(array(np.arange(n_points, dtype=np.int16) - 3, "i16"))
    pd.AddArray(array(np.tile(np.arange(9.0), (n_points, 1)), "stress"))
    cd.AddArray(array(np.arange(n_cells, dtype=np.int64) * 7 - 2, "mat"))
    cd.AddArray(array(np.arange(n_cells, dtype=np.uint8) + 250, "flag"))
    cd.AddArray(array(np.arange(n_cells, dtype=np.uint32) * 1000, "u32"))
    if non_numeric:
        data.GetFieldData().AddArray(string_array("FamilyNames", 3))
        data.GetFieldData().AddArray(array(np.array([0.25]), "TimeValue"))
        pd.AddArray(string_array("labels", n_points))
        pd.AddArray(bit_array("mask", n_points))
        cd.AddArray(bit_array("cell_mask", n_cells))


def mixed_grid(non_numeric=True):
    grid = vtk.vtkUnstructuredGrid()
    points = vtk.vtkPoints()
    points.SetData(array(MIXED_POINTS, "Points"))
    grid.SetPoints(points)
    for cell_type, ids in MIXED_CELLS:
        grid.InsertNextCell(cell_type, len(ids), ids)
    add_arrays(grid, len(MIXED_POINTS), len(MIXED_CELLS), non_numeric)
    return grid


def curved_points(dims):
    """A bent box of dims points, i fastest."""
    k, j, i = np.meshgrid(*(np.arange(d, dtype=float) for d in dims[::-1]), indexing="ij")
    x, y, z = i.ravel(), j.ravel(), k.ravel()
    return np.column_stack([x + 0.1 * y * y, y + 0.05 * z, z * (1 + 0.1 * x)])


def structured_grid(dims=(4, 3, 5)):
    grid = vtk.vtkStructuredGrid()
    grid.SetDimensions(*dims)
    points = vtk.vtkPoints()
    points.SetData(array(curved_points(dims), "Points"))
    grid.SetPoints(points)
    add_arrays(grid, grid.GetNumberOfPoints(), grid.GetNumberOfCells())
    return grid


def rectilinear_grid(dims=(4, 3, 5)):
    grid = vtk.vtkRectilinearGrid()
    grid.SetDimensions(*dims)
    grid.SetXCoordinates(array(np.cumsum(np.arange(1.0, dims[0] + 1)), "x"))
    grid.SetYCoordinates(array(np.linspace(-1, 1, dims[1]).astype(np.float32), "y"))
    grid.SetZCoordinates(array(np.arange(dims[2]) ** 1.5, "z"))
    add_arrays(grid, grid.GetNumberOfPoints(), grid.GetNumberOfCells())
    return grid


def image_data(dims=(4, 3, 5)):
    image = vtk.vtkImageData()
    image.SetExtent(1, dims[0], -1, dims[1] - 2, 0, dims[2] - 1)
    image.SetOrigin(0.5, -2.0, 1.0)
    image.SetSpacing(0.25, 1.5, 2.0)
    add_arrays(image, image.GetNumberOfPoints(), image.GetNumberOfCells())
    return image


# ---------------------------------------------------------------- writing and reading with VTK

XML_READERS = {
    ".vtu": vtk.vtkXMLUnstructuredGridReader,
    ".vts": vtk.vtkXMLStructuredGridReader,
    ".vtr": vtk.vtkXMLRectilinearGridReader,
    ".vti": vtk.vtkXMLImageDataReader,
    ".pvtu": vtk.vtkXMLPUnstructuredGridReader,
    ".pvts": vtk.vtkXMLPStructuredGridReader,
    ".pvtr": vtk.vtkXMLPRectilinearGridReader,
    ".pvti": vtk.vtkXMLPImageDataReader,
}


def vtk_read(path):
    """What VTK itself reads from `path`."""
    if path.suffix == ".vtk":
        reader = vtk.vtkDataSetReader()
        for what in ("Scalars", "Vectors", "Tensors", "Normals", "ColorScalars", "TCoords", "Fields"):
            getattr(reader, f"ReadAll{what}On")()
    else:
        reader = XML_READERS[path.suffix]()
    reader.SetFileName(str(path))
    reader.Update()
    return reader.GetOutput()


def stored_as(array) -> type:
    """The type the core returns a VTK data array's numbers in: float32 where the file stores
    them so (what the mesh adopts in place, issue 27), else float64."""
    return np.float32 if array.GetDataType() == vtk.VTK_FLOAT else np.float64


def numeric_arrays(attributes):
    """{name: array in the type the core returns (`stored_as`)} of VTK's numeric arrays
    (strings and bits are not fields)."""
    found = {}
    for i in range(attributes.GetNumberOfArrays()):
        a = attributes.GetAbstractArray(i)
        if isinstance(a, vtk.vtkDataArray) and not isinstance(a, vtk.vtkBitArray):
            values = vtk_to_numpy(a).astype(stored_as(a))
            found[a.GetName()] = (
                values.reshape(-1) if a.GetNumberOfComponents() == 1 else values.reshape(len(values), -1)
            )
    return found


def assert_reads_as_vtk_does(path):
    """The core's dict against VTK's own reading of the file; returns the dict."""
    ours = cc.read_vtk(str(path))
    theirs = vtk_read(path)
    n = theirs.GetNumberOfPoints()
    expected_points = np.array([theirs.GetPoint(i) for i in range(n)])
    np.testing.assert_array_equal(ours["points"], expected_points)
    if theirs.GetPoints() is not None:  # an image's and a rectilinear grid's points are computed: float64
        assert ours["points"].dtype == stored_as(theirs.GetPoints().GetData())
    if isinstance(theirs, vtk.vtkUnstructuredGrid):
        cells = theirs.GetCells()
        np.testing.assert_array_equal(ours["connectivity"], vtk_to_numpy(cells.GetConnectivityArray()))
        np.testing.assert_array_equal(ours["offsets"], vtk_to_numpy(cells.GetOffsetsArray()))
        np.testing.assert_array_equal(ours["types"], vtk_to_numpy(theirs.GetCellTypes()))
        # Every index fits uint32: the connectivity comes back so, whatever type the file stores it in.
        assert ours["types"].dtype == np.uint8 and ours["connectivity"].dtype == np.uint32
    else:
        extent = theirs.GetExtent()
        assert ours["dims"] == tuple(extent[2 * a + 1] - extent[2 * a] + 1 for a in range(3))
    for kind, attributes in (("point_data", theirs.GetPointData()), ("cell_data", theirs.GetCellData())):
        expected = numeric_arrays(attributes)
        assert list(ours[kind]) == list(expected), kind
        for name, values in expected.items():
            np.testing.assert_array_equal(ours[kind][name], values, err_msg=f"{kind} {name}", strict=True)
    return ours


# ---------------------------------------------------------------- XML files


XML_FORMS = [("ascii", "none", False)] + [
    (mode, compressor, encode)
    for mode, compressor, encode in itertools.product(("binary", "appended"), COMPRESSORS, (False, True))
    if mode == "appended" or not encode
]


@pytest.mark.parametrize("big_endian", [False, True], ids=["little", "big"])
@pytest.mark.parametrize("header", [32, 64])
@pytest.mark.parametrize("mode, compressor, encode", XML_FORMS, ids=["-".join(map(str, f)) for f in XML_FORMS])
def test_vtu_in_every_form_vtk_writes(tmp_path, mode, compressor, encode, header, big_endian):
    path = write_xml(tmp_path / "mixed.vtu", mixed_grid(), mode, compressor, header, encode, big_endian)
    ours = assert_reads_as_vtk_does(path)
    assert ours["points"].shape == (len(MIXED_POINTS), 3)
    assert any('"labels"' in n and "strings" in n for n in ours["notes"]), ours["notes"]
    assert any('"mask"' in n and "bits" in n for n in ours["notes"]), ours["notes"]
    assert any('"FamilyNames"' in n for n in ours["notes"]), ours["notes"]


@pytest.mark.parametrize("suffix, make", [(".vts", structured_grid), (".vtr", rectilinear_grid), (".vti", image_data)])
@pytest.mark.parametrize(
    "mode, compressor, encode",
    [("ascii", "none", False), ("binary", "lz4", False), ("appended", "zlib", False), ("appended", "lzma", True)],
)
def test_structured_xml_files(tmp_path, suffix, make, mode, compressor, encode):
    path = write_xml(tmp_path / f"grid{suffix}", make(), mode, compressor, 32, encode)
    assert_reads_as_vtk_does(path)


@pytest.mark.parametrize(
    "suffix, make",
    [
        (".pvtu", lambda: mixed_grid(non_numeric=False)),
        (".pvts", structured_grid),
        (".pvtr", rectilinear_grid),
        (".pvti", image_data),
    ],
)
def test_parallel_xml_files_join_their_pieces(tmp_path, suffix, make):
    """VTK's parallel writers split the data into piece files; VTK's parallel readers
    join them into one dataset, and so does the core."""
    data = make()
    if suffix == ".pvtu":  # enough cells for several pieces
        data = vtk_read(write_xml(tmp_path / "big.vtu", data_with_cells(12)))
    path = write_xml(tmp_path / f"grid{suffix}", data, "appended", "zlib", 64, False, pieces=3)
    assert len(list(tmp_path.glob(f"grid_*.{suffix[2:]}"))) == 3
    assert_reads_as_vtk_does(path)


def data_with_cells(n):
    """A row of n unit hexahedra with point and cell arrays."""
    grid = vtk.vtkUnstructuredGrid()
    points = vtk.vtkPoints()
    points.SetData(array(curved_points((n + 1, 2, 2)), "Points"))
    grid.SetPoints(points)
    m = n + 1
    for i in range(n):
        grid.InsertNextCell(
            vtk.VTK_HEXAHEDRON, 8, [i, i + 1, i + 1 + m, i + m, i + 2 * m, i + 1 + 2 * m, i + 1 + 3 * m, i + 3 * m]
        )
    add_arrays(grid, grid.GetNumberOfPoints(), n, non_numeric=False)
    return grid


def test_ghost_cells_of_parallel_pieces_are_dropped(tmp_path):
    """A cell a parallel writer copied from another piece (vtkGhostType DUPLICATECELL)
    is there twice in the joined pieces: it is read once."""
    grid = data_with_cells(3)
    ghost = np.array([0, vtk.vtkDataSetAttributes.DUPLICATECELL, 0], dtype=np.uint8)
    grid.GetCellData().AddArray(array(ghost, vtk.vtkDataSetAttributes.GhostArrayName()))
    volume = read_volume(write_xml(tmp_path / "ghosts.vtu", grid))
    assert volume.n_cells == 2 and "vtkGhostType" not in volume.field_names
    np.testing.assert_array_equal(volume.cell_fields["mat"], [-2, 12])
    assert any("1 ghost cells" in w for w in volume.warnings), volume.warnings


def test_vtu_through_read_volume_keeps_the_volume_cells(tmp_path):
    path = write_xml(tmp_path / "mixed.vtu", mixed_grid())
    volume = read_volume(path)
    # The triangle dropped, the voxel a hexahedron, the quadratic tetra its corners.
    assert volume.cell_types.tolist() == [12, 13, 14, 10, 12, 10]
    cells = [volume.cells[a:b].tolist() for a, b in zip(volume.offsets[:-1], volume.offsets[1:])]
    assert cells == [HEX, WEDGE, PYRAMID, TETRA, HEX, TETRA]
    assert any("triangle" in w and "dropped" in w for w in volume.warnings), volume.warnings
    assert any("1 voxels read as hexahedra" in w for w in volume.warnings), volume.warnings
    assert any("1 quadratic tetra cells reduced to their 4 corner vertices" in w for w in volume.warnings), (
        volume.warnings
    )
    # Cell values of the kept cells only, vectors as magnitudes and components, the 9-component tensor skipped.
    np.testing.assert_array_equal(volume.cell_fields["mat"], np.array([0, 2, 3, 4, 5, 6]) * 7 - 2)
    np.testing.assert_allclose(volume.point_fields["vel_magnitude"], np.hypot(np.arange(len(MIXED_POINTS)) * 3.0, 4.0))
    assert "stress" not in volume.field_names and any("'stress' has 9 components" in w for w in volume.warnings)
    np.testing.assert_allclose(volume.point_fields["vel_x"], np.arange(len(MIXED_POINTS)) * 3.0)
    assert set(volume.field_names) == {"T", "vel_magnitude", "vel_x", "vel_y", "vel_z", "i16", "mat", "flag", "u32"}
    # VTK's orientation is the core's: no cell is inverted.
    info = cc.Mesh(**volume.core_mesh_args("T")).info()
    assert info["inverted_cells"] == 0 and info["cells_by_type"] == {
        "tetra": 2,
        "hexahedron": 2,
        "wedge": 1,
        "pyramid": 1,
    }


# ---------------------------------------------------------------- legacy files


@pytest.mark.parametrize("binary", [False, True], ids=["ascii", "binary"])
@pytest.mark.parametrize("version", [None, 42], ids=["5.1", "4.2"])
def test_legacy_unstructured_grid(tmp_path, binary, version):
    path = write_legacy(tmp_path / "mixed.vtk", mixed_grid(), binary, version)
    ours = assert_reads_as_vtk_does(path)
    assert any('"labels"' in n and "string" in n for n in ours["notes"]), ours["notes"]


@pytest.mark.parametrize("binary", [False, True], ids=["ascii", "binary"])
@pytest.mark.parametrize("make", [structured_grid, rectilinear_grid, image_data])
def test_legacy_structured_grids(tmp_path, make, binary):
    data = make()
    if isinstance(data, vtk.vtkImageData):  # the legacy format keeps no extent: start at 0
        data.SetExtent(0, 3, 0, 2, 0, 4)
    assert_reads_as_vtk_does(write_legacy(tmp_path / "grid.vtk", data, binary))


def test_structured_grid_becomes_hexahedra_or_tetrahedra(tmp_path):
    path = write_xml(tmp_path / "grid.vts", structured_grid((4, 3, 5)))
    hexes = read_volume(path)
    assert hexes.cells.shape == (3 * 2 * 4, 8)
    np.testing.assert_array_equal(hexes.points, curved_points((4, 3, 5)))
    np.testing.assert_array_equal(hexes.cell_fields["mat"], np.arange(24) * 7 - 2)
    tets = read_volume(path, tets=True)
    assert tets.cells.shape == (5 * 24, 4)
    np.testing.assert_array_equal(tets.cell_fields["mat"], np.repeat(np.arange(24) * 7 - 2, 5))
    assert cc.Mesh(**tets.core_mesh_args("T")).info()["inverted_cells"] == 0


# ---------------------------------------------------------------- the files of issue #16


def test_issue_16_string_array_in_field_data(tmp_path):
    """ParaView and VTK's CGNS reader put a vtkStringArray into FieldData."""
    grid = data_with_cells(2)
    grid.GetFieldData().AddArray(string_array("FamilyName", 1))
    volume = read_volume(write_xml(tmp_path / "cgns.vtu", grid, "appended", "zlib"))
    assert volume.n_cells == 2 and "T" in volume.point_fields
    assert any('field data array "FamilyName" holds strings' in w for w in volume.warnings), volume.warnings


def test_issue_16_bit_array_field(tmp_path):
    grid = data_with_cells(2)
    grid.GetCellData().AddArray(bit_array("selected", 2))
    volume = read_volume(write_xml(tmp_path / "bits.vtu", grid, "binary", "none"))
    assert "selected" not in volume.field_names
    assert any('cell array "selected" holds bits' in w for w in volume.warnings), volume.warnings


def test_issue_16_blank_line_after_the_legacy_title(tmp_path):
    """As in VTK's own example data: VTK reads it, so does the core."""
    path = write_legacy(tmp_path / "blank.vtk", data_with_cells(3), binary=False)
    lines = path.read_text().split("\n")
    path.write_text("\n".join(lines[:2] + ["", "  "] + lines[2:]))
    volume = read_volume(path)
    assert volume.n_cells == 3
    assert_reads_as_vtk_does(path)


# ---------------------------------------------------------------- the project's own data


@pytest.mark.parametrize("relative", ["real/fire_ug.vtu", "real/disk_out_ref.vtu", "paper/spx.vtk"])
def test_project_data_reads_as_meshio_reads_it(relative):
    from fixtures.data import data_file

    path = data_file(relative)
    ours, theirs = read_volume(path), read_meshio(path)
    np.testing.assert_array_equal(ours.points, theirs.points)
    np.testing.assert_array_equal(ours.cells, theirs.cells)
    assert ours.cell_types is None and theirs.cell_types is None
    assert ours.field_names == theirs.field_names
    for name in ours.field_names:
        np.testing.assert_array_equal(ours.field(name)[0], theirs.field(name)[0], err_msg=name)


# ---------------------------------------------------------------- bad files


def refused(path, *fragments):
    with pytest.raises(ReaderError) as error:
        read_volume(path)
    message = str(error.value)
    assert path.name in message, message
    for fragment in fragments:
        assert fragment in message, message
    return message


def test_truncated_files_are_refused_naming_the_file(tmp_path):
    """Cut anywhere, every form gives a ReaderError naming the file, or, where the cut
    falls between two whole sections (ASCII files, legacy ones), the mesh with the
    fields before the cut: never a crash or a wrong value."""
    sources = [
        write_xml(tmp_path / "raw.vtu", data_with_cells(3), "appended", "none"),
        write_xml(tmp_path / "zlib.vtu", data_with_cells(3), "appended", "zlib", encode=True),
        write_xml(tmp_path / "lz4.vtu", data_with_cells(3), "binary", "lz4"),
        write_xml(tmp_path / "ascii.vtu", data_with_cells(3), "ascii", "none"),
        write_legacy(tmp_path / "binary.vtk", data_with_cells(3), binary=True),
        write_legacy(tmp_path / "ascii.vtk", data_with_cells(3), binary=False),
    ]
    for source in sources:
        whole = read_volume(source)
        data = source.read_bytes()
        cut = tmp_path / f"cut{source.suffix}"
        refusals = 0
        for length in range(0, len(data) - 1, max(1, len(data) // 97)):
            cut.write_bytes(data[:length])
            try:
                volume = read_volume(cut)
            except ReaderError as error:
                assert "cut" in str(error)
                refusals += 1
                continue
            assert source.suffix == ".vtk", f"{source.name} cut at {length} was read"
            np.testing.assert_array_equal(volume.points, whole.points)
            np.testing.assert_array_equal(volume.cells, whole.cells)
            for name in volume.field_names:
                np.testing.assert_array_equal(volume.field(name)[0], whole.field(name)[0])
        assert refusals > 80, source.name


def test_corrupt_compressed_block_names_the_array(tmp_path):
    path = write_xml(tmp_path / "zlib.vtu", data_with_cells(3), "appended", "zlib")
    data = bytearray(path.read_bytes())
    start = data.index(b"_", data.index(b"<AppendedData")) + 1
    data[start + 40 : start + 60] = b"\xff" * 20  # inside the first array's compressed bytes
    path.write_bytes(bytes(data))
    refused(path, "DataArray", "zlib")


def test_xml_and_legacy_problems_are_named(tmp_path):
    path = tmp_path / "garbage.vtu"
    path.write_bytes(b"\x00\x01 not a VTK file")
    refused(path, "neither a legacy VTK file")
    path = tmp_path / "poly.vtk"
    path.write_text("# vtk DataFile Version 3.0\npoly\nASCII\nDATASET POLYDATA\nPOINTS 0 float\n")
    refused(path, "POLYDATA", "no volume cells")
    path = tmp_path / "word.vtk"
    path.write_text("# vtk DataFile Version 3.0\nt\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 1 float\n0 0 zero\n")
    refused(path, "the points", '"zero"')
    path = write_xml(tmp_path / "unknown.vtu", data_with_cells(1), "ascii", "none")
    path.write_text(path.read_text().replace('type="Float32"', 'type="Float128"', 1))
    refused(path, 'unknown data type "Float128"')
    path = write_xml(tmp_path / "short.vtu", data_with_cells(2), "ascii", "none")
    text = path.read_text()
    path.write_text(text.replace('NumberOfCells="2"', 'NumberOfCells="3"'))
    refused(path, "offsets", "2 values, expected 3")


def test_counts_beyond_memory_are_refused_before_allocating(tmp_path):
    """A header may announce anything; what would not fit the mesh's memory budget is an
    error, not an allocation that aborts Blender."""
    path = tmp_path / "huge.vtk"
    path.write_text(
        "# vtk DataFile Version 3.0\nt\nASCII\nDATASET STRUCTURED_POINTS\n"
        "DIMENSIONS 100000 100000 100000\nORIGIN 0 0 0\nSPACING 1 1 1\n"
    )
    refused(path, "more than the memory budget")
    path = write_xml(tmp_path / "huge.vtu", data_with_cells(2), "appended", "none", 64)
    data = path.read_bytes()
    start = data.index(b"_", data.index(b"<AppendedData")) + 1
    path.write_bytes(data[:start] + (2**62).to_bytes(8, "little") + data[start + 8 :])  # the first array's byte count
    refused(path, "truncated")


def test_vertex_indices_out_of_range_are_refused(tmp_path):
    path = write_xml(tmp_path / "bad.vtu", data_with_cells(2), "ascii", "none")
    text = path.read_text()
    start = text.index('Name="connectivity"')
    body = text.index(">", start) + 1
    first = text[body:].split()[0]
    path.write_text(text[:body] + text[body:].replace(first, "99", 1))
    refused(path, "cell 0 refers to vertex 99")


def test_parallel_pieces_a_packer_moved_are_read_where_their_folder_is_now(tmp_path):
    """The core opens a parallel file's pieces beside it; pieces moved elsewhere (a packer's
    `_outside_project/`) are read from the folder `piece_folders` names, through a copy of
    the parallel file naming them there; the parallel file itself is left as it was."""
    from volume_data.readers import files_read

    path = write_xml(tmp_path / "grid.pvts", structured_grid(), "appended", "zlib", 64, False, pieces=2)
    expected = read_volume(path)
    moved = tmp_path / "moved"
    moved.mkdir()
    for piece in tmp_path.glob("grid_*.vts"):
        piece.rename(moved / piece.name)
    original = path.read_bytes()
    with pytest.raises(ReaderError, match="grid_0.vts"):
        read_volume(path)
    volume = read_volume(path, piece_folders={".": str(moved)})
    assert np.array_equal(volume.points, expected.points) and np.array_equal(volume.cells, expected.cells)
    assert volume.point_fields.keys() == expected.point_fields.keys()
    assert all(np.array_equal(volume.point_fields[n], expected.point_fields[n]) for n in expected.point_fields)
    assert path.read_bytes() == original
    assert [p.name for p in files_read(path, piece_folders={".": str(moved)})[1:]] == ["grid_0.vts", "grid_1.vts"]
    assert {p.parent for p in files_read(path, piece_folders={".": str(moved)})[1:]} == {moved}


# ---------------------------------------------------------------- what the core adopts (issue #27)


def test_a_vtu_hands_the_core_uint32_cells_and_float32_scalars_it_adopts_in_place(tmp_path):
    """A .vtu as VTK's writer makes it (Int64 connectivity, a Float32 field, which the core's
    reader widens to float64) reaches the mesh as uint32 cells and float32 scalars, read in
    place (`info()["adopted"]`): no int64 or float64 copy lives beside them while the core
    builds. The values are the file's, and every pass renders bit for bit as from the
    int64/float64 arrays the add-on handed the core before (which it converted)."""
    from bench.culling_bench import top_view
    from bench.read_culling_bench import write_grid
    from bench.scene import semi_transparent_tf
    from fixtures.grids import delta_wing_standin

    path, lo, hi = write_grid(29, "none", tmp_path, np.float32)
    volume = read_volume(path)
    field = volume.point_fields["vorticity"]
    assert volume.n_cells == 5 * 28**3  # 109,760 tetrahedra
    assert volume.cells.dtype == np.uint32 and field.dtype == np.float32
    np.testing.assert_array_equal(field, delta_wing_standin((29,) * 3).point_fields["vorticity"].astype(np.float32))
    adopted = cc.Mesh(volume.points, volume.cells, point_scalars=field, flat_cells="keep")
    assert {"cells_vec", "scalars"} <= set(adopted.info()["adopted"])
    wide = cc.Mesh(
        volume.points.copy(), volume.cells.astype(np.int64), point_scalars=field.astype(np.float64), flat_cells="keep"
    )
    assert not {"cells_vec", "scalars"} & set(wide.info()["adopted"])
    camera, tf = top_view(lo, hi, 1.0), cc.TransferFunction(**semi_transparent_tf(volume.points, field))
    for method in ("eme", "me"):
        a, b = cc.render(adopted, camera, tf, method=method), cc.render(wide, camera, tf, method=method)
        assert (a.rgba[..., 3] > 0.05).mean() > 0.5, method  # the view sees the volume
        for x, y in [(a.rgba, b.rgba), (a.depth, b.depth), (a.cells, b.cells)]:
            assert np.array_equal(x, y), method
