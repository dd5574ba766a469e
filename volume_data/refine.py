"""Regular 1:8 refinement of tetrahedral meshes.

The paper's SPX (Table 1: 149,224 vertices, 827,904 tetrahedra) is the public 12,936-tet
SPX refined twice: each tetrahedron is split at its edge midpoints into 4 corner
tetrahedra and an octahedron, and the octahedron into 4 tetrahedra around one of its
three diagonals. Midpoints shared by neighbouring tetrahedra are created once, so the
refined mesh stays conforming, and point fields are interpolated linearly (the midpoint
gets the mean of the edge's two values), which reproduces the original piecewise-linear
field exactly. We cut the octahedron along its shortest diagonal (Bey's rule), which keeps
the children's shape quality bounded however often the mesh is refined.
"""

from __future__ import annotations

import numpy as np

from .structured import tet_signed_volumes
from .volume import ReaderError, VolumeData

# Local numbering of a refined tetrahedron: corners 0-3, then the midpoints of these edges.
_EDGES = np.array([(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)])
_CORNER_CHILDREN = [(0, 4, 5, 6), (4, 1, 7, 8), (5, 7, 2, 9), (6, 8, 9, 3)]  # scaled copies: parent's orientation
# The octahedron's three diagonals join midpoints of opposite edges: 01-23, 02-13, 03-12.
_DIAGONALS = [(4, 9), (5, 8), (6, 7)]


def _octahedron_children(diagonal: int, reference_nodes: np.ndarray) -> list[tuple[int, ...]]:
    """The 4 tetrahedra around one diagonal, ordered like their parent's orientation."""
    a, b = _DIAGONALS[diagonal]
    (c, c2), (d, d2) = [pair for i, pair in enumerate(_DIAGONALS) if i != diagonal]
    ring = [c, d, c2, d2]  # consecutive ring vertices are octahedron edges, opposite ones are not
    children = []
    for r0, r1 in zip(ring, ring[1:] + ring[:1]):
        child = (a, b, r0, r1)
        if tet_signed_volumes(reference_nodes, np.array([child]))[0] < 0:
            child = (a, b, r1, r0)
        children.append(child)
    return children


def _child_templates() -> np.ndarray:
    """(3, 8, 4) local node indices of the 8 children, one set per octahedron diagonal.

    Orientation is settled once on a positively oriented reference tetrahedron; refinement
    is affine-invariant, so every parent's children then share the parent's orientation.
    """
    corners = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    reference_nodes = np.vstack([corners, corners[_EDGES].mean(axis=1)])
    return np.array([_CORNER_CHILDREN + _octahedron_children(d, reference_nodes) for d in range(3)])


_CHILD_TEMPLATES = _child_templates()


def refine_once(volume: VolumeData) -> VolumeData:
    """Every tetrahedron split 1:8 at its edge midpoints; children of cell c are rows 8c..8c+7."""
    if volume.cell_types is not None or volume.cells.shape[1] != 4:
        raise ReaderError(f"{volume.source}: only purely tetrahedral meshes can be refined")
    points, tets = volume.points, volume.cells.astype(np.int64)  # int64: the edge keys below multiply indices
    n_points = len(points)

    edges = np.sort(tets[:, _EDGES], axis=2).reshape(-1, 2)  # (6M, 2), low index first
    unique_keys, edge_of = np.unique(edges[:, 0] * n_points + edges[:, 1], return_inverse=True)
    ends = np.column_stack([unique_keys // n_points, unique_keys % n_points])
    nodes = np.hstack([tets, n_points + edge_of.reshape(-1, 6)])  # (M, 10) global indices

    new_points = np.vstack([points, 0.5 * (points[ends[:, 0]] + points[ends[:, 1]])])
    # Shortest octahedron diagonal; diagonal i joins the midpoints of edges i and 5-i.
    mids = new_points[nodes[:, 4:]]
    diagonal_lengths = np.stack([np.linalg.norm(mids[:, i] - mids[:, 5 - i], axis=1) for i in range(3)], axis=1)
    templates = _CHILD_TEMPLATES[np.argmin(diagonal_lengths, axis=1)]  # (M, 8, 4)
    children = np.take_along_axis(nodes[:, None, :], templates.reshape(len(tets), 1, 32), axis=2).reshape(-1, 4)

    return VolumeData(
        points=new_points,
        cells=children,
        cell_types=None,
        offsets=None,
        point_fields={
            name: np.concatenate([values, 0.5 * (values[ends[:, 0]] + values[ends[:, 1]])])
            # In float64 (a float32 field's values exactly): the midpoints' means are not rounded
            # level by level, but once, by the core.
            for name, values in ((name, values.astype(np.float64)) for name, values in volume.point_fields.items())
        },
        cell_fields={name: np.repeat(values, 8) for name, values in volume.cell_fields.items()},
        source=volume.source,
        warnings=list(volume.warnings),
    )


def refine_tets(volume: VolumeData, levels: int = 1) -> VolumeData:
    """`volume` refined `levels` times (each multiplies the tetrahedra by 8)."""
    for _ in range(levels):
        volume = refine_once(volume)
    return volume
