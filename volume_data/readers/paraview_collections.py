"""ParaView's collections: a .pvd (a time series of pieces) and a .vtm (a multiblock data set),
XML files that name other VTK files, each read by `read_volume`.

* .pvd (ParaView's "Collection"): ``<DataSet timestep=".." part=".." file=".."/>`` entries.
  Its time steps are the distinct timesteps in increasing order (an entry without one is at
  0, as in ParaView); step i is read as the pieces at the i-th timestep, several parts of
  one timestep merged into one volume.
* .vtm (vtkMultiBlockDataSet): nested ``<Block>`` elements whose leaves are ``<DataSet>``
  entries (one block each) and ``<Piece>`` elements (a vtkMultiPieceDataSet: one block of
  several DataSets). A DataSet without a file is an empty block and is skipped. A block is
  named by the path of names (the index where a block has none) from the root: "solid/wall".

Pieces and blocks without volume cells (a fault surface, foamToVTK's boundary patches) are
skipped with a note naming them; only a collection (or a block asked for) with no volume
cells at all is refused, naming it.

Pieces are named relative to the collection's folder, and read where `locate` finds them
(piece_folders.py: where named, or where a packer moved them). Merged pieces share the points they
have in common (bit-identical coordinates, as the pieces of one partitioned mesh have along
their cuts), so that rays cross from piece to piece inside one mesh, not in and out of
touching boundaries.

Every failure (bad XML, no DataSet, a missing or unreadable piece, an unknown block or step)
raises `ReaderError` naming the collection and, where one is at fault, the piece.
"""

from __future__ import annotations

import dataclasses
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import numpy as np

from .piece_folders import Locate, nested, piece_locator
from ..volume import VTK_CELL_SIZES, VTK_HEXAHEDRON, VTK_TETRA, NoVolumeCells, ReaderError, VolumeData


@dataclasses.dataclass(frozen=True)
class Block:
    name: str  # the path of names from the root, "solid/wall"
    files: tuple[Path, ...]  # its pieces, merged into one volume


def _root(path: Path, file_type: str, what: str) -> ElementTree.Element:
    """The collection's element under <VTKFile type=file_type>."""
    try:
        tree = ElementTree.parse(path)
    except ElementTree.ParseError as error:
        raise ReaderError(f"{path}: not a {what}: bad XML ({error})") from None
    except OSError as error:
        raise ReaderError(f"{path}: cannot read it ({error.strerror or error})") from None
    root = tree.getroot()
    if root.tag != "VTKFile" or root.get("type") != file_type:
        found = f"<{root.tag} type={root.get('type')!r}>" if root.tag == "VTKFile" else f"<{root.tag}>"
        raise ReaderError(f"{path}: not a {what}: expected <VTKFile type={file_type!r}>, found {found}")
    collection = root.find(file_type)
    if collection is None:
        raise ReaderError(f"{path}: not a {what}: no <{file_type}> element")
    return collection


def _number(path: Path, entry: ElementTree.Element, attribute: str, kind, default):
    text = entry.get(attribute)
    if text is None or text.strip() == "":
        return default
    try:
        return kind(text)
    except ValueError:
        raise ReaderError(f"{path}: DataSet {entry.get('file')!r} has {attribute}={text!r}, not a number") from None


# --- .pvd ------------------------------------------------------------------------------------


def _pvd_entries(path) -> list[tuple[float, int, Path]]:
    """(timestep, part, piece file) of each DataSet of the .pvd, in file order."""
    path = Path(path)
    entries = []
    for entry in _root(path, "Collection", "ParaView collection (.pvd)").iter("DataSet"):
        file = entry.get("file")
        if not file:
            raise ReaderError(f"{path}: DataSet number {len(entries)} names no file")
        entries.append(
            (_number(path, entry, "timestep", float, 0.0), _number(path, entry, "part", int, 0), path.parent / file)
        )
    if not entries:
        raise ReaderError(f"{path}: the ParaView collection has no DataSet")
    return entries


def pvd_time_steps(path) -> list[float]:
    """The .pvd's distinct timesteps, increasing: step i is the i-th."""
    return sorted({timestep for timestep, _, _ in _pvd_entries(path)})


def pvd_step_files(path, step: int) -> list[Path]:
    """The pieces of the .pvd's time step `step` (an index into `pvd_time_steps`), by part."""
    entries = _pvd_entries(path)
    steps = sorted({timestep for timestep, _, _ in entries})
    if not 0 <= step < len(steps):
        raise ReaderError(f"{path}: no time step {step}; the collection has {len(steps)} (0 to {len(steps) - 1})")
    return [file for timestep, _, file in sorted(entries, key=lambda e: e[1]) if timestep == steps[step]]


def read_pvd(path, step: int = 0, tets: bool = False, locate: Locate | None = None) -> VolumeData:
    """Time step `step` of the .pvd: its pieces merged into one volume."""
    return _read_pieces(Path(path), pvd_step_files(path, step), tets, locate)


# --- .vtm ------------------------------------------------------------------------------------


def _blocks_below(path: Path, element: ElementTree.Element, prefix: str, found: list[Block]) -> None:
    for child in element:
        name = prefix + (child.get("name") or f"block {child.get('index', len(found))}")
        if child.tag == "Block":
            _blocks_below(path, child, name + "/", found)
        elif child.tag == "Piece":
            files = tuple(path.parent / d.get("file") for d in child.iter("DataSet") if d.get("file"))
            if files:
                found.append(Block(name, files))
        elif child.tag == "DataSet" and child.get("file"):
            found.append(Block(name, (path.parent / child.get("file"),)))


def vtm_blocks(path) -> list[Block]:
    """The .vtm's blocks holding a piece, in file order (empty blocks left out)."""
    path = Path(path)
    root = _root(path, "vtkMultiBlockDataSet", "VTK multiblock file (.vtm)")
    found: list[Block] = []
    _blocks_below(path, root, "", found)
    if not found:
        raise ReaderError(f"{path}: the multiblock file has no DataSet naming a file (every block is empty)")
    return found


def vtm_block_files(path, block: str | None) -> list[Path]:
    """The pieces of the .vtm's block named `block`, or of every block when it is None."""
    blocks = vtm_blocks(path)
    if block is None:
        return [file for b in blocks for file in b.files]
    chosen = [b for b in blocks if b.name == block]
    if not chosen:
        names = ", ".join(repr(b.name) for b in blocks)
        raise ReaderError(f"{path}: no block {block!r}; its blocks: {names}")
    return list(chosen[0].files)


def read_vtm(path, block: str | None = None, tets: bool = False, locate: Locate | None = None) -> VolumeData:
    """The .vtm's block named `block` (see `vtm_blocks`), or every block merged when None."""
    if block is not None:
        return _read_pieces(Path(path), vtm_block_files(path, block), tets, locate, f"block {block!r} of {path}")
    blocks = vtm_blocks(path)
    return _read_pieces(
        Path(path),
        [file for b in blocks for file in b.files],
        tets,
        locate,
        of={file: f"block {b.name!r}" for b in blocks for file in b.files},
    )


def read_vtm_blocks(
    path, tets: bool = False, locate: Locate | None = None
) -> tuple[list[tuple[str, VolumeData]], list[str]]:
    """([(block name, its volume)] of each block of the .vtm holding volume cells, notes
    naming the blocks skipped for having none); refused when no block has any."""
    path = Path(path)
    kept, skipped = [], []
    for block in vtm_blocks(path):
        try:
            kept.append((block.name, read_vtm(path, block.name, tets, locate)))
        except NoVolumeCells:
            skipped.append(block.name)
    if not kept:
        raise NoVolumeCells(f"{path}: no volume cells in any of its blocks ({', '.join(map(repr, skipped))})")
    notes = [f"{path.name}: block {name!r} has no volume cells; skipped" for name in skipped]
    return kept, notes


# --- pieces ----------------------------------------------------------------------------------


def _read_pieces(
    collection: Path,
    named: list[Path],
    tets: bool,
    locate: Locate | None,
    what: str | None = None,
    of: dict | None = None,
) -> VolumeData:
    """The pieces `named` of `collection` (read where `locate` finds them) merged into one
    volume; those without volume cells skipped with a note (naming the piece, and its block
    from `of` {file as named: block}). `what` names the part of the collection they make (a
    block) in the error when none has any."""
    # Imported here: the package's read_volume dispatches to this module, and a piece may be
    # any format it reads (a .pvd's pieces are often .vtm files).
    from . import read_located

    locate = locate or piece_locator(collection)
    volumes, read, skipped = [], [], []
    for name, file in zip(named, [locate(file) for file in named]):
        if not file.is_file():
            raise ReaderError(f"{collection}: its piece {file} is missing")
        try:
            volumes.append(read_located(file, nested(locate, name, file), tets=tets))
            read.append(file)
        except NoVolumeCells as error:
            skipped.append((name, file, error))
        except ReaderError as error:
            raise ReaderError(f"{collection}: its piece {file.name} cannot be read: {error}") from None
    if not volumes:
        reasons = "; ".join(str(error) for _, _, error in skipped)
        raise NoVolumeCells(f"{what or collection}: no volume cells in any of its pieces ({reasons})")
    notes = [
        f"{collection.name}: {(of or {}).get(name, 'piece')} ({file.name}) has no volume cells; skipped"
        for name, file, _ in skipped
    ]
    if len(volumes) > 1:
        volume = merge_volumes(volumes, str(collection))
    else:
        volume = volumes[0]
        # What is said of the volume later (a field it lacks) names the collection the user chose.
        volume.source = f"{collection} (its piece {read[0].name})"
    volume.warnings[:0] = notes
    return volume


def _flat_cells(volume: VolumeData) -> tuple[np.ndarray, np.ndarray]:
    """(VTK cell types, connectivity of every cell in turn) of any of VolumeData's layouts."""
    if volume.cell_types is not None:
        return volume.cell_types, volume.cells
    kind = VTK_TETRA if volume.cells.shape[1] == 4 else VTK_HEXAHEDRON
    return np.full(volume.n_cells, kind, dtype=np.uint8), volume.cells.ravel()


def _merged_fields(volumes, kind: str, index_of, count: int, source: str, warnings: list[str]):
    """Each field of any piece over the merged points or cells: NaN (transparent) in the
    pieces lacking it, and counted in `warnings`. `index_of(i)` places piece i's items."""
    fields = {}
    for name in dict.fromkeys(n for v in volumes for n in getattr(v, f"{kind}_fields")):
        values = np.full(count, np.nan)
        for i, volume in reversed(list(enumerate(volumes))):  # the first piece's value wins
            piece_fields = getattr(volume, f"{kind}_fields")
            if name in piece_fields:
                values[index_of(i)] = piece_fields[name]
        lacking = [Path(v.source).name for v in volumes if name not in getattr(v, f"{kind}_fields")]
        if lacking:
            warnings.append(
                f"{source}: {kind} field {name!r} is missing in {', '.join(lacking)}; NaN there (renders transparent)"
            )
        fields[name] = values
    return fields


def _shared_points(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(the distinct points in lexicographic order, each point's index among them): what
    np.unique(points, axis=0, return_inverse=True) gives, from a lexicographic sort and a
    comparison of neighbours, ten times faster on the millions of points of a large result."""
    order = np.lexsort(points.T[::-1])
    ordered = points[order]
    starts = np.ones(len(points), dtype=bool)
    starts[1:] = np.any(ordered[1:] != ordered[:-1], axis=1)  # -0.0 == 0.0 here, as it should
    inverse = np.empty(len(points), dtype=np.int64)
    inverse[order] = np.cumsum(starts) - 1
    return ordered[starts], inverse


def merge_volumes(volumes: list[VolumeData], source: str) -> VolumeData:
    """One volume of several pieces: points they share merged, cells and fields concatenated."""
    unique, inverse = _shared_points(np.concatenate([v.points for v in volumes]))
    starts = np.cumsum([0] + [v.n_points for v in volumes])
    warnings = [w for v in volumes for w in v.warnings]

    types, connectivity = [], []
    for i, volume in enumerate(volumes):
        piece_types, piece_cells = _flat_cells(volume)
        types.append(piece_types)
        connectivity.append(inverse[piece_cells + starts[i]])
    cell_types = np.concatenate(types)
    cells = np.concatenate(connectivity).astype(np.int64)
    cell_starts = np.cumsum([0] + [v.n_cells for v in volumes])

    point_fields = _merged_fields(
        volumes, "point", lambda i: inverse[starts[i] : starts[i + 1]], len(unique), source, warnings
    )
    for name, values in point_fields.items():
        # Shared points of pieces that disagree: one value is kept, and the user is told.
        stacked = np.concatenate([v.point_fields.get(name, np.full(v.n_points, np.nan)) for v in volumes])
        differ = ~np.isclose(stacked, values[inverse], rtol=0.0, atol=0.0, equal_nan=True)
        differ &= ~np.isnan(stacked)
        if differ.any():
            warnings.append(
                f"{source}: point field {name!r} differs between pieces at {int(differ.sum()):,} "
                f"shared points; the first piece's value is kept"
            )
    cell_fields = _merged_fields(
        volumes, "cell", lambda i: slice(cell_starts[i], cell_starts[i + 1]), len(cell_types), source, warnings
    )

    if len(set(cell_types.tolist())) == 1 and cell_types[0] in (VTK_TETRA, VTK_HEXAHEDRON):
        cells, cell_types, offsets = cells.reshape(-1, VTK_CELL_SIZES[int(cell_types[0])]), None, None
    else:
        sizes = np.zeros(256, dtype=np.int64)
        sizes[list(VTK_CELL_SIZES)] = list(VTK_CELL_SIZES.values())
        offsets = np.concatenate([[0], np.cumsum(sizes[cell_types])]).astype(np.int64)
    return VolumeData(
        points=unique,
        cells=cells,
        cell_types=cell_types,
        offsets=offsets,
        point_fields=point_fields,
        cell_fields=cell_fields,
        source=source,
        warnings=warnings,
    )
