"""Every volume format meshio reads (.vtu, .vtk, .msh, .inp, .med, .xdmf, ...).

Only the volume cells the core renders are kept: tetra, hexahedron, wedge and pyramid
blocks (meshio uses VTK's vertex order for all of them). Surface, line and vertex cells
(boundary triangles, edges, physical points of a Gmsh file) are dropped. Higher-order
cells (tetra10, hexahedron20/27, wedge15/18, pyramid13/14) keep only their corner
vertices, which meshio lists first, and the reduction is reported in `warnings`.

Fields are kept when they are numeric and per point (point_data) or per cell (cell_data,
which meshio stores as one array per cell block; the arrays of the kept blocks are
concatenated in block order, the order of the cells). Scalars keep their name; vector
fields become ``<name>_magnitude``, ``<name>_x``, ``_y`` (and ``_z``); tensors are skipped with a warning.

meshio trusts its input; what it lets through on bad files is caught here: any exception
(or sys.exit) while reading becomes a `ReaderError` naming the file; readers that would
loop forever on a truncated or empty file are stopped (`_StopsAtEndOfFile`,
`_check_tetgen_headers`); a Gmsh or SU2 file cut short is recognised by its missing
``$End...`` line or its element count; malformed cell blocks are refused. `VolumeData`
checks the rest (indices, lengths, coordinates).
"""

from __future__ import annotations

import contextlib
import io
import mmap
import re
from pathlib import Path

import meshio
import numpy as np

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
    vector_fields,
)
from .hdf5 import import_h5py

_VTK_TYPE_OF_MESHIO = {"tetra": VTK_TETRA, "hexahedron": VTK_HEXAHEDRON, "wedge": VTK_WEDGE, "pyramid": VTK_PYRAMID}
_VOLUME_CELL_NAME = re.compile(r"(tetra|hexahedron|wedge|pyramid)(\d*)$")


# meshio's Tecplot, Nastran and Kratos (.mdpa) readers call readline() until they have
# the values the header announced or reach a keyword: at the end of a truncated file
# readline() returns an empty line forever and the read never ends. Each is handed a
# guarded stream, opened in the mode it would open the file in, instead of the path.
_FORMATS_THAT_LOOP_AT_EOF = {"tecplot": "r", "nastran": "r", "mdpa": "rb"}

# Formats that hold surfaces only are refused before reading: there is nothing to render,
# and meshio's PLY reader loops forever on a truncated header, its WKT reader backtracks
# for ever on a truncated triangle list.
_SURFACE_ONLY_FORMATS = {"obj", "ply", "stl", "wkt", "svg"}

# Formats meshio reads with h5py (its XDMF reader imports it for every data item, inline ones
# too): an h5py that cannot load is said so before meshio's failure would blame the file.
_FORMATS_READ_WITH_H5PY = {"med", "h5m", "xdmf"}

# The largest part of meshio's own printed diagnosis quoted in an error message.
_PRINTED_CHARS_QUOTED = 300


class _StopsAtEndOfFile:
    """A file mixin: readline() raises EOFError when asked for lines past the end again and again."""

    # Readers legitimately read an empty line once or twice to find the end; the loops
    # above do it millions of times a second.
    EOF_READS_ALLOWED = 1000

    def readline(self, size=-1):
        line = super().readline(size)
        if line:
            self._reads_at_eof = 0
        else:
            self._reads_at_eof = getattr(self, "_reads_at_eof", 0) + 1
            if self._reads_at_eof > self.EOF_READS_ALLOWED:
                raise EOFError("the file ends before the data its header announces")
        return line


class _GuardedText(_StopsAtEndOfFile, io.TextIOWrapper):
    pass


class _GuardedBinary(_StopsAtEndOfFile, io.BufferedReader):
    pass  # a real file underneath, so numpy.fromfile still reads from it


def _guarded_stream(path: Path, mode: str):
    raw = io.FileIO(path, "r")
    return _GuardedBinary(raw) if mode == "rb" else _GuardedText(io.BufferedReader(raw), encoding="utf-8")


def _meshio_format(path: Path) -> str | None:
    formats = meshio.extension_to_filetypes.get(path.suffix.lower(), [])
    return formats[0] if len(formats) == 1 else None


def _check_gmsh_complete(path: Path) -> None:
    """A Gmsh file (ASCII or binary) ends with the ``$End<Name>`` line of a ``$<Name>`` section.

    meshio reads Gmsh sections until the end of the file, so a file cut inside a section or
    inside its end line would silently lose that section and the ones after it (often the
    fields). A cut exactly between two sections leaves a valid, shorter file.
    """
    try:
        with open(path, "rb") as f:
            if f.read(11) != b"$MeshFormat":
                return
            with mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as data:
                tail = data[max(0, len(data) - 256) :].rstrip()
                last = re.search(rb"(?:^|\n)\$End(\w+)$", tail)
                # The section must have been opened: "$EndElem" is a cut inside "$EndElements".
                complete = last is not None and data.rfind(b"$" + last.group(1) + b"\n") >= 0
    except OSError as exc:
        raise ReaderError(f"{path}: cannot read it ({exc.strerror or exc})") from exc
    if not complete:
        raise ReaderError(f"{path}: Gmsh file truncated: it does not end with the $End line of a section")


def _check_su2_count(path: Path, n_volume_cells: int) -> None:
    """An SU2 file's NELEM= line counts its volume elements; meshio reads fewer without
    complaint when the file was cut inside the element list."""
    with open(path, "rb") as f, mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as data:
        found = re.search(rb"^\s*NELEM\s*=\s*(\d+)", data, re.MULTILINE)
        declared = int(found.group(1)) if found else 0
    if declared > n_volume_cells:
        raise ReaderError(
            f"{path}: SU2 file truncated: NELEM says {declared} elements, the file holds {n_volume_cells}"
        )


def _check_tetgen_headers(path: Path) -> None:
    """meshio's TetGen reader skips blank and comment lines to find the header of the .node
    and .ele files, and never stops in a file that has none (an empty one)."""
    for part in (path.with_suffix(".node"), path.with_suffix(".ele")):
        try:
            with open(part, "rb") as f:
                has_header = any(line.strip() and not line.lstrip().startswith(b"#") for line in f)
        except OSError as exc:
            raise ReaderError(f"{path}: cannot read its TetGen file {part.name} ({exc.strerror or exc})") from exc
        if not has_header:
            raise ReaderError(f"{path}: the TetGen file {part.name} has no header line (empty or truncated)")


def _check_before_reading(path: Path, meshio_format: str | None) -> None:
    """Refuse, before meshio sees them, the files it would hang on or read wrongly."""
    if meshio_format in _SURFACE_ONLY_FORMATS:
        raise NoVolumeCells(f"{path}: {meshio_format.upper()} files hold surfaces only, no volume cells")
    if meshio_format == "tetgen":
        _check_tetgen_headers(path)
    if meshio_format in _FORMATS_READ_WITH_H5PY:
        import_h5py(path, f"reading {meshio_format.upper()}")
    _check_gmsh_complete(path)  # .msh is Gmsh's or ANSYS's: known by its first line


def _read_with_meshio(path: Path, meshio_format: str | None) -> meshio.Mesh:
    if meshio_format in _FORMATS_THAT_LOOP_AT_EOF:
        with _guarded_stream(path, _FORMATS_THAT_LOOP_AT_EOF[meshio_format]) as stream:
            return meshio.read(stream, file_format=meshio_format)
    return meshio.read(path)


def _failure(exc: BaseException, printed: str) -> str:
    """What went wrong, for a message: meshio's exception and what it printed."""
    if isinstance(exc, ImportError):
        return f"reading this format needs the Python module {exc.name or exc}, which is not installed"
    printed = " ".join(printed.split())[:_PRINTED_CHARS_QUOTED]
    if isinstance(exc, SystemExit):  # meshio printed its diagnosis, then exited
        detail = printed or "meshio gave up on it"
    elif isinstance(exc, KeyError) and exc.args:
        # Readers of files that number their nodes (Abaqus, Nastran, FLAC3D) look each
        # element's node up by number: the key is the number nobody defined.
        detail = f"it refers to {exc.args[0]}, which the file does not define (KeyError)"
    else:
        detail = f"{type(exc).__name__}: {exc}" + (f" ({printed})" if printed else "")
    return f"meshio cannot read it (truncated or corrupt file?): {detail}"


def _connectivity(block, path: Path) -> np.ndarray:
    """A cell block's (M, k) integer connectivity; malformed blocks are refused."""
    data = np.asarray(block.data)
    if data.ndim != 2 or not np.issubdtype(data.dtype, np.integer):
        raise ReaderError(
            f"{path}: the {block.type} cells are malformed (connectivity of shape {data.shape}, "
            f"type {data.dtype}); truncated or corrupt file?"
        )
    return data


def _volume_cell_type(meshio_type: str) -> int | None:
    """VTK id of a meshio volume cell type, linear or higher order; None for other cells."""
    match = _VOLUME_CELL_NAME.match(meshio_type)
    return _VTK_TYPE_OF_MESHIO[match.group(1)] if match else None


def _scalar_fields(data: dict, kind: str, source: str, warnings: list[str]) -> dict[str, np.ndarray]:
    """1-D fields from meshio arrays in `field_values`' types: scalars as they are, vectors as their magnitudes and components."""
    fields = {}
    for name, values in data.items():
        values = np.asarray(values)
        if not np.issubdtype(values.dtype, np.number):
            warnings.append(f"{source}: {kind} field {name!r} is not numeric; skipped")
        elif values.ndim == 1 or (values.ndim == 2 and values.shape[1] == 1):
            fields[name] = field_values(values.reshape(-1))
        elif values.ndim == 2 and values.shape[1] <= 3:
            fields.update(vector_fields(name, values))
        else:
            warnings.append(f"{source}: {kind} field {name!r} has shape {values.shape[1:]} per item; skipped")
    return fields


def read_meshio(path) -> VolumeData:
    """The volume cells and scalar fields of any file meshio can read, as a `VolumeData`."""
    path = Path(path)
    if not path.is_file():
        raise ReaderError(f"{path}: no such file")
    # meshio's readers raise anything from ReadError to KeyError on bad input, print their
    # diagnosis, and for some formats end with sys.exit(1), which must not reach Blender.
    meshio_format = _meshio_format(path)
    _check_before_reading(path, meshio_format)
    chatter = io.StringIO()
    try:
        with contextlib.redirect_stdout(chatter), contextlib.redirect_stderr(chatter):
            mesh = _read_with_meshio(path, meshio_format)
    except (Exception, SystemExit) as exc:
        raise ReaderError(f"{path}: {_failure(exc, chatter.getvalue())}") from exc

    source = str(path)
    warnings: list[str] = []
    kept_blocks, volume_blocks = [], []
    for index, block in enumerate(mesh.cells):
        vtk_type = _volume_cell_type(block.type)
        if vtk_type is None:
            continue
        corners = VTK_CELL_SIZES[vtk_type]
        data = _connectivity(block, path)
        if data.shape[1] < corners:
            raise ReaderError(f"{path}: {block.type} cells with {data.shape[1]} vertices each, need {corners}")
        if data.shape[1] != corners:
            warnings.append(f"{path.name}: {len(data)} {block.type} cells reduced to their {corners} corner vertices")
        kept_blocks.append(index)
        volume_blocks.append((vtk_type, data[:, :corners]))
    if not kept_blocks:
        found = ", ".join(sorted({block.type for block in mesh.cells})) or "no cells"
        raise NoVolumeCells(f"{path}: no volume cells (tetra, hexahedron, wedge, pyramid); found {found}")
    dropped = sorted({block.type for i, block in enumerate(mesh.cells) if i not in kept_blocks})
    if dropped:
        warnings.append(f"{path.name}: non-volume cells dropped: {', '.join(dropped)}")
    if meshio_format == "su2":
        _check_su2_count(path, sum(len(data) for _, data in volume_blocks))
    cells, cell_types, offsets = cell_layout(volume_blocks)

    cell_data = {name: np.concatenate([blocks[i] for i in kept_blocks]) for name, blocks in mesh.cell_data.items()}
    return VolumeData(
        points=np.asarray(mesh.points, dtype=np.float64),
        cells=cells,
        cell_types=cell_types,
        offsets=offsets,
        point_fields=_scalar_fields(mesh.point_data, "point", source, warnings),
        cell_fields=_scalar_fields(cell_data, "cell", source, warnings),
        source=source,
        warnings=warnings,
    )
