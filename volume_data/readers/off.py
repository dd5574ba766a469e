"""Tetrahedral ``.off`` files as distributed with Silva's unstructured datasets (SPX, ...).

Not Geomview's surface OFF, but its volume cousin used by the tetrahedral-rendering
literature (the paper's SPX came in this form, section 4.2). Accepted layout, whitespace
separated, ``#`` starting a comment that runs to the end of the line:

    [OFF]                  optional keyword line, ignored
    n_vertices n_tets      exactly two numbers (three is Geomview's surface header)
    x y z [s]              n_vertices lines; s, when present, becomes point field "scalar"
    [4] i j k l            n_tets lines; a leading 4 (Geomview-style count) is allowed

Whether the vertex lines carry a scalar and whether tet lines carry the count is decided
from the first line of each section and must hold for all lines. Indices are 0-based; a
file whose indices run from 1 to n_vertices is taken as 1-based, shifted, and reported in
`VolumeData.warnings`. Anything else out of range is an error naming the file.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..volume import NoVolumeCells, ReaderError, VolumeData


def _data_lines(text: str) -> list[str]:
    lines = (line.split("#", 1)[0].strip() for line in text.splitlines())
    return [line for line in lines if line]


def _section(lines: list[str], count: int, widths: tuple[int, ...], what: str, path: Path) -> np.ndarray:
    """`count` lines of numbers as a (count, width) float array, width from the first line."""
    if len(lines) < count:
        raise ReaderError(f"{path}: expected {count} {what} lines, found {len(lines)} (truncated file?)")
    width = len(lines[0].split()) if count else widths[0]
    if width not in widths:
        raise ReaderError(f"{path}: {what} lines must have {' or '.join(map(str, widths))} numbers, got {lines[0]!r}")
    try:
        values = np.array(" ".join(lines[:count]).split(), dtype=np.float64)
    except ValueError as exc:
        raise ReaderError(f"{path}: non-numeric {what} data ({exc})") from exc
    if values.size != count * width:
        raise ReaderError(f"{path}: {what} lines do not all have {width} numbers")
    return values.reshape(count, width)


def read_off(path) -> VolumeData:
    """A tetrahedral .off file (format in the module docstring) as a `VolumeData`."""
    path = Path(path)
    try:
        text = path.read_text(errors="strict")
    except (OSError, UnicodeDecodeError) as exc:
        raise ReaderError(f"{path}: cannot read tetrahedral OFF file ({exc})") from exc
    lines = _data_lines(text)
    if lines and lines[0].isalpha():  # optional "OFF" keyword
        lines = lines[1:]
    header = lines[0].split() if lines else []
    if len(header) == 3:
        raise NoVolumeCells(f"{path}: a Geomview surface OFF file ('n_vertices n_faces n_edges'), no volume cells")
    try:
        n_vertices, n_tets = (int(tok) for tok in header)
    except ValueError:
        raise ReaderError(f"{path}: first line must be 'n_vertices n_tets', got {' '.join(header)!r}") from None
    if n_vertices < 0 or n_tets < 0:
        raise ReaderError(f"{path}: first line 'n_vertices n_tets' has a negative count: {' '.join(header)!r}")
    vertices = _section(lines[1:], n_vertices, (3, 4), "vertex", path)
    tet_rows = _section(lines[1 + n_vertices :], n_tets, (4, 5), "tetrahedron", path)
    if tet_rows.shape[1] == 5:
        if np.any(tet_rows[:, 0] != 4):
            raise ReaderError(f"{path}: 5-number tetrahedron lines must start with the count 4")
        tet_rows = tet_rows[:, 1:]
    tets = tet_rows.astype(np.int64)
    if np.any(tets != tet_rows):
        raise ReaderError(f"{path}: tetrahedron indices must be integers")
    warnings = []
    if tets.size and tets.min() >= 1 and tets.max() == n_vertices:
        tets -= 1
        warnings.append(f"{path.name}: indices run from 1 to {n_vertices}; read as 1-based")
    out_of_range = np.argwhere((tets < 0) | (tets >= n_vertices))
    if len(out_of_range):
        row, col = out_of_range[0]
        raise ReaderError(
            f"{path}: tetrahedron {row} has vertex index {int(tets[row, col])}, out of range for {n_vertices} vertices"
        )
    point_fields = {"scalar": vertices[:, 3].copy()} if vertices.shape[1] == 4 else {}
    return VolumeData(
        points=np.ascontiguousarray(vertices[:, :3]),
        cells=tets,
        cell_types=None,
        offsets=None,
        point_fields=point_fields,
        cell_fields={},
        source=str(path),
        warnings=warnings,
    )
