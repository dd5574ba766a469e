"""The reader's view culling (issue 28): `cellcast_core.read_vtk(path, views=...)` drops, as it
reads, the cells no view reaches (the build's rule: `Mesh(views=...)`) and the points no kept
cell uses; the mesh built of it for the views (with `whole=`) is the one built of the whole
file for them, bit for bit in every render. Files written by VTK's own writers in every form:
legacy ASCII and binary, XML ascii, inline binary, appended raw and base64, each compressor,
and parallel pieces."""

from __future__ import annotations

import re

import numpy as np
import pytest

from fixtures import meshgen
from fixtures.cameras import look_at
from fixtures.vtk_writers import write_legacy, write_xml
from tests.test_view_culling import colour_tf, same_images
from volume_data.readers import read_vtk_file

vtk = pytest.importorskip("vtk", reason="the vtk module writes the files these tests read")
cc = pytest.importorskip("cellcast_core", reason="cellcast_core (the compiled core) is not installed")
from vtk.util.numpy_support import numpy_to_vtk  # noqa: E402


def block_grid(kind="five", n=6, triangle=False, float32=False):
    """An `n`-cube block of warped cells (tetrahedra, or the four kinds of `meshgen.mixed`) as a
    vtkUnstructuredGrid with point and cell arrays: each item's index ("pid", "cid"), a
    smooth field, a vector and an integer array; with `triangle`, a triangle on the first
    cell's corner ends the cells (not a volume cell: the data layer drops it); with `float32`
    the points, the smooth field and the vector stored as Float32."""
    real = np.float32 if float32 else np.float64
    if kind == "mixed":
        points, conn, types, offsets, _ = meshgen.mixed()
    else:
        points, cells, _ = meshgen.block(n, kind)
        points = points + 0.03 * np.sin(3.0 * points[:, [1, 2, 0]])
        types = np.full(len(cells), vtk.VTK_TETRA)
        conn, offsets = cells.ravel(), np.arange(len(cells) + 1) * 4
    if triangle:
        types = np.append(types, vtk.VTK_TRIANGLE)
        conn, offsets = np.append(conn, conn[:3]), np.append(offsets, offsets[-1] + 3)
    grid = vtk.vtkUnstructuredGrid()
    vtk_points = vtk.vtkPoints()
    vtk_points.SetData(numpy_to_vtk(np.ascontiguousarray(points, dtype=real), deep=True))
    grid.SetPoints(vtk_points)
    for c, t in enumerate(types):
        ids = conn[offsets[c] : offsets[c + 1]]
        grid.InsertNextCell(int(t), len(ids), [int(i) for i in ids])
    n, m = len(points), len(types)
    for data, arrays in (
        (
            grid.GetPointData(),
            {
                "pid": np.arange(n, dtype=np.float64),
                "T": meshgen.smooth_field(points).astype(real),
                "vel": (points[:, ::-1] * 2.0).astype(real),
            },
        ),
        (grid.GetCellData(), {"cid": np.arange(m, dtype=np.int32), "rho": np.linspace(0.0, 1.0, m) ** 2}),
    ):
        for name, values in arrays.items():
            a = numpy_to_vtk(np.ascontiguousarray(values), deep=True)
            a.SetName(name)
            data.AddArray(a)
    return grid


def close_up(points):
    """A perspective camera close above one part of the block: it sees some of the cells."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    centre, size = (lo + hi) / 2, float(np.max(hi - lo))
    eye = centre + np.array([0.2, 0.3, 1.2]) * size
    target = centre + np.array([0.25, 0.2, 0.0]) * size
    return cc.Camera(look_at(eye, target), "perspective", 24, 20, (-0.15, 0.15, -0.125, 0.125))


def mesh_of(read, views, field, whole=None):
    """The Mesh of a read_vtk dict for `views`, rendering point field "T" or cell field "rho"."""
    scalars = (
        {"point_scalars": read["point_data"]["T"]} if field == "point" else {"cell_scalars": read["cell_data"]["rho"]}
    )
    return cc.Mesh(
        read["points"], read["connectivity"], read["types"], read["offsets"], **scalars, views=views, whole=whole
    )


def assert_culled_read_is_the_whole_read_culled(path):
    """The culled read holds the cells the build keeps of the whole read, in order, with their
    points (in order), every array of theirs, and the file's size; its meshes render the view
    as the whole file's do."""
    whole = cc.read_vtk(str(path))
    cam = close_up(whole["points"])
    culled = cc.read_vtk(str(path), views=[cam])
    assert whole["whole"] is None
    n_cells = len(whole["types"])
    assert culled["whole"]["cells"] == n_cells
    assert np.array_equal(culled["whole"]["bounds"], [whole["points"].min(axis=0), whole["points"].max(axis=0)])
    # The cells kept, by the index array the file carries, matched in order to the whole
    # read's (a parallel writer's pieces may each hold a copy of a cell); their points.
    cids = whole["cell_data"]["cid"].astype(np.int64)
    if len(np.unique(cids)) == len(cids):
        where = np.empty(n_cells, dtype=np.int64)
        where[cids] = np.arange(n_cells)
        cells = where[culled["cell_data"]["cid"].astype(np.int64)]
    else:
        cells, at = [], 0
        for cid in culled["cell_data"]["cid"]:
            at += int(np.argmax(cids[at:] == cid))
            cells.append(at)
            at += 1
        cells = np.array(cells, dtype=np.int64)
    kept = cc.Mesh(whole["points"], whole["connectivity"], whole["types"], whole["offsets"], views=[cam])
    assert 0 < len(cells) == kept.info()["cells"] < n_cells, "the view keeps some of the cells, not all"
    assert np.array_equal(whole["cell_data"]["cid"][cells], culled["cell_data"]["cid"]), "kept cells in order"
    starts, ends = whole["offsets"][cells], whole["offsets"][cells + 1]
    vertices = np.concatenate([whole["connectivity"][a:b] for a, b in zip(starts, ends)])
    points = np.unique(vertices)
    assert np.array_equal(points[culled["connectivity"]], vertices)
    assert np.array_equal(np.diff(culled["offsets"]), ends - starts) and culled["offsets"][0] == 0
    assert np.array_equal(culled["types"], whole["types"][cells])
    assert np.array_equal(culled["points"], whole["points"][points])
    for where, ids in (("point_data", points), ("cell_data", cells)):
        assert culled[where].keys() == whole[where].keys()
        for name, values in whole[where].items():
            assert np.array_equal(culled[where][name], values[ids]), (where, name)
    for field in ("point", "cell"):
        tf = colour_tf({"T": whole["point_data"]["T"]} if field == "point" else {"rho": whole["cell_data"]["rho"]})
        a = mesh_of(whole, [cam], field)
        b = mesh_of(culled, [cam], field, whole=culled["whole"])
        assert a.info()["cells"] == b.info()["cells"] and b.info()["cells_given"] == n_cells
        for method in ("eme", "me", "zsweep"):
            assert same_images(cc.render(a, cam, tf, method=method), cc.render(b, cam, tf, method=method)), (
                field,
                method,
            )
    return culled


XML_FORMS = [
    ("ascii", "none", False),
    ("binary", "none", False),
    ("binary", "zlib", False),
    ("appended", "none", False),
    ("appended", "zlib", False),
    ("appended", "lz4", False),
    ("appended", "lzma", False),
    ("appended", "none", True),
    ("appended", "zlib", True),
]


@pytest.mark.parametrize("mode, compressor, encode", XML_FORMS, ids=["-".join(map(str, f)) for f in XML_FORMS])
def test_vtu_in_every_form_reads_culled_as_it_builds_culled(tmp_path, mode, compressor, encode):
    assert_culled_read_is_the_whole_read_culled(
        write_xml(tmp_path / "block.vtu", block_grid(), mode, compressor, 32, encode)
    )


@pytest.mark.parametrize("mode, encode", [("appended", False), ("binary", False)])
def test_cells_over_several_chunks_read_culled(tmp_path, mode, encode):
    """320,000 tetrahedra, more than one chunk of cells (2^18) and many of the writer's
    compressed blocks (32 KiB each): chunks start and end inside blocks."""
    path = write_xml(tmp_path / "big.vtu", block_grid(n=40), mode, "zlib", 64, encode)
    culled = assert_culled_read_is_the_whole_read_culled(path)
    assert culled["whole"]["cells"] == 320_000


def test_float32_file_read_culled_in_its_types(tmp_path):
    """A file of Float32 points and fields over several chunks: the culled read holds and gives
    them as float32 (not the whole file's points in float64, issue 28), its cells as uint32,
    equal to the whole read culled; the meshes render alike."""
    path = write_xml(tmp_path / "f32.vtu", block_grid(n=40, float32=True), "appended", "zlib", 64, False)
    culled = assert_culled_read_is_the_whole_read_culled(path)
    assert culled["points"].dtype == culled["point_data"]["T"].dtype == culled["point_data"]["vel"].dtype == np.float32
    assert culled["point_data"]["pid"].dtype == np.float64 and culled["connectivity"].dtype == np.uint32


def test_mixed_cells_big_endian_read_culled(tmp_path):
    path = write_xml(tmp_path / "mixed.vtu", block_grid("mixed"), "appended", "zlib", 64, False, big_endian=True)
    assert_culled_read_is_the_whole_read_culled(path)


LEGACY_FORMS = [(binary, version) for binary in (False, True) for version in (None, 42)]
LEGACY_IDS = [f"{'binary' if b else 'ascii'}-{'5.1' if v is None else '4.2'}" for b, v in LEGACY_FORMS]


@pytest.mark.parametrize("binary, version", LEGACY_FORMS, ids=LEGACY_IDS)
def test_legacy_file_reads_culled_as_it_builds_culled(tmp_path, binary, version):
    """Version 5.1's OFFSETS/CONNECTIVITY and 4.2's classic cell list `n i_1 .. i_n`."""
    assert_culled_read_is_the_whole_read_culled(write_legacy(tmp_path / "block.vtk", block_grid(), binary, version))


@pytest.mark.parametrize("binary, version", [(True, 42), (False, None)], ids=["binary-4.2", "ascii-5.1"])
def test_legacy_cells_over_several_chunks_read_culled(tmp_path, binary, version):
    """320,000 tetrahedra, more than one chunk of cells (2^18), and a classic cell list longer
    than one piece of its values (2^20): chunks and pieces end inside cells."""
    path = write_legacy(tmp_path / "big.vtk", block_grid(n=40), binary, version)
    assert assert_culled_read_is_the_whole_read_culled(path)["whole"]["cells"] == 320_000


@pytest.mark.parametrize("binary", [False, True], ids=["ascii", "binary"])
def test_legacy_mixed_cells_read_culled(tmp_path, binary):
    """The four cell kinds: cells of 4, 5, 6 and 8 vertices in one list."""
    assert_culled_read_is_the_whole_read_culled(write_legacy(tmp_path / "mixed.vtk", block_grid("mixed"), binary, 42))


def reordered(path, order):
    """The legacy file at `path` with its sections (each from its keyword line to the next
    section's) put in `order` after the header; VTK's reader reads the keywords in any order."""
    data = path.read_bytes()
    starts = {}
    for keyword in order:
        marker = b"\n" + keyword.encode() + b" "
        assert data.count(marker) == 1, keyword
        starts[keyword] = data.index(marker) + 1
    bounds = sorted(starts.values()) + [len(data)]
    sections = {k: data[s : bounds[bounds.index(s) + 1]] for k, s in starts.items()}
    path.write_bytes(data[: bounds[0]] + b"".join(sections[k] for k in order))
    return path


@pytest.mark.parametrize("binary", [False, True], ids=["ascii", "binary"])
def test_legacy_sections_in_another_order_read_culled(tmp_path, binary):
    """CELLS before POINTS, CELL_DATA before POINT_DATA: the whole read is the file's as VTK
    wrote it, and the culled read is it culled."""
    path = write_legacy(tmp_path / "block.vtk", block_grid(), binary)
    written = cc.read_vtk(str(path))
    reordered(path, ["CELLS", "CELL_TYPES", "POINTS", "CELL_DATA", "POINT_DATA"])
    reader = vtk.vtkUnstructuredGridReader()
    reader.SetFileName(str(path))
    reader.Update()
    grid = reader.GetOutput()
    assert grid.GetNumberOfCells() == len(written["types"]) and grid.GetCellData().HasArray("rho")
    assert grid.GetPointData().HasArray("T")
    read = cc.read_vtk(str(path))
    for key in ("points", "connectivity", "offsets", "types"):
        assert np.array_equal(read[key], written[key]), key
    for where in ("point_data", "cell_data"):
        assert read[where].keys() == written[where].keys()
        assert all(np.array_equal(read[where][k], written[where][k]) for k in read[where]), where
    assert_culled_read_is_the_whole_read_culled(path)


def legacy_ascii_lines(tmp_path, version=42):
    """An ASCII legacy block file's lines, and the camera the tests below cull it for."""
    path = write_legacy(tmp_path / "bad.vtk", block_grid(), False, version)
    return path, path.read_text().split("\n"), close_up(cc.read_vtk(str(path))["points"])


def test_legacy_culled_read_names_a_vertex_beyond_the_points(tmp_path):
    path, lines, cam = legacy_ascii_lines(tmp_path)
    at = next(i for i, line in enumerate(lines) if line.startswith("CELLS")) + 2  # cell 1's line
    lines[at] = "4 0 1 99999 3"
    path.write_text("\n".join(lines))
    with pytest.raises(ValueError, match=r"bad\.vtk.*cell 1 refers to vertex 99999, but the file has \d+ points"):
        cc.read_vtk(str(path), views=[cam])


def same_error(path, cam):
    """The whole read's error and the culled read's: the same message, naming the file."""
    messages = []
    for views in (None, [cam]):
        with pytest.raises(ValueError) as error:
            cc.read_vtk(str(path), views=views)
        messages.append(str(error.value))
    assert messages[0] == messages[1] and path.name in messages[0]
    return messages[0]


@pytest.mark.parametrize("version", [42, None], ids=["4.2", "5.1"])
def test_legacy_culled_read_of_a_truncated_cells_section_names_it(tmp_path, version):
    """Cut inside CELLS, a cell list that says a cell has more points than it holds, a cell
    type that is no byte: the culled read gives the whole read's error, naming the file and
    the cell or value."""
    path, lines, cam = legacy_ascii_lines(tmp_path, version)
    cells = next(i for i, line in enumerate(lines) if line.startswith("CELLS"))
    path.write_text("\n".join(lines[: cells + 40]))
    assert "truncated" in same_error(path, cam)
    if version == 42:
        broken = list(lines)
        broken[cells + 3] = "9 0 1 2 3"  # cell 2's 9 points run into the cells after it
        path.write_text("\n".join(broken))
        assert "CELLS (at byte " in same_error(path, cam) and "the cell list ends at cell 1079 of 1080" in same_error(
            path, cam
        )
        broken = list(lines)
        broken[cells + 1080] = "9 0 1 2 3"  # the last cell's
        path.write_text("\n".join(broken))
        assert "cell 1079 says it has 9 points, the cell list has 4 more entries" in same_error(path, cam)
    types = next(i for i, line in enumerate(lines) if line.startswith("CELL_TYPES"))
    broken = list(lines)
    broken[types + 1] = "300"
    path.write_text("\n".join(broken))
    assert re.search(
        r'the cell types \(at byte \d+\): value 0 \("300"\) is not one of the integers', same_error(path, cam)
    )


def test_parallel_pieces_read_culled_as_they_build_culled(tmp_path):
    """Each piece file culled as it is read, then joined: the whole file's points and cells
    kept in the whole file's order, its size the pieces' together."""
    path = write_xml(tmp_path / "block.pvtu", block_grid(), "appended", "zlib", 64, False, pieces=3)
    assert len(list(tmp_path.glob("block_*.vtu"))) == 3
    assert_culled_read_is_the_whole_read_culled(path)


def test_structured_grids_are_read_whole_for_the_build_to_cull(tmp_path):
    """A structured grid's cells are implicit (the file holds no cell arrays): read whole."""
    grid = vtk.vtkImageData()
    grid.SetDimensions(5, 4, 3)
    path = write_xml(tmp_path / "image.vti", grid)
    points = cc.read_vtk(str(path))["points"]
    culled = cc.read_vtk(str(path), views=[close_up(points)])
    assert culled["whole"] is None and culled["dims"] == (5, 4, 3) and np.array_equal(culled["points"], points)


def test_culled_read_names_a_vertex_beyond_the_points(tmp_path):
    path = write_xml(tmp_path / "block.vtu", block_grid(), "ascii", "none", 32, False)
    text = path.read_text()
    head, _, tail = text.partition('Name="connectivity"')
    body, close, rest = tail.partition("</DataArray>")
    words = body.split(">", 1)
    numbers = words[1].split()
    numbers[5] = "99999"
    path.write_text(head + 'Name="connectivity"' + words[0] + ">" + " ".join(numbers) + close + rest)
    points = cc.read_vtk(str(path))["points"]
    with pytest.raises(ValueError, match=r"block\.vtu.*cell 1 refers to vertex 99999, but the file has \d+ points"):
        cc.read_vtk(str(path), views=[close_up(points)])


def test_a_whole_that_does_not_hold_the_mesh_is_refused(tmp_path):
    read = cc.read_vtk(str(write_xml(tmp_path / "block.vtu", block_grid())))
    args = (read["points"], read["connectivity"], read["types"], read["offsets"])
    with pytest.raises(ValueError, match="does not hold the mesh"):
        cc.Mesh(*args, whole={"cells": 3, "bounds": ((0, 0, 0), (1, 1, 1))})
    with pytest.raises(ValueError, match="whole must be read_vtk"):
        cc.Mesh(*args, whole={"cells": 3})


def test_a_volume_read_culled_builds_the_whole_files_mesh(tmp_path):
    """read_vtk_file(views=...): the VolumeData of the kept volume cells, whose `whole` counts
    the volume cells of the whole file by the data layer's own rule (not its triangle); the
    mesh of it renders the view as the whole volume's mesh does."""
    path = write_xml(tmp_path / "block.vtu", block_grid(triangle=True))
    whole = read_vtk_file(path)
    cam = close_up(whole.points)
    culled = read_vtk_file(path, views=[cam])
    assert whole.whole is None and culled.whole["cells"] == whole.n_cells == 1080
    assert culled.n_cells < whole.n_cells
    meshes = [
        cc.Mesh(
            v.points, v.cells, v.cell_types, v.offsets, point_scalars=v.point_fields["T"], views=[cam], whole=v.whole
        )
        for v in (whole, culled)
    ]
    assert meshes[0].info()["cells"] == meshes[1].info()["cells"] == culled.n_cells
    tf = colour_tf({"T": whole.point_fields["T"]})
    for method in ("eme", "zsweep"):
        assert same_images(*(cc.render(m, cam, tf, method=method) for m in meshes)), method


def test_a_volume_out_of_view_or_with_ghost_cells_is_read_whole(tmp_path):
    """A view that sees none of the cells, or a file with ghost cells (which of those left
    out were ghosts is not known): read whole."""
    grid = block_grid()
    path = write_xml(tmp_path / "block.vtu", grid)
    away = cc.Camera(look_at((50.0, 50.0, 50.0), (100.0, 100.0, 100.0)), "perspective", 8, 8, (-0.1, 0.1, -0.1, 0.1))
    assert read_vtk_file(path, views=[away]).whole is None
    ghost = np.zeros(grid.GetNumberOfCells(), dtype=np.uint8)
    ghost[0] = vtk.vtkDataSetAttributes.DUPLICATECELL
    a = numpy_to_vtk(ghost, deep=True)
    a.SetName(vtk.vtkDataSetAttributes.GhostArrayName())
    grid.GetCellData().AddArray(a)
    path = write_xml(tmp_path / "ghosts.vtu", grid)
    volume = read_vtk_file(path, views=[close_up(read_vtk_file(path).points)])
    assert volume.whole is None and volume.n_cells == 1079
