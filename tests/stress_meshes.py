"""Hostile meshes for the stress suite, built on meshgen's unit lattices.

Each generator returns the arrays the core's Mesh takes, plus what the analytic answer
needs: the unit boxes of a lattice mesh (for meshgen.box_chord) or the facet equations of
its convex outside (for `hull_chord`). Constant density makes every answer a chord length.
"""

import numpy as np
from scipy.spatial import ConvexHull, Delaunay

import meshgen


def hull_chord(origins, directions, equations):
    """Length of the rays origin + t*direction (t >= 0) inside the convex polytope
    {x : n.x + d <= 0 for every row (n, d) of `equations`} (scipy's ConvexHull
    equations, unit outward normals), in units of the direction's length times t."""
    origins = np.asarray(origins, dtype=np.float64)
    directions = np.asarray(directions, dtype=np.float64)
    normals, offsets = equations[:, :3], equations[:, 3]
    # Per facet: n.(o + t*d) + off <= 0  <=>  t*(n.d) <= -(n.o + off).
    slope = directions @ normals.T
    height = -(origins @ normals.T + offsets)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = height / slope
    # A ray parallel to a facet is on its inner side everywhere or nowhere.
    parallel = slope == 0
    enter = np.where(parallel, np.where(height >= 0, -np.inf, np.inf), np.where(slope < 0, t, -np.inf))
    leave = np.where(parallel, np.where(height >= 0, np.inf, -np.inf), np.where(slope > 0, t, np.inf))
    a = np.maximum(enter.max(axis=-1), 0.0)
    z = leave.min(axis=-1)
    return np.clip(z - a, 0.0, None) * np.linalg.norm(directions, axis=-1)


def box_equations(lo, hi):
    """ConvexHull-style equations of the axis-aligned box [lo, hi]."""
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    rows = []
    for axis in range(3):
        n = np.zeros(3)
        n[axis] = 1.0
        rows += [np.append(n, -hi[axis]), np.append(-n, lo[axis])]
    return np.array(rows)


def delaunay(points):
    """Delaunay tetrahedralization of `points`: (points, tets, hull equations). It fills
    the convex hull exactly, so the hull chord is the analytic answer."""
    points = np.asarray(points, dtype=np.float64)
    return points, Delaunay(points).simplices.astype(np.int64), ConvexHull(points).equations


def random_cloud(count, seed):
    """Points uniform in the unit cube: Delaunay makes slivers near the hull."""
    return np.random.default_rng(seed).uniform(0.0, 1.0, size=(count, 3))


def jittered_lattice(n, jitter, seed):
    """The (n+1)^3 lattice moved by up to `jitter`: nearly co-spherical groups of eight,
    so Delaunay makes near-flat slivers and near-coplanar faces everywhere."""
    return meshgen.lattice(n) + np.random.default_rng(seed).uniform(-jitter, jitter, size=((n + 1) ** 3, 3))


def rectilinear_points(xs, ys, zs):
    """The points of meshgen.lattice(n) moved so that lattice index i along x lies at
    xs[i] (and so on): meshgen's cells then make a rectilinear grid."""
    index = meshgen.lattice(len(xs) - 1).astype(np.int64)
    return np.column_stack([np.asarray(c, dtype=np.float64)[index[:, a]] for a, c in enumerate((xs, ys, zs))])


def graded_axis():
    """Cells 1e3 across on either side of three cells 1e-6 across."""
    return [0.0, 1e3, 1e3 + 1e-6, 1e3 + 2e-6, 1e3 + 3e-6, 2e3 + 3e-6]


def jitter_interior(points, n, amplitude, seed):
    """meshgen's n-lattice points with every point off the block's outside moved by up to
    `amplitude`: non-planar quads and uneven tetrahedra, the outside still [0, n]^3."""
    points = points.copy()
    interior = np.all((points > 0) & (points < n), axis=1)
    points[interior] += np.random.default_rng(seed).uniform(-amplitude, amplitude, size=(interior.sum(), 3))
    return points


def drop_layer(cells, n, index):
    """The cells of meshgen's n-lattice without the layer of cubes at x index `index`.
    On a rectilinear grid whose xs[index] == xs[index+1] that layer has zero width: what
    is left is two blocks touching only through distinct vertices at the same positions."""
    lowest_x = meshgen.lattice(n)[cells][:, :, 0].min(axis=1)
    return cells[lowest_x != index]


def invert_some(cells, fraction, seed):
    """Swaps two vertices of a random `fraction` of the tetrahedra: negative orientation."""
    cells = cells.copy()
    flip = np.random.default_rng(seed).random(len(cells)) < fraction
    cells[flip] = cells[flip][:, [0, 2, 1, 3]]
    return cells, int(flip.sum())


def overlapping_cubes(shift):
    """Two unit hexahedra with their own vertices, the second moved by `shift`: they
    overlap in space and share no face. Returns points, cells and the two boxes' lowest
    corners (for meshgen.box_chord)."""
    cube = meshgen.HEX_CORNERS.astype(np.float64)
    points = np.concatenate([cube, cube + shift])
    return points, np.array([np.arange(8), np.arange(8, 16)]), [(0.0, 0.0, 0.0), tuple(shift)]


def comb(i, j, k):
    """keep() of a comb along x: a spine at k == 0 and teeth at even i, so a ray along x
    above the spine leaves and re-enters the mesh at every gap."""
    return k == 0 or i % 2 == 0


def separated(i, j, k):
    """keep() of isolated cubes: even (i, j, k) only, one empty cell between neighbours."""
    return i % 2 == 0 and j % 2 == 0 and k % 2 == 0


def sharing_only_an_edge(i, j, k):
    return (i, j, k) in {(0, 0, 0), (1, 1, 0)}


def sharing_only_a_vertex(i, j, k):
    return (i, j, k) in {(0, 0, 0), (1, 1, 1)}
