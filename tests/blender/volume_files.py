"""Volume files the Blender tests write with meshio (the readers' own input format)."""

import re
from pathlib import Path

import numpy as np

meshio = __import__("pytest").importorskip("meshio")


def grid_points(n, low=-1.0, high=1.0):
    """Points of an n x n x n grid of hexahedra over [low, high]^3, i fastest."""
    axis = np.linspace(low, high, n + 1)
    z, y, x = np.meshgrid(axis, axis, axis, indexing="ij")
    return np.column_stack([x.ravel(), y.ravel(), z.ravel()])


def grid_hexes(n):
    """VTK-ordered hexahedra of `grid_points(n)`."""
    m = n + 1
    k, j, i = np.meshgrid(np.arange(n), np.arange(n), np.arange(n), indexing="ij")
    first = (i + m * (j + m * k)).ravel()
    corners = [0, 1, 1 + m, m, m * m, 1 + m * m, 1 + m + m * m, m + m * m]
    return first[:, None] + np.array(corners)[None, :]


def write_cube(path, n=3, value=0.5):
    """The cube [-1, 1]^3 of n^3 hexahedra: constant point field "density", cell field "radius"."""
    points = grid_points(n)
    hexes = grid_hexes(n)
    radius = np.linalg.norm(points[hexes].mean(axis=1), axis=1)
    meshio.write(str(path), meshio.Mesh(
        points, [("hexahedron", hexes)],
        point_data={"density": np.full(len(points), value)},
        cell_data={"radius": [radius]},
    ))
    return str(path)


def hex_to_tets(hexes):
    """Six tetrahedra per hexahedron around its 0-6 diagonal (positively oriented)."""
    split = [(0, 1, 2, 6), (0, 2, 3, 6), (0, 3, 7, 6), (0, 7, 4, 6), (0, 4, 5, 6), (0, 5, 1, 6)]
    return np.concatenate([hexes[:, list(t)] for t in split])


def write_tets(path, n=2):
    points = grid_points(n)
    tets = hex_to_tets(grid_hexes(n))
    meshio.write(str(path), meshio.Mesh(
        points, [("tetra", tets)],
        point_data={"temperature": points[:, 0] * 10.0, "velocity": points * 2.0},
        cell_data={"pressure": [np.arange(len(tets), dtype=float)]},
    ))
    return str(path)


def write_wedges_and_pyramids(path):
    """A mixed mesh: a wedge on top of a pyramid, sharing the pyramid's base quad."""
    points = np.array([
        [0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0],  # base quad of the pyramid and wedge
        [0.5, 0.5, -1],                               # pyramid apex below
        [0, 0, 1], [1, 0, 1],                         # wedge ridge
    ], dtype=float)
    # Wedge 0,3,5 / 1,2,6 shares the quad 0,1,2,3 with the pyramid.
    wedge = np.array([[0, 3, 5, 1, 2, 6]])
    pyramid = np.array([[0, 1, 2, 3, 4]])
    meshio.write(str(path), meshio.Mesh(
        points, [("wedge", wedge), ("pyramid", pyramid)],
        point_data={"height": points[:, 2]},
    ))
    return str(path)


def write_surface_only(path):
    points = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], dtype=float)
    meshio.write(str(path), meshio.Mesh(points, [("triangle", np.array([[0, 1, 2]]))]))
    return str(path)


def write_bad_cells(path):
    """A tetrahedral mesh whose second cell names a point that does not exist."""
    points = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=float)
    tets = np.array([[0, 1, 2, 3], [0, 1, 2, 9]])
    meshio.write(str(path), meshio.Mesh(points, [("tetra", tets)], point_data={"density": np.ones(4)}))
    return str(path)


# --- bad input (tests/test_bad_input.py and the Blender bad-input tests) ----------------------

def write_png(path):
    """A real 1x1 PNG image, for a picture saved (or renamed) with a mesh's extension."""
    import struct
    import zlib

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    header = struct.pack(">IIBBBBB", 1, 1, 8, 2, 0, 0, 0)  # 1x1, 8-bit RGB
    pixels = zlib.compress(b"\x00\xff\x00\x00")  # filter byte, one red pixel
    Path(path).write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", pixels) + chunk(b"IEND", b""))
    return str(path)


def write_garbage(path, size=2000, seed=1):
    """Random bytes: a binary file of some other kind."""
    Path(path).write_bytes(np.random.default_rng(seed).integers(0, 256, size, dtype=np.uint8).tobytes())
    return str(path)


def write_truncated(path, complete_path, fraction):
    """The first `fraction` of the bytes of `complete_path`: a copy or download cut short."""
    data = Path(complete_path).read_bytes()
    Path(path).write_bytes(data[:int(len(data) * fraction)])
    return str(path)


def shorten_ascii_vtu_field(path, name, keep):
    """Edit an ASCII .vtu in place so that its DataArray `name` holds only its first `keep`
    values: an array shorter than the points (or cells) it belongs to."""
    path = Path(path)
    text = path.read_text()
    pattern = re.compile(r'(<DataArray[^>]*Name="%s"[^>]*>)(.*?)(</DataArray>)' % re.escape(name), re.DOTALL)
    match = pattern.search(text)
    assert match, f"no DataArray {name!r} in {path}"
    values = match.group(2).split()[:keep]
    path.write_text(text[:match.start(2)] + "\n" + "\n".join(values) + "\n" + text[match.end(2):])
    return str(path)


def write_short_field(path, n=3):
    """The cube of `write_cube` as ASCII .vtu whose point field "density" is 5 values short."""
    write_cube(path, n)
    mesh = meshio.read(str(path))
    meshio.write(str(path), mesh, binary=False)
    return shorten_ascii_vtu_field(path, "density", len(mesh.points) - 5)


def write_half_nan_cube(path, n=4, value=0.5):
    """The cube [-1, 1]^3 of n^3 hexahedra with one cell field, "density": `value` where
    x < 0, NaN where x > 0 (n even), so that half of the cube renders transparent."""
    points = grid_points(n)
    hexes = grid_hexes(n)
    density = np.where(points[hexes].mean(axis=1)[:, 0] < 0.0, value, np.nan)
    meshio.write(str(path), meshio.Mesh(points, [("hexahedron", hexes)], cell_data={"density": [density]}))
    return str(path)
