"""Structured (curvilinear) grids as unstructured volume meshes.

The paper's datasets Blunt Fin, Combustion Chamber, Oxygen Post and Delta Wing (Table 1,
section 4.2) are curvilinear PLOT3D grids that the authors rendered as tetrahedral meshes.
Splitting each hexahedron into 5 tetrahedra, with the split alternating between
neighbouring cells by the parity of i+j+k, makes the diagonals of every shared quad face
agree, so the result is a conforming mesh; its vertex, face, boundary-face and cell counts
are exactly those of Table 1 (e.g. Blunt Fin, 40x32x32 points: 40,960 vertices and
39*31*31*5 = 187,395 tetrahedra).

Points of a grid with dims (ni, nj, nk) are numbered ``i + ni*(j + nj*k)`` (i fastest, as
PLOT3D stores them); cells are numbered the same way over (ni-1, nj-1, nk-1).
"""

from __future__ import annotations

import numpy as np

from .volume import NoVolumeCells, VolumeData

# Hexahedron corners in VTK order as (di, dj, dk) offsets from the cell's first point.
_HEX_CORNER_OFFSETS = ((0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1))

# The two 5-tetrahedra splits of a VTK-ordered hexahedron: four corner tetrahedra cut off
# at alternate corners plus the central one. Split A cuts corners 0, 2, 5, 7 and puts the
# face diagonals 1-3, 1-6, 3-6, 1-4, 3-4, 4-6; split B is its mirror image, so an A cell
# and a B cell meeting across a face use the same diagonal there. Vertex order makes each
# tetrahedron positively oriented (VTK convention) in a positively oriented hexahedron.
_FIVE_TETS_A = np.array([[0, 1, 3, 4], [2, 3, 1, 6], [5, 4, 6, 1], [7, 6, 4, 3], [1, 3, 4, 6]])
_FIVE_TETS_B = np.array([[1, 2, 0, 5], [3, 0, 2, 7], [4, 7, 5, 0], [6, 5, 7, 2], [0, 5, 2, 7]])


def _check_dims(dims, source: str) -> tuple[int, int, int]:
    ni, nj, nk = (int(d) for d in dims)
    if min(ni, nj, nk) < 2:
        raise NoVolumeCells(f"{source}: grid {ni}x{nj}x{nk} has no volume cells (every dimension must be >= 2)")
    return ni, nj, nk


def _cell_ijk(dims, layers=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(i, j, k) of every cell, raveled in cell order (i fastest); of the cell layers `layers`
    (k indices) only, if given."""
    ni, nj, nk = dims
    k, j, i = np.meshgrid(np.arange(nk - 1)[layers or slice(None)], np.arange(nj - 1), np.arange(ni - 1), indexing="ij")
    return i.ravel(), j.ravel(), k.ravel()


def structured_hexes(dims, source: str = "structured grid", layers=None) -> np.ndarray:
    """(M, 8) int64 VTK-ordered hexahedra of a grid with point dims (ni, nj, nk); of the cell
    layers `layers` (a slice of k) only, if given (a grid written a layer at a time)."""
    ni, nj, nk = _check_dims(dims, source)
    i, j, k = _cell_ijk((ni, nj, nk), layers)
    first = (i + ni * (j + nj * k)).astype(np.int64)
    corner_shift = np.array([di + ni * (dj + nj * dk) for di, dj, dk in _HEX_CORNER_OFFSETS], dtype=np.int64)
    return first[:, None] + corner_shift[None, :]


def hex_parity(dims, layers=None) -> np.ndarray:
    """(M,) bool, True where i+j+k of the cell is odd (cells in `structured_hexes` order)."""
    i, j, k = _cell_ijk(tuple(int(d) for d in dims), layers)
    return (i + j + k) % 2 == 1


def split_hexes_into_five_tets(hexes: np.ndarray, odd: np.ndarray) -> np.ndarray:
    """(5M, 4) tetrahedra from (M, 8) hexahedra, split A where `odd` is False, B where True.

    The five tetrahedra of hexahedron c are rows 5c..5c+4, so cell order follows the grid.
    """
    split = np.where(odd[:, None], hexes[:, _FIVE_TETS_B.ravel()], hexes[:, _FIVE_TETS_A.ravel()])
    return split.reshape(-1, 4)


def tet_signed_volumes(points: np.ndarray, tets: np.ndarray) -> np.ndarray:
    """Six times the signed volume of each tetrahedron; positive in VTK orientation."""
    p0 = points[tets[:, 0]]
    return np.einsum("ij,ij->i", np.cross(points[tets[:, 1]] - p0, points[tets[:, 2]] - p0), points[tets[:, 3]] - p0)


def _orient_positive(points: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """Reorder the vertices of negatively oriented cells so that every cell is positive.

    A grid whose (i, j, k) axes are left-handed in space (common in PLOT3D data) yields
    mirror-image VTK cells. Reordering vertices within a cell changes neither its shape
    nor the faces it shares, so conformity is kept; degenerate (zero-volume) cells stay.
    """
    cells = cells.copy()
    if cells.shape[1] == 4:
        flip = tet_signed_volumes(points, cells) < 0
        cells[flip] = cells[flip][:, [0, 2, 1, 3]]
    else:
        volume = sum(tet_signed_volumes(points, cells[:, t]) for t in _FIVE_TETS_A)
        flip = volume < 0
        cells[flip] = cells[flip][:, [4, 5, 6, 7, 0, 1, 2, 3]]
    return cells


def structured_volume(
    points: np.ndarray,
    dims,
    point_fields: dict[str, np.ndarray],
    source: str,
    tets: bool = False,
    warnings: list[str] | None = None,
    cell_fields: dict[str, np.ndarray] | None = None,
) -> VolumeData:
    """A curvilinear grid (points in i-fastest order) as hexahedra, or 5 tetrahedra per hexahedron.

    `cell_fields` are per hexahedron, in the same i-fastest order; each of a hexahedron's
    5 tetrahedra takes its value.
    """
    hexes = structured_hexes(dims, source)
    cells = split_hexes_into_five_tets(hexes, hex_parity(dims)) if tets else hexes
    cell_fields = {name: np.repeat(values, 5) if tets else values for name, values in (cell_fields or {}).items()}
    return VolumeData(
        points=points,
        cells=_orient_positive(points, cells),
        cell_types=None,
        offsets=None,
        point_fields=point_fields,
        cell_fields=cell_fields,
        source=source,
        warnings=list(warnings or []),
    )
