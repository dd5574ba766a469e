"""Meshes with known answers for the core's tests, generated with numpy.

Every generator returns unit cubes on an integer lattice, so chord lengths are sums of
ray/box intersections (`box_chord`) and pixel centres can be placed exactly on vertices,
edges and faces.
"""

import numpy as np

# VTK hexahedron corners as (dx, dy, dz) offsets from the cell's lowest corner.
HEX_CORNERS = np.array(
    [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]]
)

# Five tetrahedra per hexahedron in two mirror-image patterns, alternated by the parity of
# i+j+k so the face diagonals of neighbouring cells match.
FIVE_TETS_EVEN = [(0, 1, 3, 4), (1, 2, 3, 6), (1, 4, 5, 6), (3, 4, 6, 7), (1, 3, 4, 6)]
FIVE_TETS_ODD = [(0, 1, 2, 5), (0, 2, 3, 7), (0, 4, 5, 7), (2, 5, 6, 7), (0, 2, 5, 7)]
# Six tetrahedra around the main diagonal 0-6 (Kuhn): every cell splits the same way.
SIX_TETS = [(0, 1, 2, 6), (0, 2, 3, 6), (0, 3, 7, 6), (0, 7, 4, 6), (0, 4, 5, 6), (0, 5, 1, 6)]

VTK_TETRA, VTK_HEXAHEDRON, VTK_WEDGE, VTK_PYRAMID = 10, 12, 13, 14


def lattice(n):
    """Points of an n x n x n block of unit cubes, index (i, j, k) -> i + (n+1)(j + (n+1)k)."""
    r = np.arange(n + 1, dtype=np.float64)
    z, y, x = np.meshgrid(r, r, r, indexing="ij")
    return np.column_stack([x.ravel(), y.ravel(), z.ravel()])


def hex_corners(n, i, j, k):
    m = n + 1
    return [(i + dx) + m * ((j + dy) + m * (k + dz)) for dx, dy, dz in HEX_CORNERS]


def cube_cells(n, keep=lambda i, j, k: True):
    """(i, j, k, corners) of every kept cell of the n^3 block."""
    return [
        (i, j, k, hex_corners(n, i, j, k))
        for k in range(n)
        for j in range(n)
        for i in range(n)
        if keep(i, j, k)
    ]


def hexahedra(n, keep=lambda i, j, k: True):
    cells = cube_cells(n, keep)
    return lattice(n), np.array([c for *_, c in cells]), [(i, j, k) for i, j, k, _ in cells]


def tetrahedra(n, split, keep=lambda i, j, k: True):
    """The n^3 block split 5 ("five") or 6 ("six") tetrahedra per cube."""
    tets, boxes = [], []
    for i, j, k, c in cube_cells(n, keep):
        if split == "six":
            pattern = SIX_TETS
        else:
            pattern = FIVE_TETS_EVEN if (i + j + k) % 2 == 0 else FIVE_TETS_ODD
        tets += [[c[a] for a in t] for t in pattern]
        boxes.append((i, j, k))
    return lattice(n), np.array(tets), boxes


def mixed():
    """Four unit blocks, each of another cell type, joined face to face:
    a hexahedron at (0,0,0); two wedges at (1,0,0); six pyramids around a centre point at
    (2,0,0); six tetrahedra at (1,0,1), above the wedges, whose triangles match theirs.
    Returns points, flat connectivity, VTK types, offsets and the unit boxes."""
    points = [tuple(p) for p in lattice(3)]
    index = {p: i for i, p in enumerate(points)}

    def corners(i, j, k):
        return [index[(i + dx, j + dy, k + dz)] for dx, dy, dz in HEX_CORNERS.astype(float)]

    conn, types = [], []
    conn += corners(0, 0, 0)
    types.append(VTK_HEXAHEDRON)
    c = corners(1, 0, 0)
    # Split along the vertical plane through edges 0-4 and 2-6; VTK wedges list the
    # bottom triangle so that its normal points away from the top one.
    for w in [(0, 2, 1, 4, 6, 5), (0, 3, 2, 4, 7, 6)]:
        conn += [c[a] for a in w]
        types.append(VTK_WEDGE)
    c = corners(2, 0, 0)
    points.append((2.5, 0.5, 0.5))
    apex = len(points) - 1
    # Each face of the cube is the base of a pyramid with its apex at the centre; listed
    # so that the base normal points at the apex, as VTK orders pyramids.
    for base in [(0, 1, 2, 3), (4, 7, 6, 5), (0, 4, 5, 1), (1, 5, 6, 2), (2, 6, 7, 3), (3, 7, 4, 0)]:
        conn += [c[a] for a in base] + [apex]
        types.append(VTK_PYRAMID)
    c = corners(1, 0, 1)
    # Kuhn split: its bottom diagonal 0-2 is the wedges' top diagonal 4-6 below.
    for t in SIX_TETS:
        conn += [c[a] for a in t]
        types.append(VTK_TETRA)
    sizes = {VTK_TETRA: 4, VTK_HEXAHEDRON: 8, VTK_WEDGE: 6, VTK_PYRAMID: 5}
    offsets = np.concatenate([[0], np.cumsum([sizes[t] for t in types])])
    boxes = [(0, 0, 0), (1, 0, 0), (2, 0, 0), (1, 0, 1)]
    return np.array(points, dtype=np.float64), np.array(conn), np.array(types), offsets, boxes


def box_chord(origins, directions, boxes, scale=1.0):
    """Length of the rays origin + t*direction (t >= 0) inside the union of the cubes
    `boxes` (lowest corners on the lattice, edge `scale`), in units of t. Intervals of
    boxes sharing a face are merged, so a ray lying in a shared face counts once.
    `origins` and `directions` are (..., 3) arrays; the result has their leading shape."""
    origins = np.asarray(origins, dtype=np.float64) / scale
    directions = np.asarray(directions, dtype=np.float64) / scale
    starts, ends = [], []
    with np.errstate(divide="ignore", invalid="ignore"):
        for b in boxes:
            lo = np.asarray(b, dtype=np.float64)
            t0 = (lo - origins) / directions
            t1 = (lo + 1.0 - origins) / directions
            # A ray parallel to a slab is inside it everywhere or nowhere.
            inside = (origins >= lo) & (origins <= lo + 1.0)
            parallel = directions == 0
            near = np.where(parallel, np.where(inside, -np.inf, np.inf), np.minimum(t0, t1))
            far = np.where(parallel, np.where(inside, np.inf, -np.inf), np.maximum(t0, t1))
            a = np.maximum(near.max(axis=-1), 0.0)
            z = far.min(axis=-1)
            hit = z > a
            # A missed box is the empty interval (0, 0).
            starts.append(np.where(hit, a, 0.0))
            ends.append(np.where(hit, z, 0.0))
    starts, ends = np.stack(starts, -1), np.stack(ends, -1)
    # Union of intervals: sorted by start, each adds what reaches past all before it.
    order = np.argsort(starts, axis=-1)
    starts = np.take_along_axis(starts, order, -1)
    ends = np.take_along_axis(ends, order, -1)
    reach = np.maximum.accumulate(ends, axis=-1)
    before = np.concatenate([np.full(reach.shape[:-1] + (1,), -np.inf), reach[..., :-1]], -1)
    total = np.clip(ends - np.maximum(starts, before), 0.0, None).sum(-1)
    return total * np.linalg.norm(directions, axis=-1) * scale
