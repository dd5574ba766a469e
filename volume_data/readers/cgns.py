"""CGNS files (HDF5 flavour) read with h5py.

The node tree follows the CGNS SIDS-to-HDF5 mapping: every node is an HDF5 group with the
attributes ``name``, ``label`` (the SIDS type, e.g. ``Zone_t``) and ``type`` (the data
type: MT, I4, I8, R4, R8, C1); a node's data is the dataset ``" data"`` inside its group.
Arrays are Fortran-ordered in the SIDS and stored with their dimensions reversed, so a
structured zone's (ni, nj, nk) coordinate array reads as numpy (nk, nj, ni) and ravels
i fastest, the point order of structured.py. Element indices are 1-based.

What is read, from one CGNSBase_t (``base``; None = the first):

* Unstructured zones: Elements_t sections of TETRA_4, PYRA_5, PENTA_6, HEXA_8 (and their
  higher-order variants, reduced to their corner vertices, which the SIDS lists first),
  MIXED (each element's type code before its vertices; located by ElementStartOffset in
  CGNS 4 files, walked element by element in older ones), and NGON_n/NFACE_n polyhedra
  whose faces make a tetrahedron, pyramid, wedge or hexahedron (rebuilt from the faces;
  any other polyhedron is refused naming its zone and cell). Surface and line sections
  (boundary faces) are skipped.
* Structured zones: hexahedra over the (ni, nj, nk) points, or 5 tetrahedra per
  hexahedron with ``tets=True``, as for PLOT3D (structured.py).
* FlowSolution_t ``solution`` (None = the first one of the first zone), taken by name from
  every zone; its DataArray_t children are fields at its GridLocation, Vertex (the
  default) or CellCenter. A cell-centred array is indexed by the zone's volume cells in
  element-number order. A structured zone's rind planes (Rind_t: ghost layers stored
  around the grid) are cut off.

Zones are merged into one volume: each zone keeps its own points (none are shared across
zone interfaces, so nothing is merged by position). A field missing from a zone is NaN
there (it renders transparent) with a warning naming the zone.

Vertex order: CGNS's TETRA_4, PYRA_5 and HEXA_8 are VTK's; PENTA_6's first triangle faces
the second (SIDS: face 1-3-2 points out), VTK's wedge faces away from it, so the
triangles' second and third vertices swap.

Element type codes are read as the CGNS library reads them: a file written by CGNS 3.0
numbers the types after PYRA_5 differently, renumbered here as there.

ADF-flavoured CGNS files (CGNS 2 and older, and ANSYS CFX's) are recognised by their file
header, as the CGNS library does, and refused with the way to convert them.
"""

from __future__ import annotations

import contextlib
from collections import defaultdict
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
    cell_layout,
    field_values,
)
from .hdf5 import import_h5py

HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"
# The ADF file header: a 32-byte "what" string, "@(#)ADF Database Version A02011>", whose
# first four bytes are free; the CGNS library recognises ADF by the 20 bytes after them
# (cgio_check_file in cgns_io.c).
ADF_SIGNATURE, ADF_SIGNATURE_AT = b"ADF Database Version", 4
#: What h5py and numpy raise on a truncated or corrupt file (h5py: OSError mostly, KeyError for
#: a damaged link, RuntimeError for a failed metadata checksum), turned into ReaderError.
CORRUPT_FILE_ERRORS = (OSError, KeyError, ValueError, TypeError, IndexError, RuntimeError)

# ElementType_t (cgnslib.h): code -> (name, vertices per element, VTK type of a volume
# element or None). Higher-order volume elements list their corners first.
_ELEMENT_TYPES = {
    2: ("NODE", 1, None),
    3: ("BAR_2", 2, None),
    4: ("BAR_3", 3, None),
    5: ("TRI_3", 3, None),
    6: ("TRI_6", 6, None),
    7: ("QUAD_4", 4, None),
    8: ("QUAD_8", 8, None),
    9: ("QUAD_9", 9, None),
    10: ("TETRA_4", 4, VTK_TETRA),
    11: ("TETRA_10", 10, VTK_TETRA),
    12: ("PYRA_5", 5, VTK_PYRAMID),
    13: ("PYRA_14", 14, VTK_PYRAMID),
    14: ("PENTA_6", 6, VTK_WEDGE),
    15: ("PENTA_15", 15, VTK_WEDGE),
    16: ("PENTA_18", 18, VTK_WEDGE),
    17: ("HEXA_8", 8, VTK_HEXAHEDRON),
    18: ("HEXA_20", 20, VTK_HEXAHEDRON),
    19: ("HEXA_27", 27, VTK_HEXAHEDRON),
    21: ("PYRA_13", 13, VTK_PYRAMID),
    24: ("BAR_4", 4, None),
    25: ("TRI_9", 9, None),
    26: ("TRI_10", 10, None),
    27: ("QUAD_12", 12, None),
    28: ("QUAD_16", 16, None),
    29: ("TETRA_16", 16, VTK_TETRA),
    30: ("TETRA_20", 20, VTK_TETRA),
    31: ("PYRA_21", 21, VTK_PYRAMID),
    32: ("PYRA_29", 29, VTK_PYRAMID),
    33: ("PYRA_30", 30, VTK_PYRAMID),
    34: ("PENTA_24", 24, VTK_WEDGE),
    35: ("PENTA_38", 38, VTK_WEDGE),
    36: ("PENTA_40", 40, VTK_WEDGE),
    37: ("HEXA_32", 32, VTK_HEXAHEDRON),
    38: ("HEXA_56", 56, VTK_HEXAHEDRON),
    39: ("HEXA_64", 64, VTK_HEXAHEDRON),
    40: ("BAR_5", 5, None),
    41: ("TRI_12", 12, None),
    42: ("TRI_15", 15, None),
    43: ("QUAD_P4_16", 16, None),
    44: ("QUAD_25", 25, None),
    45: ("TETRA_22", 22, VTK_TETRA),
    46: ("TETRA_34", 34, VTK_TETRA),
    47: ("TETRA_35", 35, VTK_TETRA),
    48: ("PYRA_P4_29", 29, VTK_PYRAMID),
    49: ("PYRA_50", 50, VTK_PYRAMID),
    50: ("PYRA_55", 55, VTK_PYRAMID),
    51: ("PENTA_33", 33, VTK_WEDGE),
    52: ("PENTA_66", 66, VTK_WEDGE),
    53: ("PENTA_75", 75, VTK_WEDGE),
    54: ("HEXA_44", 44, VTK_HEXAHEDRON),
    55: ("HEXA_98", 98, VTK_HEXAHEDRON),
    56: ("HEXA_125", 125, VTK_HEXAHEDRON),
}
MIXED, NGON_N, NFACE_N = 20, 22, 23
PYRA_5, PYRA_13 = 12, 21
# Files of CGNS 3.0 (3000 <= CGNSLibraryVersion * 1000 < 3100) number the element types
# between PYRA_5 and NGON_n differently: 3.1 moved PYRA_13 after MIXED. The CGNS library
# renumbers them on reading (cgi_read_section in cgns_internals.c), and so does this reader.
_RENUMBERED_VERSIONS = range(3000, 3100)

#: CGNS/Exodus corner order -> VTK order, per VTK type (only the wedge differs, see above).
TO_VTK_ORDER = {
    VTK_TETRA: [0, 1, 2, 3],
    VTK_PYRAMID: [0, 1, 2, 3, 4],
    VTK_WEDGE: [0, 2, 1, 3, 5, 4],
    VTK_HEXAHEDRON: [0, 1, 2, 3, 4, 5, 6, 7],
}


def as_text(value) -> str:
    """An HDF5 attribute, a C1 array or a netCDF char array as a string (fixed-length,
    NUL-padded in CGNS and Exodus files)."""
    if isinstance(value, np.ndarray):
        value = value.tobytes()
    if isinstance(value, bytes):
        value = value.decode("latin-1")
    return str(value).split("\0")[0].strip()


def _label(node) -> str:
    return as_text(node.attrs.get("label", b""))


def _children(node, label: str) -> list:
    """The child nodes of a SIDS type, in file order (the order they were created)."""
    return [child for child in _ordered(node) if _label(child) == label]


def _ordered(node) -> list:
    """Child nodes in file order: h5py lists them in creation order where the file tracks
    it (the CGNS library's files do), by name otherwise. A link node (type LK: a grid kept
    in another file, as time series often do) stands for the node it links to."""
    import h5py

    children = []
    for name in node:
        child = node[name] if isinstance(node.get(name, getlink=True), h5py.HardLink) else None
        if not isinstance(child, h5py.Group):
            continue
        if as_text(child.attrs.get("type", b"")) == "LK":
            child = _link_target(child, name)
        children.append(child)
    return children


def _link_target(link, name: str):
    """The node a CGNS link node points to: the HDF5 link " link" inside it, to the node
    " path" of the file " file" (empty: this file)."""
    target_file = as_text(link[" file"][()]) if " file" in link else ""
    target_path = as_text(link[" path"][()]) if " path" in link else "?"
    try:
        return link[" link"]
    except CORRUPT_FILE_ERRORS as exc:
        raise ReaderError(
            f"{link.file.filename}: node {name!r} links to {target_path!r} in "
            f"{target_file or 'this file'}, which cannot be opened ({exc})"
        ) from exc


def _data(node, where: str) -> np.ndarray:
    if " data" not in node:
        raise ReaderError(f"{where}: node {as_text(node.attrs.get('name', node.name))!r} has no data")
    return node[" data"][()]


def _child_data(node, name: str, where: str):
    """The data of the child called `name`, or None when there is none."""
    return _data(node[name], where) if name in node else None


def _selected(nodes, wanted, what: str, where: str):
    if not nodes:
        raise ReaderError(f"{where}: no {what} in the file")
    if wanted is None:
        return nodes[0]
    for node in nodes:
        if _node_name(node) == wanted:
            return node
    available = ", ".join(repr(_node_name(n)) for n in nodes)
    raise ReaderError(f"{where}: no {what} {wanted!r}; available: {available}")


def _node_name(node) -> str:
    return node.name.rsplit("/", 1)[-1]


def _zone_type(zone, where: str) -> str:
    nodes = _children(zone, "ZoneType_t")
    return as_text(_data(nodes[0], where)) if nodes else "Unstructured"


def _coordinates(zone, count: int, where: str, shape=None) -> np.ndarray:
    grids = _children(zone, "GridCoordinates_t")
    if not grids:
        raise ReaderError(f"{where}: no GridCoordinates")
    grid = grids[0]
    axes = []
    for axis in ("CoordinateX", "CoordinateY", "CoordinateZ"):
        values = _child_data(grid, axis, where)
        if values is None:
            raise ReaderError(f"{where}: no {axis} in {_node_name(grid)} (Cartesian coordinates needed)")
        if shape is not None and values.shape != shape:
            raise ReaderError(f"{where}: {axis} has shape {values.shape}, expected {shape} (nk, nj, ni)")
        if values.size != count:
            raise ReaderError(f"{where}: {axis} has {values.size} values for {count} vertices (truncated?)")
        axes.append(np.asarray(values, dtype=np.float64).ravel())
    return np.stack(axes, axis=1)


def _element_range(section, where: str) -> tuple[int, int]:
    values = _child_data(section, "ElementRange", where)
    if values is None or values.size != 2:
        raise ReaderError(f"{where}: no ElementRange of two numbers")
    start, end = (int(v) for v in np.ravel(values))
    if end < start:
        raise ReaderError(f"{where}: ElementRange {start}..{end} is empty or reversed")
    return start, end


def _section_offsets(section, connectivity: np.ndarray, count: int, prefix, where: str) -> np.ndarray:
    """(count+1,) start of each element's entries in a MIXED, NGON_n or NFACE_n array.

    CGNS 4 stores them (ElementStartOffset); older files prefix each element with a number
    from which its length follows (`prefix(value)` entries after it), walked here.
    """
    stored = _child_data(section, "ElementStartOffset", where)
    if stored is not None:
        offsets = np.asarray(stored, dtype=np.int64).ravel()
        if (
            len(offsets) != count + 1
            or offsets[0] != 0
            or offsets[-1] != len(connectivity)
            or np.any(np.diff(offsets) < 1)
        ):
            raise ReaderError(
                f"{where}: ElementStartOffset does not fit {count} elements in {len(connectivity)} entries"
            )
        return offsets
    offsets = np.empty(count + 1, dtype=np.int64)
    at = 0
    for i in range(count):
        offsets[i] = at
        if at >= len(connectivity):
            raise ReaderError(f"{where}: ElementConnectivity ends at element {i + 1} of {count} (truncated?)")
        length = prefix(int(connectivity[at]), i)
        if length < 1:
            raise ReaderError(f"{where}: element {i + 1} of the section has {length} entries (corrupt file?)")
        at += 1 + length
    offsets[count] = at
    if at != len(connectivity):
        raise ReaderError(
            f"{where}: ElementConnectivity has {len(connectivity)} entries, its {count} elements need {at}"
        )
    return offsets


def _element_size(code: int, element: int, where: str) -> int:
    if code not in _ELEMENT_TYPES:
        raise ReaderError(f"{where}: element {element} has unknown element type {code}")
    return _ELEMENT_TYPES[code][1]


class _ZoneCells:
    """The volume cells of one unstructured zone, gathered section by section."""

    def __init__(self, n_vertices: int):
        self.n_vertices = n_vertices
        self.blocks: list[tuple[int, np.ndarray]] = []
        self.element_ids: list[np.ndarray] = []
        self.reduced: dict[str, int] = defaultdict(int)
        self.skipped: set[str] = set()

    def add(self, code: int, ids: np.ndarray, corners_1based: np.ndarray, where: str) -> None:
        """Cells of one element type (all its vertices, 1-based) with their element numbers,
        from the section `where` names."""
        name, size, vtk_type = _ELEMENT_TYPES[code]
        if vtk_type is None:
            self.skipped.add(name)
            return
        corners = VTK_CELL_SIZES[vtk_type]
        if size > corners:
            self.reduced[name] += len(ids)
        conn = corners_1based[:, :corners].astype(np.int64) - 1
        self._check_vertices(conn, ids, f"{name} element", where)
        self.blocks.append((vtk_type, conn[:, TO_VTK_ORDER[vtk_type]]))
        self.element_ids.append(np.asarray(ids, dtype=np.int64))

    def add_rebuilt(self, vtk_type: int, ids: np.ndarray, corners: np.ndarray, where: str) -> None:
        """Cells rebuilt from NGON_n faces: (M, k) 0-based vertices in VTK order."""
        self._check_vertices(corners, ids, "NFACE_n cell", where)
        self.blocks.append((vtk_type, corners))
        self.element_ids.append(np.asarray(ids, dtype=np.int64))

    def _check_vertices(self, conn: np.ndarray, ids: np.ndarray, what: str, where: str) -> None:
        bad = (conn < 0) | (conn >= self.n_vertices)
        if bad.any():
            row, column = np.unravel_index(int(np.argmax(bad)), bad.shape)
            raise ReaderError(
                f"{where}: {what} {int(ids[row])} refers to vertex {int(conn[row, column]) + 1}; "
                f"the zone has vertices 1 to {self.n_vertices}"
            )


def _as_read(codes, version: int):
    """Element type codes of a file of CGNS `version` (1000 x CGNSLibraryVersion) in
    today's numbering (see _RENUMBERED_VERSIONS)."""
    if version not in _RENUMBERED_VERSIONS:
        return codes
    codes = np.asarray(codes)
    moved = (codes > PYRA_5) & (codes < NGON_N)
    return np.where(moved, np.where(codes == PYRA_5 + 1, PYRA_13, codes - 1), codes)


def _element_code(section, where: str, version: int) -> int:
    # Elements_t data: [ElementType, boundary count]
    return int(_as_read(int(np.ravel(_data(section, where))[0]), version))


def _connectivity(section, where: str) -> np.ndarray:
    connectivity = _child_data(section, "ElementConnectivity", where)
    if connectivity is None:
        raise ReaderError(f"{where}: no ElementConnectivity")
    connectivity = np.asarray(connectivity).ravel()
    if not np.issubdtype(connectivity.dtype, np.integer):
        raise ReaderError(f"{where}: ElementConnectivity is {connectivity.dtype}, not integers")
    return connectivity.astype(np.int64)


def _read_section(section, zone_cells: _ZoneCells, where: str, version: int) -> None:
    """The volume elements of a section of fixed-size or MIXED elements."""
    code = _element_code(section, where, version)
    if code in (NGON_N, NFACE_N):
        return  # polyhedra: read per zone once every face is known (_read_polyhedra)
    start, end = _element_range(section, where)
    count = end - start + 1
    ids = np.arange(start, end + 1)
    connectivity = _connectivity(section, where)
    if code == MIXED:
        offsets = _section_offsets(
            section, connectivity, count, lambda c, i: _element_size(int(_as_read(c, version)), start + i, where), where
        )
        codes = _as_read(connectivity[offsets[:-1]], version)
        for c in np.unique(codes):
            size = _element_size(int(c), start + int(np.argmax(codes == c)), where)
            rows = np.flatnonzero(codes == c)
            if np.any(offsets[rows + 1] - offsets[rows] != size + 1):
                raise ReaderError(
                    f"{where}: MIXED elements of type {_ELEMENT_TYPES[int(c)][0]} do not have {size} vertices"
                )
            vertices = connectivity[offsets[rows][:, None] + 1 + np.arange(size)]
            zone_cells.add(int(c), ids[rows], vertices, where)
        return
    size = _element_size(code, start, where)
    if connectivity.size != count * size:
        raise ReaderError(
            f"{where}: ElementConnectivity has {connectivity.size} entries, {count} "
            f"{_ELEMENT_TYPES[code][0]} elements need {count * size} (truncated?)"
        )
    zone_cells.add(code, ids, connectivity.reshape(count, size), where)


# NFACE_n cells rebuilt as VTK cells: (triangles, quads) -> VTK type, and the vertices it has.
_POLYHEDRA = {(4, 0): VTK_TETRA, (4, 1): VTK_PYRAMID, (2, 3): VTK_WEDGE, (0, 6): VTK_HEXAHEDRON}
_POLYHEDRON_NAMES = {VTK_TETRA: "tetrahedron", VTK_PYRAMID: "pyramid", VTK_WEDGE: "wedge", VTK_HEXAHEDRON: "hexahedron"}
_NONE = np.iinfo(np.int64).max  # padding of a triangle's fourth vertex slot


def _outward_faces(face_vertices, face_offsets, face_index, outward) -> tuple[np.ndarray, np.ndarray]:
    """((R, 4) vertices, (R,) sizes) of the faces referred to, each turned to face out of its
    cell (an inward face is read backwards); a triangle's fourth slot is _NONE."""
    sizes = np.diff(face_offsets)[face_index]
    slot = np.arange(4)
    used = slot < sizes[:, None]
    backwards = (sizes[:, None] - slot) % np.maximum(sizes, 1)[:, None]  # 0, s-1, ..., 1
    backwards = np.where(outward[:, None], slot, backwards)
    at = face_offsets[face_index][:, None] + np.where(used, backwards, 0)
    return np.where(used, face_vertices[at], _NONE), sizes


def _distinct_count(values: np.ndarray) -> np.ndarray:
    """Per row, how many distinct values other than _NONE."""
    ordered = np.sort(values, axis=1)
    return (ordered[:, :1] != _NONE).sum(axis=1) + ((np.diff(ordered, axis=1) != 0) & (ordered[:, 1:] != _NONE)).sum(
        axis=1
    )


def _one_of(values: np.ndarray, choices: np.ndarray) -> np.ndarray:
    """Per row, whether each of `values` (M, n) is one of the row's `choices` (M, k)."""
    found = np.zeros(values.shape, dtype=bool)
    for j in range(choices.shape[1]):  # k passes over (M, n): cheaper than an (M, n, k) array
        found |= values == choices[:, j : j + 1]
    return found


def _rebuild_kind(vtk_type: int, faces: np.ndarray, sizes: np.ndarray):
    """(M, k) VTK-ordered vertices of M cells of one kind from their (M, F, 4) outward faces,
    and (M,) whether the faces close up into that kind of cell.

    The base face (the first triangle of a tetrahedron or wedge, the first quad of a pyramid
    or hexahedron) gives the first vertices, turned to VTK's orientation (VTK's wedge base
    faces out, the other kinds' face in); a tetrahedron's or pyramid's apex is its vertex off
    the base, a wedge's or hexahedron's opposite vertices are each base vertex's neighbour
    along its one edge off the base.
    """
    m = len(faces)
    rows = np.arange(m)
    k = 4 if vtk_type in (VTK_PYRAMID, VTK_HEXAHEDRON) else 3
    base = faces[rows, np.argmax(sizes == k, axis=1), :k]
    if vtk_type != VTK_WEDGE:
        base = base[:, [0, *range(k - 1, 0, -1)]]
    vertices = faces.reshape(m, -1)
    in_base = _one_of(vertices, base)
    closed = _distinct_count(vertices) == VTK_CELL_SIZES[vtk_type]
    if vtk_type in (VTK_TETRA, VTK_PYRAMID):
        apex = vertices[rows, np.argmax((vertices != _NONE) & ~in_base, axis=1)]
        return np.concatenate([base, apex[:, None]], axis=1), closed
    # Every face's edges, both ways: (vertex, next vertex) around each face.
    following = np.where(np.arange(4) + 1 < sizes[..., None], np.roll(faces, -1, axis=2), faces[..., :1])
    following = np.where(faces == _NONE, _NONE, following)
    starts = np.concatenate([faces, following], axis=1).reshape(m, -1)
    ends = np.concatenate([following, faces], axis=1).reshape(m, -1)
    end_off_base = (ends != _NONE) & ~_one_of(ends, base)
    opposite = np.empty_like(base)
    for j in range(k):
        along = (starts == base[:, j : j + 1]) & end_off_base
        lowest = np.where(along, ends, _NONE).min(axis=1)
        closed &= along.any(axis=1) & (lowest == np.where(along, ends, -1).max(axis=1))
        opposite[:, j] = lowest
    closed &= _distinct_count(opposite) == k
    return np.concatenate([base, opposite], axis=1), closed


def _read_polyhedra(sections, zone_cells: _ZoneCells, version: int) -> None:
    """NFACE_n cells of a zone, rebuilt from the zone's NGON_n faces as tetrahedra, pyramids,
    wedges and hexahedra; any other polyhedron is refused, naming its cell."""
    ngon, nface = [], []
    for section, where in sections:
        code = _element_code(section, where, version)
        if code not in (NGON_N, NFACE_N):
            continue
        start, end = _element_range(section, where)
        connectivity = _connectivity(section, where)
        offsets = _section_offsets(section, connectivity, end - start + 1, lambda n, i: n, where)
        if "ElementStartOffset" not in section:  # pre-CGNS 4: each element's count before its entries
            keep = np.ones(len(connectivity), dtype=bool)
            keep[offsets[:-1]] = False
            connectivity, offsets = connectivity[keep], offsets - np.arange(len(offsets))
        (ngon if code == NGON_N else nface).append((start, end, connectivity, offsets, where))
    if not nface:
        return
    # Every face by its element number: NGON_n sections laid end to end.
    first_face = min((start for start, *_ in ngon), default=1)
    last_face = max((end for _, end, *_ in ngon), default=0)
    face_index_of = np.full(max(last_face - first_face + 1, 0), -1, dtype=np.int64)
    face_vertices, face_offsets, count = [], [np.zeros(1, dtype=np.int64)], 0
    for start, end, connectivity, offsets, _where in ngon:
        face_index_of[start - first_face : end - first_face + 1] = count + np.arange(end - start + 1)
        face_offsets.append(offsets[1:] + sum(len(v) for v in face_vertices))
        face_vertices.append(connectivity - 1)
        count += end - start + 1
    face_vertices = np.concatenate(face_vertices) if face_vertices else np.zeros(0, dtype=np.int64)
    face_offsets = np.concatenate(face_offsets)
    for start, _end, refs, offsets, where in nface:
        ids = start + np.arange(len(offsets) - 1)
        position = np.abs(refs) - first_face
        known = (position >= 0) & (position < len(face_index_of))
        face_index = np.where(known, face_index_of[np.where(known, position, 0)], -1)
        if (face_index < 0).any():
            ref = int(np.argmax(face_index < 0))
            cell = int(ids[np.searchsorted(offsets, ref, "right") - 1])
            raise ReaderError(f"{where}: cell {cell} refers to face {int(refs[ref])}, which no NGON_n section defines")
        faces, sizes = _outward_faces(face_vertices, face_offsets, face_index, refs > 0)
        n_faces = np.diff(offsets)
        cell_of_ref = np.repeat(np.arange(len(ids)), n_faces)
        shape = (np.bincount(cell_of_ref, sizes == 3, len(ids)), np.bincount(cell_of_ref, sizes == 4, len(ids)))
        kinds = np.full(len(ids), -1)
        for (triangles, quads), vtk_type in _POLYHEDRA.items():
            kinds[(shape[0] == triangles) & (shape[1] == quads) & (n_faces == triangles + quads)] = vtk_type
        if (kinds < 0).any():
            cell = int(np.argmax(kinds < 0))
            face_sizes = ", ".join(str(n) for n in np.diff(face_offsets)[face_index[offsets[cell] : offsets[cell + 1]]])
            raise ReaderError(
                f"{where}: cell {int(ids[cell])} is a polyhedron with {int(n_faces[cell])} faces of {face_sizes} "
                f"vertices, not a tetrahedron, pyramid, wedge or hexahedron (the only polyhedra rendered)"
            )
        for vtk_type in np.unique(kinds).tolist():
            cells = np.flatnonzero(kinds == vtk_type)
            refs_of = offsets[cells][:, None] + np.arange(n_faces[cells[0]])
            corners, closed = _rebuild_kind(vtk_type, faces[refs_of], sizes[refs_of])
            if not closed.all():
                cell = int(ids[cells[np.argmin(closed)]])
                raise ReaderError(
                    f"{where}: cell {cell} has the faces of a {_POLYHEDRON_NAMES[vtk_type]}, "
                    f"but they do not close up into one"
                )
            zone_cells.add_rebuilt(vtk_type, ids[cells], corners, where)


def _unstructured_zone(zone, name: str, source: str, where: str, version: int) -> tuple[VolumeData, np.ndarray]:
    size = np.ravel(_data(zone, where)).astype(np.int64)
    n_vertices, n_cells = int(size[0]), int(size[1])
    points = _coordinates(zone, n_vertices, where)
    zone_cells = _ZoneCells(n_vertices)
    sections = [(s, f"{where}, section {_node_name(s)!r}") for s in _children(zone, "Elements_t")]
    for section, section_where in sections:
        _read_section(section, zone_cells, section_where, version)
    _read_polyhedra(sections, zone_cells, version)
    if not zone_cells.blocks:
        found = ", ".join(sorted(zone_cells.skipped)) or "no element sections"
        raise NoVolumeCells(f"{where}: no volume elements (found {found})")
    warnings = [
        f"{Path(source).name}: zone {name!r}: {count} {kind} elements reduced to their corner vertices"
        for kind, count in zone_cells.reduced.items()
    ]
    if zone_cells.skipped:
        warnings.append(
            f"{Path(source).name}: zone {name!r}: non-volume elements skipped: {', '.join(sorted(zone_cells.skipped))}"
        )
    cells, cell_types, offsets = cell_layout(zone_cells.blocks)
    element_ids = np.concatenate(zone_cells.element_ids)
    # Cell-centred arrays follow the volume elements in element-number order.
    cell_index = np.argsort(np.argsort(element_ids, kind="stable"), kind="stable")
    if len(element_ids) != n_cells:
        warnings.append(
            f"{Path(source).name}: zone {name!r}: {len(element_ids)} volume elements, "
            f"the zone's size says {n_cells} cells"
        )
    volume = VolumeData(
        points=points,
        cells=cells,
        cell_types=cell_types,
        offsets=offsets,
        point_fields={},
        cell_fields={},
        source=where,
        warnings=warnings,
    )
    return volume, cell_index


def _structured_zone(zone, where: str, tets: bool) -> tuple[VolumeData, np.ndarray]:
    size = np.ravel(_data(zone, where)).astype(np.int64)
    if size.size != 9:
        raise ReaderError(f"{where}: structured zone of index dimension {size.size // 3}; only 3-D grids hold volumes")
    ni, nj, nk = (int(v) for v in size[:3])
    points = _coordinates(zone, ni * nj * nk, where, shape=(nk, nj, ni))
    volume = structured_volume(points, (ni, nj, nk), {}, where, tets=tets)
    n_hexes = (ni - 1) * (nj - 1) * (nk - 1)
    # A hexahedron's 5 tetrahedra are consecutive (structured.split_hexes_into_five_tets).
    cell_index = np.repeat(np.arange(n_hexes), 5) if tets else np.arange(n_hexes)
    return volume, cell_index


def _grid_location(solution, where: str) -> str:
    nodes = _children(solution, "GridLocation_t")
    return as_text(_data(nodes[0], where)) if nodes else "Vertex"


def _without_rind(values: np.ndarray, rind: np.ndarray, shape: tuple[int, int, int], name: str, where: str):
    """A structured array less its rind planes (ghost layers around the grid; Rind_t data:
    the i, j and k layers below and above, numpy axes being k, j, i)."""
    below, above = rind[0::2][::-1], rind[1::2][::-1]
    padded = tuple(int(n + b + a) for n, b, a in zip(shape, below, above))
    if values.shape != padded:
        raise ReaderError(
            f"{where}: field {name!r} has shape {values.shape}; with its rind planes "
            f"{rind.tolist()} the grid's {shape} needs {padded}"
        )
    return values[tuple(slice(int(b), int(b) + n) for n, b in zip(shape, below))]


def _zone_fields(solution, volume: VolumeData, cell_index: np.ndarray, grid_shape, where: str, warnings):
    """(point fields, cell fields) of a zone's FlowSolution_t node; `cell_index` gives each
    cell of `volume` its place in the cell-centred arrays; `grid_shape` is a structured
    zone's (nk, nj, ni) (None for an unstructured one), whose rind planes are cut off."""
    location = _grid_location(solution, where)
    where = f"{where}, solution {_node_name(solution)!r}"
    if location not in ("Vertex", "CellCenter"):
        warnings.append(f"{where}: GridLocation {location} skipped (Vertex and CellCenter are read)")
        return {}, {}
    point_fields, cell_fields = {}, {}
    count = volume.n_points if location == "Vertex" else int(cell_index.max()) + 1
    rind_nodes = _children(solution, "Rind_t")
    rind = np.ravel(_data(rind_nodes[0], where)).astype(np.int64) if rind_nodes else None
    for array in _children(solution, "DataArray_t"):
        name = _node_name(array)
        values = np.asarray(_data(array, where))
        if not np.issubdtype(values.dtype, np.number):
            warnings.append(f"{where}: field {name!r} is not numeric; skipped")
            continue
        if rind is not None and rind.any() and grid_shape is not None:
            shape = grid_shape if location == "Vertex" else tuple(n - 1 for n in grid_shape)
            values = _without_rind(values, rind, shape, name, where)
        if values.size != count:
            unread = " (it has Rind planes, read in structured zones only)" if rind is not None and rind.any() else ""
            raise ReaderError(
                f"{where}: field {name!r} has {values.size} values, the zone has {count} "
                f"{'vertices' if location == 'Vertex' else 'cells'}{unread}"
            )
        values = field_values(values.ravel())  # float32 as stored: the core adopts it
        if location == "Vertex":
            point_fields[name] = values
        else:
            cell_fields[name] = values[cell_index]
    return point_fields, cell_fields


def _zone_blocks(volume: VolumeData) -> list[tuple[int, np.ndarray, np.ndarray]]:
    """(VTK type, connectivity, the cells' numbers in the zone) of each kind of cell in a zone."""
    if volume.cell_types is None:
        kind = VTK_TETRA if volume.cells.shape[1] == 4 else VTK_HEXAHEDRON
        return [(kind, volume.cells, np.arange(volume.n_cells))]
    kinds, first = np.unique(volume.cell_types, return_index=True)
    blocks = []
    for vtk_type in kinds[np.argsort(first)].tolist():  # in order of first appearance
        rows = np.flatnonzero(volume.cell_types == vtk_type)
        corners = volume.offsets[rows][:, None] + np.arange(VTK_CELL_SIZES[vtk_type])
        blocks.append((vtk_type, volume.cells[corners], rows))
    return blocks


def _merge(zones: list[tuple[str, VolumeData, dict, dict]], source: str, warnings: list[str]) -> VolumeData:
    """One volume of several zones' volumes and fields; each zone keeps its own points.

    A field is taken by name from every zone; where a zone lacks it, NaN (transparent)."""
    blocks, cell_orders, first_point = [], [], 0
    for _name, volume, _point_fields, _cell_fields in zones:
        zone_blocks = _zone_blocks(volume)
        blocks += [(vtk_type, conn + first_point) for vtk_type, conn, _rows in zone_blocks]
        cell_orders.append(np.concatenate([rows for _type, _conn, rows in zone_blocks]))
        first_point += volume.n_points

    def merged(kind: str) -> dict[str, np.ndarray]:
        index = 2 if kind == "point" else 3
        fields = {}
        for name in dict.fromkeys(n for zone in zones for n in zone[index]):
            parts = []
            for zone, order in zip(zones, cell_orders):
                zone_name, volume = zone[0], zone[1]
                values = zone[index].get(name)
                if values is None:
                    warnings.append(
                        f"{Path(source).name}: zone {zone_name!r} has no {kind} field {name!r}; "
                        f"NaN there (renders transparent)"
                    )
                    values = np.full(volume.n_points if kind == "point" else volume.n_cells, np.nan)
                parts.append(values if kind == "point" else values[order])
            fields[name] = np.concatenate(parts)
        return fields

    cells, cell_types, offsets = cell_layout(blocks)
    return VolumeData(
        points=np.concatenate([zone[1].points for zone in zones]),
        cells=cells,
        cell_types=cell_types,
        offsets=offsets,
        point_fields=merged("point"),
        cell_fields=merged("cell"),
        source=source,
        warnings=warnings,
    )


def _check_signature(path: Path) -> None:
    try:
        with open(path, "rb") as f:
            head = f.read(ADF_SIGNATURE_AT + len(ADF_SIGNATURE))
    except OSError as exc:
        raise ReaderError(f"{path}: cannot read it ({exc.strerror or exc})") from exc
    if head[ADF_SIGNATURE_AT:] == ADF_SIGNATURE:
        raise ReaderError(
            f"{path}: a CGNS file in the older ADF format (as ANSYS CFX and CGNS 2 write it); only HDF5 CGNS "
            f"files are read. Convert it with the CGNS tools: 'adf2hdf {path.name}' (in place) or "
            f"'cgnsconvert -h {path.name} {path.stem}_hdf5.cgns'"
        )
    if not head.startswith(HDF5_SIGNATURE):
        raise ReaderError(f"{path}: not a CGNS file (it starts with neither the HDF5 nor the ADF signature)")


@contextlib.contextmanager
def _opened(path: Path):
    """The root node of a CGNS/HDF5 file; any failure to read it is a ReaderError naming it."""
    if not path.is_file():
        raise ReaderError(f"{path}: no such file")
    _check_signature(path)
    h5py = import_h5py(path, "reading CGNS")
    try:
        with h5py.File(path, "r") as root:
            yield root
    except ReaderError:
        raise
    except CORRUPT_FILE_ERRORS as exc:
        raise ReaderError(
            f"{path}: cannot read it as CGNS/HDF5 (truncated or corrupt file?): {type(exc).__name__}: {exc}"
        ) from exc


def read_cgns(path, base=None, solution=None, tets: bool = False) -> VolumeData:
    """The volume cells and fields of a CGNS (HDF5) file's base, as one `VolumeData`.

    `base` and `solution` name the CGNSBase_t and FlowSolution_t to read (None: the first
    of each); an unknown name is an error listing the available ones. `tets=True` splits
    structured zones into 5 tetrahedra per hexahedron.
    """
    path = Path(path)
    with _opened(path) as root:
        return _read_base(root, path, base, solution, tets)


def cgns_bases_and_solutions(path) -> dict[str, list[str]]:
    """{base name: the FlowSolution_t names of its zones, in file order}, what `read_cgns`'s
    `base` and `solution` choose from."""
    path = Path(path)
    with _opened(path) as root:
        return {_node_name(b): _solution_names(_children(b, "Zone_t")) for b in _children(root, "CGNSBase_t")}


def _solution_names(zones) -> list[str]:
    return list(dict.fromkeys(_node_name(s) for z in zones for s in _children(z, "FlowSolution_t")))


def _library_version(root) -> int:
    """1000 x the file's CGNSLibraryVersion, rounded as the CGNS library does (cg_open);
    0 when the file has none."""
    node = next(iter(_children(root, "CGNSLibraryVersion_t")), None)
    values = np.ravel(node[" data"][()]) if node is not None and " data" in node else ()
    return int(1000.0 * float(values[0]) + 0.5) if len(values) else 0


def _read_base(root, path: Path, base_name, solution_name, tets: bool) -> VolumeData:
    source = str(path)
    base = _selected(_children(root, "CGNSBase_t"), base_name, "base (CGNSBase_t)", source)
    where_base = f"{source}: base {_node_name(base)!r}"
    cell_dim = int(np.ravel(_data(base, where_base))[0])
    if cell_dim != 3:
        raise ReaderError(f"{where_base} has cell dimension {cell_dim}; only 3-D (volume) bases are read")
    zone_nodes = _children(base, "Zone_t")
    if not zone_nodes:
        raise ReaderError(f"{where_base} has no zones")
    names = _solution_names(zone_nodes)
    if solution_name is not None and solution_name not in names:
        raise ReaderError(
            f"{where_base}: no solution {solution_name!r}; available: {', '.join(map(repr, names)) or 'none'}"
        )
    chosen = solution_name if solution_name is not None else (names[0] if names else None)
    version = _library_version(root)
    warnings = []
    if len(names) > 1:
        warnings.append(
            f"{path.name}: solution {chosen!r} read; the file also has "
            f"{', '.join(repr(n) for n in names if n != chosen)} (choose with solution=)"
        )
    zones = []
    for zone in zone_nodes:
        name = _node_name(zone)
        where = f"{where_base}, zone {name!r}"
        kind = _zone_type(zone, where)
        if kind == "Structured":
            volume, cell_index = _structured_zone(zone, where, tets)
            ni, nj, nk = (int(n) for n in np.ravel(_data(zone, where))[:3])
            grid_shape = (nk, nj, ni)
        elif kind == "Unstructured":
            volume, cell_index = _unstructured_zone(zone, name, source, where, version)
            grid_shape = None
        else:
            raise ReaderError(f"{where}: ZoneType {kind!r} (Structured or Unstructured expected)")
        warnings += volume.warnings
        point_fields, cell_fields = {}, {}
        solutions = [s for s in _children(zone, "FlowSolution_t") if _node_name(s) == chosen]
        if chosen is not None and not solutions:
            warnings.append(f"{path.name}: zone {name!r} has no solution {chosen!r}")
        if solutions:
            point_fields, cell_fields = _zone_fields(solutions[0], volume, cell_index, grid_shape, where, warnings)
        zones.append((name, volume, point_fields, cell_fields))
    return _merge(zones, source, warnings)
