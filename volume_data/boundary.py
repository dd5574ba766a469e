"""The boundary surface of a volume mesh: the faces that belong to exactly one cell.

It becomes the object's Blender mesh, so the volume shows, selects and transforms like any
object. Pure numpy (no bpy).
"""

import numpy as np

from .volume import VTK_CELL_SIZES, VTK_HEXAHEDRON, VTK_PYRAMID, VTK_TETRA, VTK_WEDGE

# VTK's face tables (vtkTetra::Faces, ...): outward for positively oriented cells.
CELL_FACES = {
    VTK_TETRA: [(0, 1, 3), (1, 2, 3), (2, 0, 3), (0, 2, 1)],
    VTK_HEXAHEDRON: [(0, 4, 7, 3), (1, 2, 6, 5), (0, 1, 5, 4), (3, 7, 6, 2), (0, 3, 2, 1), (4, 5, 6, 7)],
    VTK_WEDGE: [(0, 1, 2), (3, 5, 4), (0, 3, 4, 1), (1, 4, 5, 2), (2, 5, 3, 0)],
    VTK_PYRAMID: [(0, 3, 2, 1), (0, 1, 4), (1, 2, 4), (2, 3, 4), (3, 0, 4)],
}


def cells_by_type(volume):
    """{VTK type: (M_t, size) connectivity} of the volume's cells."""
    if volume.cell_types is None:
        vtk_type = VTK_TETRA if volume.cells.shape[1] == 4 else VTK_HEXAHEDRON
        return {vtk_type: volume.cells}
    groups = {}
    starts = volume.offsets[:-1]
    for vtk_type, size in VTK_CELL_SIZES.items():
        first = starts[volume.cell_types == vtk_type]
        if len(first):
            groups[vtk_type] = volume.cells[first[:, None] + np.arange(size)]
    return groups


def _faces_seen_once(faces):
    """The rows of (F, k) `faces` whose vertex set occurs only once, in their original order."""
    keys = np.sort(faces, axis=1).astype(np.int64)
    # Lexicographic sort and neighbour comparison: several times faster than np.unique(axis=0)
    # on the millions of faces of a large mesh; two indices (each < 2^31) packed in one int64
    # key halve the keys to sort by, three times faster again.
    packed = [
        keys[:, i] << 32 | keys[:, i + 1] if i + 1 < keys.shape[1] else keys[:, i] for i in range(0, keys.shape[1], 2)
    ]
    order = np.lexsort(packed[::-1])
    same_as_next = np.logical_and.reduce([key[order][1:] == key[order][:-1] for key in packed])
    shared = np.zeros(len(faces), dtype=bool)
    shared[1:] |= same_as_next
    shared[:-1] |= same_as_next
    return faces[np.sort(order[~shared])]


def boundary_surface(volume):
    """(vertices (V, 3) float32, face sizes (F,), loops (sum of sizes,)) of the boundary.

    Only the vertices the boundary uses are kept, renumbered in their original order.
    """
    by_size = {3: [], 4: []}
    for vtk_type, cells in cells_by_type(volume).items():
        for face in CELL_FACES[vtk_type]:
            by_size[len(face)].append(cells[:, face])
    faces = [_faces_seen_once(np.concatenate(f)) for f in by_size.values() if f]
    sizes = np.concatenate([np.full(len(f), f.shape[1], dtype=np.int64) for f in faces])
    loops = np.concatenate([f.ravel() for f in faces])
    used, loops = np.unique(loops, return_inverse=True)
    return volume.points[used].astype(np.float32), sizes, loops.ravel()
