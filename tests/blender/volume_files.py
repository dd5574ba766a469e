"""Volume files the Blender tests write with meshio (the readers' own input format)."""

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
