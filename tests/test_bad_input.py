"""Bad input through the readers, format by format.

Every format the readers take (VTK's and meshio's, Silva's .off, PLOT3D grid and solution
files, CGNS, Exodus II in netCDF-4 and classic files, a ParaView .pvd) is
written small and good, then damaged: cut short at many points, bytes overwritten, deleted
or inserted, replaced by a file of another kind, written with no volume cells, with a
field of the wrong length, with cells naming points that do not exist, with coordinates
that are not numbers. Each must end in a `ReaderError` that names the file (and the cell
or field at fault where there is one); no other exception, and no hang: every read runs
under a time limit. A mesh that does read must be one the core accepts, or refuses with
its own ValueError.

NaN and infinite scalars are not errors: they are read, counted in the reader's warnings
and by the core (`Mesh.info()["nonfinite_scalars"]`), and render transparent: a field that
is NaN over a region gives the image of the mesh without that region.
"""

from __future__ import annotations

import contextlib
import dataclasses
import re
import signal
from pathlib import Path
from typing import Callable

import meshio
import numpy as np
import pytest

import cellcast_core as cc
from fixtures import meshgen
from fixtures.cameras import axis_view
from fixtures.exodus_files import write_exodus
from fixtures.volume_files import shorten_ascii_vtu_field, write_garbage, write_png
from volume_data import ReaderError, VolumeData, read_volume
from volume_data.readers.plot3d import PLOT3D_EXTENSIONS

REPO = Path(__file__).resolve().parents[1]

# Bad files make meshio warn (overflow, empty input): expected here.
pytestmark = pytest.mark.filterwarnings("ignore:::meshio")

# A read that takes longer than this on files of a few hundred bytes has hung.
READ_TIME_LIMIT_S = 10

# Two tetrahedra sharing a face, with a point field "T" and a cell field "p". The values are
# integers, so a file cut inside its last number cannot change the number (4.0 -> 4.).
POINTS = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1]])
TETS = np.array([[0, 1, 2, 3], [1, 2, 3, 4]])
POINT_FIELD = np.arange(5.0)
CELL_FIELD = np.array([1.0, 2.0])


def two_tets(point_field=POINT_FIELD, cell_field=CELL_FIELD, points=POINTS, cells=TETS, cell_type="tetra"):
    return meshio.Mesh(points, [(cell_type, cells)], point_data={"T": point_field}, cell_data={"p": [cell_field]})


class Hang(BaseException):
    """Raised into a read that ran out of time; a BaseException, so that no reader's
    `except Exception` turns it into an ordinary error."""


@contextlib.contextmanager
def time_limit(seconds=READ_TIME_LIMIT_S):
    def stop(signum, frame):
        raise Hang(f"the read did not end within {seconds} s")

    previous = signal.signal(signal.SIGALRM, stop)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


# ---------------------------------------------------------------- the formats


@dataclasses.dataclass
class Format:
    """How to write a good file of one format and read it back.

    `filename` is the file the defects are applied to; `write(path, mesh)` writes it (and
    its companion, for PLOT3D) from a meshio mesh; `read(path)` reads it back through
    `read_volume`. `ends_complete`: the format marks where it ends (an end tag, a count of
    what follows), so a file cut anywhere reads as an error or as the complete mesh; the
    others can be cut between two sections or lines into a valid shorter file, which must
    then hold the complete file's leading part unchanged.
    """

    filename: str
    write: Callable[[Path, meshio.Mesh], None]
    ends_complete: bool
    read: Callable[[Path], VolumeData] = read_volume
    fields: bool = True  # stores the mesh's fields
    surface: bool = True  # can be written with triangles only


def meshio_format(filename, ends_complete, fields=True, surface=True, **options):
    def write(path, mesh):
        if not fields:
            mesh = meshio.Mesh(mesh.points, mesh.cells)
        meshio.write(str(path), mesh, **options)

    return Format(filename, write, ends_complete, fields=fields, surface=surface)


def write_off(path, mesh):
    """Silva's tetrahedral .off: header, vertex lines with their scalar, tetrahedron lines."""
    points, tets = mesh.points, mesh.cells_dict["tetra"]
    lines = [f"{len(points)} {len(tets)}"]
    lines += [f"{x!r} {y!r} {z!r} {s!r}" for (x, y, z), s in zip(points.tolist(), mesh.point_data["T"].tolist())]
    lines += [" ".join(map(str, t)) for t in tets.tolist()]
    Path(path).write_text("\n".join(lines) + "\n")


# A PLOT3D grid of 3 x 2 x 2 points (2 hexahedra) with its solution; its "T" is the density.
PLOT3D_DIMS = (3, 2, 2)


def plot3d_pair(path, density=None, dims=PLOT3D_DIMS):
    """Big-endian float32 grid (.xyz) and solution (.q) files next to each other."""
    n = int(np.prod(dims))
    k, j, i = np.meshgrid(*(np.arange(d, dtype=float) for d in dims[::-1]), indexing="ij")
    header = np.array(dims, dtype=">i4").tobytes()
    grid = header + np.stack([i.ravel(), j.ravel(), k.ravel()]).astype(">f4").tobytes()
    density = np.arange(1.0, n + 1.0) if density is None else density
    q = np.vstack([density, np.ones((3, n)), np.full(n, 7.0)])
    solution = header + np.array([0.5, 0.0, 1e6, 0.0], dtype=">f4").tobytes() + q.astype(">f4").tobytes()
    path = Path(path)
    path.with_suffix(".xyz").write_bytes(grid)
    path.with_suffix(".q").write_bytes(solution)


def write_plot3d(path, mesh):
    """The PLOT3D pair; a NaN in the mesh's "T" puts NaN densities into the solution."""
    density = None
    if not np.isfinite(mesh.point_data["T"]).all():
        density = np.arange(1.0, 13.0)
        density[[1, 4]] = [np.nan, np.inf]
    plot3d_pair(path, density)


def read_plot3d_by_grid(path):
    return read_volume(path, q_path=path.with_suffix(".q"))


def read_plot3d_by_solution(path):
    return read_volume(path.with_suffix(".xyz"), q_path=path)


def write_cgns(path, mesh):
    """An HDF5 CGNS file (h5py, by the SIDS-to-HDF5 mapping): one zone of TETRA_4, "T" at the vertices."""
    from fixtures.cgns_files import base_node, cgns_file, section, solution, unstructured_zone

    tets = mesh.cells_dict["tetra"]
    with cgns_file(path) as root:
        zone = unstructured_zone(base_node(root), "Zone", mesh.points, len(tets))
        section(zone, "Tets", "TETRA_4", 1, tets + 1, len(tets))
        solution(zone, "Nodes", None, {"T": mesh.point_data["T"]})


def exodus_format(filename, file_format):
    """Exodus II by netCDF4 in `file_format`: one TETRA block, nodal "T" and element "p", one time step."""

    def write(path, mesh):
        blocks = [(1, "TETRA", mesh.cells_dict["tetra"])]
        write_exodus(
            path,
            mesh.points,
            blocks,
            file_format=file_format,
            nodal={"T": lambda t: mesh.point_data["T"]},
            element={"p": {0: lambda t: mesh.cell_data["p"][0]}},
        )

    return Format(filename, write, True, surface=False)


def write_pvd(path, mesh):
    """A ParaView .pvd of one time step, its piece a .vtu beside it (the damage is the .pvd's)."""
    piece = Path(path).with_name("piece.vtu")
    meshio.write(str(piece), mesh)
    Path(path).write_text(
        '<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n  <Collection>\n'
        '    <DataSet timestep="0" part="0" file="piece.vtu"/>\n  </Collection>\n</VTKFile>\n'
    )


FORMATS = {
    "vtu": meshio_format("mesh.vtu", True),
    "vtu-ascii": meshio_format("mesh.vtu", True, binary=False),
    "vtk": meshio_format("mesh.vtk", False),
    "vtk-ascii": meshio_format("mesh.vtk", False, binary=False),
    "gmsh22": meshio_format("mesh.msh", False, file_format="gmsh22", binary=True),
    "gmsh41": meshio_format("mesh.msh", False, file_format="gmsh", binary=True),
    # meshio's ASCII Gmsh writer prints numpy 2 scalars as "np.float64(0.0)": no fields.
    "gmsh41-ascii": meshio_format("mesh.msh", False, fields=False, file_format="gmsh", binary=False),
    "abaqus": meshio_format("mesh.inp", False, fields=False),
    "medit": meshio_format("mesh.mesh", True, fields=False),
    "medit-binary": meshio_format("mesh.meshb", True, fields=False),
    "nastran": meshio_format("mesh.bdf", True, fields=False),
    "flac3d": meshio_format("mesh.f3grid", False, fields=False, surface=False),
    "tecplot": meshio_format("mesh.dat", True),
    "su2": meshio_format("mesh.su2", True, fields=False, surface=False),
    # meshio's ASCII UGRID writer has the numpy 2 problem too; the binary one is fine.
    "ugrid": meshio_format("mesh.b8.ugrid", True, fields=False),
    "off": Format("mesh.off", write_off, True, surface=False),
    "plot3d-grid": Format("mesh.xyz", write_plot3d, True, read=read_plot3d_by_grid, surface=False),
    "plot3d-solution": Format("mesh.q", write_plot3d, True, read=read_plot3d_by_solution, surface=False),
    "cgns": Format("mesh.cgns", write_cgns, True, surface=False),
    "exodus-netcdf4": exodus_format("mesh.e", "NETCDF4"),
    "exodus-classic": exodus_format("mesh.exo", "NETCDF3_64BIT_OFFSET"),
    # Genesis meshes: `.g` is PLOT3D's grid suffix too, told apart by the netCDF signature.
    "genesis-g": exodus_format("mesh.g", "NETCDF3_CLASSIC"),
    "genesis-gen": exodus_format("mesh.gen", "NETCDF4"),
    "pvd": Format("mesh.pvd", write_pvd, True, surface=False),
}
ALL_FORMATS = pytest.mark.parametrize("name", sorted(FORMATS))


def written(tmp_path, name, mesh=None):
    """(the format, the path of its file) written from `mesh` (default: the two tets)."""
    spec = FORMATS[name]
    path = tmp_path / spec.filename
    spec.write(path, two_tets() if mesh is None else mesh)
    return spec, path


def outcome(spec, path):
    """What reading `path` gives: the VolumeData or the ReaderError. Any other exception,
    or a read that does not end, fails the test."""
    with time_limit():
        try:
            return spec.read(path)
        except ReaderError as error:
            return error


def assert_refused(spec, path, *problem):
    """The read ends in a ReaderError naming the file and, where given, the problem."""
    found = outcome(spec, path)
    assert isinstance(found, ReaderError), f"{path.name} was read: {found}"
    message = str(found)
    assert path.name in message, message
    for pattern in problem:
        assert re.search(pattern, message), f"{pattern!r} not in {message!r}"
    return message


def core_accepts_or_refuses(volume):
    """A mesh that was read builds in the core or gets the core's ValueError."""
    field = volume.field_names[0] if volume.field_names else None
    try:
        cc.Mesh(**volume.core_mesh_args(field), flat_cells="keep")
    except ValueError:
        pass


def is_leading_part(partial, full):
    """Whether `partial` is what a file cut between two sections or lines keeps of `full`:
    all its points, its first cells, and some of its fields, every value unchanged."""
    k = partial.n_cells
    if not (np.array_equal(partial.points, full.points) and 0 < k <= full.n_cells):
        return False
    if not np.array_equal(partial.cells, full.cells[:k]):
        return False
    for fields, complete in ((partial.point_fields, full.point_fields), (partial.cell_fields, full.cell_fields)):
        for name, values in fields.items():
            expected = complete.get(name)
            if expected is None or not np.array_equal(values, expected[: len(values)], equal_nan=True):
                return False
    return True


def same_mesh(a, b):
    return is_leading_part(a, b) and a.n_cells == b.n_cells and a.field_names == b.field_names


# ---------------------------------------------------------------- damaged bytes


def cut_points(data):
    """Where to cut `data`: about 80 places through it, at and just after every line break
    (a file cut after a header line, a keyword or a short line), and every one of its last
    24 bytes (end tags, the last number)."""
    size = len(data)
    after_lines = {i + 1 + d for i, byte in enumerate(data) if byte == ord("\n") for d in (0, 1, 3)}
    cuts = set(range(0, size, max(1, size // 80))) | after_lines | set(range(max(0, size - 24), size))
    return sorted(c for c in cuts if c < size)


@ALL_FORMATS
def test_truncated_files_are_refused_or_keep_their_leading_part(tmp_path, name):
    spec, path = written(tmp_path, name)
    complete = outcome(spec, path)
    assert isinstance(complete, VolumeData), complete
    data = path.read_bytes()
    kept = []
    for cut in cut_points(data):
        path.write_bytes(data[:cut])
        found = outcome(spec, path)
        if isinstance(found, ReaderError):
            assert path.name in str(found), (cut, str(found))
        elif spec.ends_complete:
            assert same_mesh(found, complete), f"{name} cut at byte {cut} of {len(data)} read as another mesh"
        else:
            assert is_leading_part(found, complete), f"{name} cut at byte {cut} of {len(data)} changed the mesh"
            kept.append(cut)
    # The cuts were not all harmless: most fall inside the data and are refused.
    assert len(kept) < len(cut_points(data)) / 2


@pytest.mark.parametrize("name", ["gmsh22", "gmsh41"])
def test_gmsh_files_cut_inside_a_section_are_refused(tmp_path, name):
    """meshio reads Gmsh sections until the file ends: a cut inside the last section (or
    its end line) would silently drop it, here the cell field."""
    spec, path = written(tmp_path, name)
    data = path.read_bytes()
    last_section = data.rindex(b"$ElementData")
    for cut in (last_section + 20, len(data) - 6):  # in its data, in "$EndElementData"
        path.write_bytes(data[:cut])
        assert_refused(spec, path, "Gmsh file truncated")


def corrupted(data, seed):
    """`data` with a few bytes overwritten, a run deleted or a run inserted (by seed)."""
    rng = np.random.default_rng(seed)
    data = bytearray(data)
    at = int(rng.integers(0, len(data)))
    kind = seed % 4
    if kind == 0:  # random bytes
        for i in rng.integers(0, len(data), int(rng.integers(1, 5))):
            data[i] = int(rng.integers(0, 256))
    elif kind == 1:  # characters that keep a text file looking like numbers
        for i in rng.integers(0, len(data), int(rng.integers(1, 5))):
            data[i] = int(rng.choice(list(b"0123456789-.eE \n")))
    elif kind == 2:
        del data[at : at + int(rng.integers(1, 20))]
    else:
        data[at:at] = rng.integers(0, 256, int(rng.integers(1, 20)), dtype=np.uint8).tobytes()
    return bytes(data)


CORRUPTIONS_PER_FORMAT = 24


@ALL_FORMATS
def test_corrupt_bytes_end_in_an_error_or_a_mesh_the_core_takes(tmp_path, name):
    spec, path = written(tmp_path, name)
    data = path.read_bytes()
    refused = 0
    for seed in range(CORRUPTIONS_PER_FORMAT):
        path.write_bytes(corrupted(data, seed))
        found = outcome(spec, path)
        if isinstance(found, ReaderError):
            assert path.name in str(found), (seed, str(found))
            refused += 1
        else:
            core_accepts_or_refuses(found)  # a changed digit can make another valid mesh
    assert refused > 0


def every_extension():
    """Each file name ending the readers take: meshio's, PLOT3D's, .off."""
    return sorted(set(meshio.extension_to_filetypes) | set(PLOT3D_EXTENSIONS) | {".off"})


WRONG_CONTENTS = {
    "empty": lambda path: path.write_bytes(b""),
    "binary-garbage": write_garbage,
    "png": write_png,
    "text": lambda path: path.write_text("Dear reader,\nthis is a letter, not a mesh.\n"),
}


@pytest.mark.parametrize("content", sorted(WRONG_CONTENTS))
def test_files_of_another_kind_are_refused(tmp_path, content):
    """An empty file, binary garbage, a PNG or a text file under every extension."""
    for extension in every_extension():
        # One folder each: a PLOT3D solution would otherwise find another test's grid.
        path = tmp_path / extension.strip(".") / f"wrong{extension}"
        path.parent.mkdir()
        WRONG_CONTENTS[content](path)
        assert_refused(Format(path.name, None, True), path)


@pytest.mark.parametrize(
    "header, problem",
    [
        ("-1 2", "negative count"),
        ("5 0", "no volume cells"),
        ("99999999999 2", "expected 99999999999 vertex lines"),
        ("5.5 2", "first line must be"),
        ("nan 2", "first line must be"),
    ],
)
def test_off_headers_with_impossible_counts_are_refused(tmp_path, header, problem):
    spec, path = written(tmp_path, "off")
    path.write_text(header + "\n" + path.read_text().split("\n", 1)[1])
    assert_refused(spec, path, problem)


def test_a_missing_file_is_refused(tmp_path):
    for extension in every_extension():
        assert_refused(Format("", None, True), tmp_path / f"missing{extension}", "no such file")
    plot3d_pair(tmp_path / "grid")
    with pytest.raises(ReaderError, match=r"missing.q: cannot read PLOT3D file \(No such file"):
        read_volume(tmp_path / "grid.xyz", q_path=tmp_path / "missing.q")
    (tmp_path / "grid.xyz").unlink()  # the solution alone
    assert_refused(Format("", None, True), tmp_path / "grid.q", "no grid file found")


# ---------------------------------------------------------------- wrong content


@pytest.mark.parametrize("name", sorted(n for n, f in FORMATS.items() if f.surface))
def test_surface_only_meshes_are_refused(tmp_path, name):
    triangles = meshio.Mesh(POINTS, [("triangle", np.array([[0, 1, 2], [1, 2, 3]]))])
    spec, path = written(tmp_path, name, triangles)
    assert_refused(spec, path, "no volume cells", "triangle")


@pytest.mark.parametrize("extension", [".ply", ".stl", ".obj", ".wkt"])
def test_surface_formats_are_refused_unread_even_when_cut_short(tmp_path, extension):
    """meshio's PLY reader never returns from a truncated header, its WKT reader
    backtracks for ever on a truncated triangle list: these are refused unread."""
    path = tmp_path / f"surface{extension}"
    meshio.write(path, meshio.Mesh(POINTS, [("triangle", np.array([[0, 1, 2], [1, 2, 3]]))]))
    path.write_bytes(path.read_bytes()[:40])
    assert_refused(Format(path.name, None, True), path, "hold surfaces only, no volume cells")


def test_surface_only_off_and_flat_plot3d_are_refused(tmp_path):
    path = tmp_path / "surface.off"
    path.write_text("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")
    assert_refused(FORMATS["off"], path, "surface OFF file")
    plot3d_pair(tmp_path / "flat", dims=(3, 3, 1))
    assert_refused(FORMATS["plot3d-grid"], tmp_path / "flat.xyz", "no volume cells")


@ALL_FORMATS
def test_an_unknown_field_name_is_refused_naming_the_ones_there_are(tmp_path, name):
    spec, path = written(tmp_path, name)
    volume = outcome(spec, path)
    with pytest.raises(ReaderError, match="no field 'no_such_field'; available fields: ") as error:
        volume.field("no_such_field")
    assert path.name in str(error.value)
    for field in volume.field_names:
        assert field in str(error.value)


def test_fields_shorter_than_their_points_or_cells_are_refused(tmp_path):
    for name, field, keep in (("vtu-ascii", "T", 3), ("vtu-ascii", "p", 1)):
        spec, path = written(tmp_path, name)
        shorten_ascii_vtu_field(path, field, keep)
        assert_refused(spec, path, repr(field) + "|" + field)
    spec, path = written(tmp_path, "vtk-ascii")
    path.write_text(path.read_text().replace("T 1 5 double\n0.0 1.0 2.0 3.0 4.0", "T 1 3 double\n0.0 1.0 2.0"))
    assert_refused(spec, path, "T")
    # One vertex line without its scalar.
    spec, path = written(tmp_path, "off")
    lines = path.read_text().splitlines()
    lines[2] = " ".join(lines[2].split()[:3])
    path.write_text("\n".join(lines))
    assert_refused(spec, path, "vertex lines")
    # A solution for another grid, and one with fewer values than the grid's points.
    spec, path = written(tmp_path, "plot3d-solution")
    plot3d_pair(tmp_path / "other", dims=(3, 2, 3))
    with pytest.raises(ReaderError, match=r"other.q: solution dims \(3, 2, 3\) do not match the grid's \(3, 2, 2\)"):
        read_volume(tmp_path / "mesh.xyz", q_path=tmp_path / "other.q")
    path.write_bytes(path.read_bytes()[: 12 + 16 + 4 * 5 * 11])  # 11 of the 12 points' values
    assert_refused(spec, path, "truncated")
    # Whatever the reader: a field that does not fit its mesh never leaves it.
    with pytest.raises(ReaderError, match=r"made-up: point field 'T' has shape \(3,\), expected \(5,\)"):
        VolumeData(POINTS, TETS, None, None, {"T": np.zeros(3)}, {}, "made-up")


# Formats whose files store the vertex index as written (0- or 1-based), so that -1 or an
# index past the points reaches the reader.
INDEXED_FORMATS = ["medit", "medit-binary", "su2", "tecplot", "ugrid", "vtk", "vtk-ascii", "vtu", "vtu-ascii"]
# Formats that name nodes by number: an element naming an undefined node is meshio's error.
NUMBERED_NODE_FORMATS = ["abaqus", "nastran"]


@pytest.mark.parametrize("name", INDEXED_FORMATS + NUMBERED_NODE_FORMATS + ["gmsh22", "gmsh41", "off"])
@pytest.mark.parametrize("index", [9, -1])
def test_cells_naming_points_that_do_not_exist_are_refused(tmp_path, name, index):
    if index < 0 and name.startswith("gmsh"):
        pytest.skip("Gmsh numbers nodes from 1: node 0 wraps to the last node inside meshio")
    bad = TETS.copy()
    bad[1, 3] = index
    spec, path = written(tmp_path, name, two_tets(cells=bad))
    if name in INDEXED_FORMATS:
        assert_refused(spec, path, f"cell 1 refers to vertex {index}, but the file has 5 points")
    elif name in NUMBERED_NODE_FORMATS:
        assert_refused(spec, path, f"refers to {index + 1}, which the file does not define")
    elif name == "off":
        assert_refused(spec, path, f"tetrahedron 1 has vertex index {index}, out of range for 5 vertices")
    else:
        assert_refused(spec, path, f"index {index} is out of bounds")


@pytest.mark.parametrize("name", sorted(n for n in FORMATS if not n.startswith("plot3d")) + ["plot3d"])
def test_coordinates_that_are_not_numbers_are_refused(tmp_path, name):
    if name == "plot3d":
        plot3d_pair(tmp_path / "mesh")
        path = tmp_path / "mesh.xyz"
        data = bytearray(path.read_bytes())
        data[12 + 4 * 7 : 12 + 4 * 8] = np.array([np.nan], dtype=">f4").tobytes()  # x of point 7
        path.write_bytes(bytes(data))
        assert_refused(FORMATS["plot3d-grid"], path, "point 7 has a coordinate that is not finite")
        return
    points = POINTS.copy()
    points[4] = [np.inf, 1.0, np.nan]
    spec, path = written(tmp_path, name, two_tets(points=points))
    assert_refused(spec, path, "point 4 has a coordinate that is not finite")


# ---------------------------------------------------------------- NaN and infinite scalars

NONFINITE_POINT_FIELD = np.array([0.0, np.nan, 2.0, np.inf, -np.inf])
NONFINITE_CELL_FIELD = np.array([np.nan, 1.0])


@pytest.mark.parametrize("name", sorted(n for n, f in FORMATS.items() if f.fields))
def test_nonfinite_scalars_are_read_counted_and_reported(tmp_path, name):
    spec, path = written(tmp_path, name, two_tets(NONFINITE_POINT_FIELD, NONFINITE_CELL_FIELD))
    volume = outcome(spec, path)
    assert isinstance(volume, VolumeData), volume
    field = {"off": "scalar", "plot3d-grid": "density", "plot3d-solution": "density"}.get(name, "T")
    values, _ = volume.field(field)
    expected = 2 if name.startswith("plot3d") else 3  # the solution has one NaN and one inf density
    assert np.count_nonzero(~np.isfinite(values)) == expected
    assert any(
        re.search(rf"point field '{field}' has {expected} NaN or infinite values", w) for w in volume.warnings
    ), volume.warnings
    if "p" in volume.cell_fields:
        assert any("cell field 'p' has 1 NaN or infinite values of 2" in w for w in volume.warnings), volume.warnings
    mesh = cc.Mesh(**volume.core_mesh_args(field), flat_cells="keep")
    assert mesh.info()["nonfinite_scalars"] == expected


def test_values_beyond_float32_are_counted_as_the_core_stores_them(tmp_path):
    path = tmp_path / "huge.vtu"
    meshio.write(path, two_tets(np.array([0.0, 1e39, 2.0, 3.0, 4.0])))
    volume = read_volume(path)
    assert any("point field 'T' has 1 NaN or infinite values" in w for w in volume.warnings), volume.warnings
    assert cc.Mesh(**volume.core_mesh_args("T")).info()["nonfinite_scalars"] == 1


N = 4  # a 4^3 block of unit cubes


def render_image(path, field, integration):
    """(the core's image, the mesh's info) of the block's file seen from above along -z,
    with a transfer function whose colour and opacity vary with the scalar. The view's
    pixel centres avoid every grid and diagonal plane, so no ray runs along a face."""
    volume = read_volume(path)
    mesh = cc.Mesh(**volume.core_mesh_args(field))
    table = np.column_stack(
        [np.linspace(0.2, 1.0, 8), np.linspace(1.0, 0.2, 8), np.full(8, 0.5), np.linspace(0.2, 0.6, 8)]
    )
    size = 32
    camera = cc.Camera(
        axis_view(2, 1.0, 10.0, (N / 2, N / 2, N / 2)),
        "orthographic",
        size,
        size,
        (-N / 2 - 0.5, N / 2 + 0.5, -N / 2 - 0.37, N / 2 + 0.63),
    )
    result = cc.render(mesh, camera, cc.TransferFunction(table, (0.0, 2.0)), integration=integration)
    assert not result.failed.any()
    return result.rgba, mesh.info()


def write_block(path, cell_type, points, cells, kept, point_field, cell_field):
    """The `kept` cells of the block as .vtu with the point field "s" and the cell field "c"."""
    meshio.write(
        path,
        meshio.Mesh(
            points, [(cell_type, cells[kept])], point_data={"s": point_field}, cell_data={"c": [cell_field[kept]]}
        ),
    )
    return path


INTEGRATIONS = pytest.mark.parametrize("integration", ["average", "preintegrated", "exact"])


@INTEGRATIONS
def test_nan_cells_render_as_if_they_were_not_there(tmp_path, integration):
    points, hexes, boxes = meshgen.hexahedra(N)
    s = points[:, 0] / N + points[:, 1] / (2 * N)
    c = np.array([1.0 + i / N for i, j, k in boxes])
    region = np.array([i >= 2 and j < 3 for i, j, k in boxes])  # some whole columns of cells
    c_nan = np.where(region, np.nan, c)
    everything = np.ones(len(hexes), dtype=bool)
    with_nan = write_block(tmp_path / "nan.vtu", "hexahedron", points, hexes, everything, s, c_nan)
    without = write_block(tmp_path / "without.vtu", "hexahedron", points, hexes, ~region, s, c)
    rgba_nan, info = render_image(with_nan, "c", integration)
    rgba_without, _ = render_image(without, "c", integration)
    assert info["nonfinite_scalars"] == int(region.sum())
    alpha = rgba_without[..., 3]
    assert alpha.max() > 0.3 and (alpha == 0).mean() > 0.3, "the image shows both the volume and the gap"
    np.testing.assert_allclose(rgba_nan, rgba_without, atol=1e-6)


@pytest.mark.parametrize("integration", ["average", "preintegrated", "exact"])
def test_a_nan_point_makes_the_tetrahedra_around_it_transparent(tmp_path, integration):
    """Of a tetrahedron holding a NaN vertex, every ray crosses a face holding it, so the
    whole cell is transparent and the image is that of the mesh without those cells."""
    points, tets, _ = meshgen.tetrahedra(N, "six")
    s = points[:, 0] / N + points[:, 1] / (2 * N)
    c = np.ones(len(tets))
    everything = np.ones(len(tets), dtype=bool)
    top_middle = int(np.flatnonzero((points == [2, 2, N]).all(axis=1))[0])
    for nan_point in (0, top_middle):  # a corner of the block, a vertex in its top face
        s_nan = s.copy()
        s_nan[nan_point] = np.nan
        around = np.isin(tets, nan_point).any(axis=1)
        with_nan = write_block(tmp_path / f"nan{nan_point}.vtu", "tetra", points, tets, everything, s_nan, c)
        without = write_block(tmp_path / f"without{nan_point}.vtu", "tetra", points, tets, ~around, s, c)
        rgba_nan, info = render_image(with_nan, "s", integration)
        rgba_without, _ = render_image(without, "s", integration)
        assert info["nonfinite_scalars"] == 1
        assert not np.allclose(
            rgba_without,
            render_image(write_block(tmp_path / "all.vtu", "tetra", points, tets, everything, s, c), "s", integration)[
                0
            ],
        ), "the missing cells are in view"
        np.testing.assert_allclose(rgba_nan, rgba_without, atol=1e-6)
