"""VTK's own formats, read by the core (`cellcast_core.read_vtk`, native/src/vtk_files/):
legacy .vtk (ASCII and binary) and XML .vtu, .vts, .vtr, .vti and their parallel
.pvtu, .pvts, .pvtr, .pvti files, every encoding, compressor and data type VTK writes.

The core returns the file's arrays once, in the layout `VolumeData` takes and in the types
the core's mesh adopts in place (uint32 vertex indices where they fit, Float32 fields as
float32), so a large file is not copied on the way (the reason this does not go through
meshio, issues #16 and #27); Float32 points are widened to the float64 the mesh holds once
the cell arrays it does not keep are let go.
The rules are meshio_reader.py's:

* only tetrahedra, hexahedra, wedges and pyramids are kept; other cells (surfaces, lines,
  polyhedra) are dropped with a warning, and their cell data with them;
* higher-order volume cells (quadratic, triquadratic, Lagrange, Bezier) keep their corner
  vertices, which VTK lists first, with a warning; voxels become hexahedra (VTK's voxel
  numbers its corners in x-y-z order, the hexahedron around its faces);
* a field of 1 component keeps its name, one of 2 or 3 (a vector) becomes
  ``<name>_magnitude`` and its components ``<name>_x``, ``_y`` (``_z``); more components (tensors, colours) are skipped with a warning;
* structured grids (.vts, .vtr, .vti and the legacy STRUCTURED_GRID, RECTILINEAR_GRID
  and STRUCTURED_POINTS) become hexahedra as PLOT3D grids do (structured.py), or 5
  tetrahedra per hexahedron with ``tets=True``.

What the core skips (string and bit arrays) arrives as notes and becomes warnings.

A parallel file's pieces are read where `locate` finds them (piece_folders.py); the core
opens them beside the parallel file, so pieces a packer moved are read through a copy of it
naming them where they are.
"""

from __future__ import annotations

import tempfile
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import numpy as np

from ..structured import structured_volume
from ..volume import (
    VTK_CELL_SIZES,
    VTK_HEXAHEDRON,
    VTK_PYRAMID,
    VTK_TETRA,
    VTK_WEDGE,
    NoVolumeCells,
    ReaderError,
    VolumeData,
    vector_fields,
)

PARALLEL_SUFFIXES = (".pvtu", ".pvts", ".pvtr", ".pvti")  # files naming pieces (<Piece Source=...>)

VTK_VOXEL = 11

# VTK's higher-order volume cells (vtkCellType.h): name, and the linear cell of their corners.
_HIGHER_ORDER = {
    24: ("quadratic tetra", VTK_TETRA),
    25: ("quadratic hexahedron", VTK_HEXAHEDRON),
    26: ("quadratic wedge", VTK_WEDGE),
    27: ("quadratic pyramid", VTK_PYRAMID),
    29: ("triquadratic hexahedron", VTK_HEXAHEDRON),
    31: ("quadratic linear wedge", VTK_WEDGE),
    32: ("biquadratic quadratic wedge", VTK_WEDGE),
    33: ("biquadratic quadratic hexahedron", VTK_HEXAHEDRON),
    37: ("triquadratic pyramid", VTK_PYRAMID),
    71: ("Lagrange tetrahedron", VTK_TETRA),
    72: ("Lagrange hexahedron", VTK_HEXAHEDRON),
    73: ("Lagrange wedge", VTK_WEDGE),
    74: ("Lagrange pyramid", VTK_PYRAMID),
    78: ("Bezier tetrahedron", VTK_TETRA),
    79: ("Bezier hexahedron", VTK_HEXAHEDRON),
    80: ("Bezier wedge", VTK_WEDGE),
    81: ("Bezier pyramid", VTK_PYRAMID),
}

# Names of the cells that are dropped, for the warning.
_OTHER_CELL_NAMES = {
    1: "vertex",
    2: "poly_vertex",
    3: "line",
    4: "poly_line",
    5: "triangle",
    6: "triangle_strip",
    7: "polygon",
    8: "pixel",
    9: "quad",
    21: "quadratic_edge",
    22: "quadratic_triangle",
    23: "quadratic_quad",
    42: "polyhedron",
}

# The voxel's corners in hexahedron order: its corners 2 and 3 (and 6 and 7) swap places.
_VOXEL_AS_HEXAHEDRON = np.array([0, 1, 3, 2, 4, 5, 7, 6])

# VTK type -> the linear volume cell it is kept as (0: dropped).
_KEPT_AS = np.zeros(256, dtype=np.uint8)
_KEPT_AS[list(VTK_CELL_SIZES)] = list(VTK_CELL_SIZES)
_KEPT_AS[VTK_VOXEL] = VTK_HEXAHEDRON
for _type, (_, _linear) in _HIGHER_ORDER.items():
    _KEPT_AS[_type] = _linear

# Parallel writers add layers of ghost cells, copies of the neighbouring pieces' cells,
# marked in vtkGhostType (vtkDataSetAttributes::DUPLICATECELL); drawn twice they would
# double the volume's opacity there. The array is bookkeeping, not a field.
_GHOST_ARRAY = "vtkGhostType"
_DUPLICATE_CELL = 1

_CORNERS = np.zeros(256, dtype=np.uint8)  # uint8 like the types: no 8-byte copy per cell
_CORNERS[list(VTK_CELL_SIZES)] = list(VTK_CELL_SIZES.values())


def _read_core(path: Path, views=None) -> dict:
    # Imported here, not with the module: the other readers work without the compiled core.
    import cellcast_core

    try:
        return cellcast_core.read_vtk(str(path), views=views)
    except ValueError as exc:
        # The core names the file, the array or keyword and where; the user also needs to
        # hear that the file is at fault (a file VTK reads, this reads too), as the other
        # readers say it.
        raise ReaderError(f"{exc} (truncated or corrupt file?)") from exc


def _parallel_pieces(path: Path):
    """(the parsed parallel file, its <Piece> elements naming a file), or None for a serial
    file (a large .vtu is never parsed here) or one the core will say is broken."""
    if path.suffix.lower() not in PARALLEL_SUFFIXES:
        return None
    try:
        tree = ElementTree.parse(path)
    except (ElementTree.ParseError, OSError):
        return None
    grid = tree.getroot().find(tree.getroot().get("type", ""))
    return None if grid is None else (tree, [piece for piece in grid.findall("Piece") if piece.get("Source")])


def parallel_piece_files(path) -> list[Path]:
    """The piece files a parallel file names, as it names them (beside it); [] for a serial file."""
    path = Path(path)
    parsed = _parallel_pieces(path)
    return [path.parent / piece.get("Source") for piece in parsed[1]] if parsed else []


def _read_located(path: Path, locate, views=None) -> dict:
    """The core's read of `path` (culled to `views`), its pieces (a parallel file's) where `locate` finds them."""
    parsed = _parallel_pieces(path) if locate else None
    if parsed is None or all(locate(path.parent / p.get("Source")) == path.parent / p.get("Source") for p in parsed[1]):
        return _read_core(path, views)
    tree, pieces = parsed
    for piece in pieces:
        piece.set(
            "Source", str(locate(path.parent / piece.get("Source")).resolve())
        )  # joined to the folder: kept absolute
    with tempfile.TemporaryDirectory() as folder:
        copy = Path(folder) / path.name
        tree.write(copy)
        try:
            return _read_core(copy, views)
        except ReaderError as error:
            raise ReaderError(str(error).replace(str(copy), str(path))) from None


def _points(data: dict) -> np.ndarray:
    """The read's points taken out of `data`, as the float64 the core's mesh adopts (a
    Float32 file's widened into an array of their own; the float32 ones go with `data`'s)."""
    return np.asarray(data.pop("points"), dtype=np.float64)


def _fields(arrays: dict, kind: str, source: str, warnings: list[str], keep=None) -> dict[str, np.ndarray]:
    """1-D fields (float32 or float64, as read): scalars as they are, vectors as their magnitudes and components (`keep`: the cells kept)."""
    fields = {}
    for name, values in arrays.items():
        if keep is not None:
            values = values[keep]
        if values.ndim == 1:
            fields[name] = values
        elif values.shape[1] <= 3:
            fields.update(vector_fields(name, values))
        else:
            warnings.append(f"{source}: {kind} field {name!r} has {values.shape[1]} components (a tensor?); skipped")
    return fields


def _type_names(types) -> str:
    return ", ".join(_OTHER_CELL_NAMES.get(int(t), f"VTK type {int(t)}") for t in types)


def _volume_cells(data: dict, path: Path, warnings: list[str], duplicate=None):
    """(cells, cell_types, offsets, kept) in `VolumeData`'s layout from VTK's cell arrays;
    `kept` is None when every cell is kept, else a boolean mask of the kept ones.
    `duplicate` marks the ghost cells to drop."""
    connectivity, offsets, types = data["connectivity"], data["offsets"], data["types"]
    if duplicate is not None and not duplicate.any():
        duplicate = None
    first = int(types[0])
    uniform = first in (VTK_TETRA, VTK_HEXAHEDRON) and data["cell_size"] == VTK_CELL_SIZES[first]
    if uniform and duplicate is None and (types == first).all():
        return connectivity.reshape(-1, data["cell_size"]), None, None, None  # the usual file: one kind of cell
    kept_as = _KEPT_AS[types]
    kept = kept_as != 0
    if duplicate is not None:
        kept &= ~duplicate
        warnings.append(
            f"{path.name}: {int(np.count_nonzero(duplicate))} ghost cells (copies from other pieces) dropped"
        )
    if not kept.any():
        found = _type_names(np.unique(types)) or "no cells"
        raise NoVolumeCells(f"{path}: no volume cells (tetra, hexahedron, wedge, pyramid); found {found}")
    sizes = np.diff(offsets)
    corners = _CORNERS[kept_as]
    linear = _CORNERS[types] != 0
    wrong = kept & ((sizes < corners) | (linear & (sizes != corners)))
    if wrong.any():
        cell = int(np.argmax(wrong))
        raise ReaderError(
            f"{path}: cell {cell} (VTK type {int(types[cell])}) has {int(sizes[cell])} vertices, needs {int(corners[cell])}"
        )
    reshaped = kept_as != types
    if kept.all() and not reshaped.any():
        cells, cell_types, new_offsets = connectivity, types, offsets
    else:
        for t in np.unique(types[reshaped & kept]):
            count = int(np.count_nonzero(types[kept] == t))
            if t == VTK_VOXEL:
                warnings.append(f"{path.name}: {count} voxels read as hexahedra")
            else:
                name, linear_type = _HIGHER_ORDER[int(t)]
                warnings.append(
                    f"{path.name}: {count} {name} cells reduced to their {VTK_CELL_SIZES[linear_type]} corner vertices"
                )
        dropped = np.unique(types[kept_as == 0])
        if len(dropped):
            warnings.append(f"{path.name}: non-volume cells dropped: {_type_names(dropped)}")
        k = corners[kept]
        new_offsets = np.concatenate([[0], np.cumsum(k, dtype=np.int64)])
        # Position of each kept vertex in the file's connectivity: its cell's start + its rank.
        source = np.repeat(offsets[:-1][kept] - new_offsets[:-1], k) + np.arange(new_offsets[-1])
        voxels = np.flatnonzero(types[kept] == VTK_VOXEL)
        if len(voxels):
            within = new_offsets[voxels][:, None] + np.arange(8)
            source[within] = source[new_offsets[voxels][:, None] + _VOXEL_AS_HEXAHEDRON]
        cells, cell_types = connectivity[source], kept_as[kept]
    if cell_types[0] in (VTK_TETRA, VTK_HEXAHEDRON) and (cell_types == cell_types[0]).all():
        return cells.reshape(-1, VTK_CELL_SIZES[int(cell_types[0])]), None, None, None if kept.all() else kept
    return cells, cell_types, new_offsets, None if kept.all() else kept


def _whole(whole):
    """VolumeData.whole of the core's "whole" of a culled read: the cells of its types that
    are kept as volume cells (`_KEPT_AS`), what the whole file gives the mesh."""
    if whole is None:
        return None
    return {"cells": int(np.count_nonzero(_KEPT_AS[whole["types"]])), "bounds": whole["bounds"]}


def read_vtk_file(path, tets: bool = False, locate=None, views=None) -> VolumeData:
    """The volume cells and scalar fields of a VTK file, as a `VolumeData` (a parallel file's
    pieces where `locate` finds them; None: beside it). With `views` (as `cellcast_core.Mesh`'s)
    the core drops the unstructured cells they cannot see as it reads them, and `whole`
    gives the mesh the whole file's scale. Read whole again: a file with ghost cells (which
    of the cells left out were ghosts, not given to the mesh, is not known) and one the views
    see none of (a VolumeData has cells; the build culls them all)."""
    path = Path(path)
    data = _read_located(path, locate, views)
    if data["whole"] is not None and (_GHOST_ARRAY in data["cell_data"] or len(data["types"]) == 0):
        data = _read_located(path, locate)
    source = str(path)
    warnings = [f"{path.name}: {note}" for note in data["notes"]]
    data["point_data"].pop(_GHOST_ARRAY, None)
    ghost = data["cell_data"].pop(_GHOST_ARRAY, None)
    point_fields = _fields(data["point_data"], "point", source, warnings)
    if "dims" in data:  # structured pieces are joined by extent: a ghost layer lies on the cells it copies
        cell_fields = _fields(data["cell_data"], "cell", source, warnings)
        return structured_volume(
            _points(data), data["dims"], point_fields, source, tets=tets, warnings=warnings, cell_fields=cell_fields
        )
    if len(data["types"]) == 0:
        raise NoVolumeCells(f"{path}: no volume cells (the file has no cells)")
    duplicate = None if ghost is None else (ghost.astype(np.uint8) & _DUPLICATE_CELL) != 0
    cells, cell_types, offsets, kept = _volume_cells(data, path, warnings, duplicate)
    del data["connectivity"], data["offsets"], data["types"]  # not held beside the widened points
    return VolumeData(
        points=_points(data),
        cells=cells,
        cell_types=cell_types,
        offsets=offsets,
        point_fields=point_fields,
        cell_fields=_fields(data["cell_data"], "cell", source, warnings, keep=kept),
        source=source,
        warnings=warnings,
        whole=_whole(data["whole"]),
    )
