"""Single-block PLOT3D grid (XYZ) and solution (Q) files.

Accepted layout: plain binary without Fortran record markers, either byte order (found by
trying both and keeping the one whose dimensions fit the file size), float32 or float64
(found from the size the same way):

* XYZ: 3 int32 dims (ni, nj, nk), then the x, y and z arrays (i fastest), then optionally
  one int32 IBLANK per point (exposed as the point field ``iblank``; 1 = normal point,
  0 = blanked, negative = overlaps another block in the original multi-block set).
* Q: 3 int32 dims, 4 reals (Mach, alpha, Re, time), then 5 arrays: density, the three
  momentum components and the total energy. Bytes after the arrays are ignored (the
  classic Blunt Fin Q file has 484 of them).

The fields exposed are ``density``, ``momentum_x``, ``momentum_y``, ``momentum_z``,
``energy`` and ``velocity_magnitude`` = |momentum| / density. The grid becomes hexahedra,
or 5 tetrahedra per hexahedron with ``tets=True`` as the paper does (see structured.py).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..structured import structured_volume
from ..volume import ReaderError, VolumeData

Q_FIELD_NAMES = ("density", "momentum_x", "momentum_y", "momentum_z", "energy")

# Grid files go by several extensions; a solution file is .q or has a name ending in "q".
PLOT3D_GRID_EXTENSIONS = (".xyz", ".x", ".g", ".grd")
PLOT3D_EXTENSIONS = PLOT3D_GRID_EXTENSIONS + (".q", ".bin")

_HEADER_BYTES = 12  # three int32 dims


def _read_bytes(path: Path) -> bytes:
    try:
        return path.read_bytes()
    except OSError as exc:
        raise ReaderError(f"{path}: cannot read PLOT3D file ({exc.strerror or exc})") from exc


def _dims_and_byte_order(raw: bytes, path: Path, min_size) -> tuple[str, tuple[int, int, int], int]:
    """(byte order '<' or '>', dims, point count) for the order whose dims fit the file.

    `min_size(n)` is the smallest file size that n points need; the wrong byte order turns
    small dims like 40 into values of the order of 10**8 that no file can hold.
    """
    if len(raw) < _HEADER_BYTES:
        raise ReaderError(f"{path}: {len(raw)} bytes is too short for a PLOT3D header")
    fitting = []
    for order in (">", "<"):
        dims = tuple(int(d) for d in np.frombuffer(raw, dtype=order + "i4", count=3))
        n = dims[0] * dims[1] * dims[2]
        if min(dims) > 0 and min_size(n) <= len(raw):
            fitting.append((order, dims, n))
    if not fitting:
        dims_be = tuple(int(d) for d in np.frombuffer(raw, dtype=">i4", count=3))
        raise ReaderError(
            f"{path}: not a single-block plain-binary PLOT3D file, or truncated: "
            f"{len(raw)} bytes do not hold a grid of dims {dims_be} (big-endian) in either byte order"
        )
    return fitting[0]


def _xyz_layout(raw: bytes, order: str, n: int) -> tuple[int, bool]:
    """(real size in bytes, has IBLANK) of a grid file of n points."""
    size = len(raw) - _HEADER_BYTES
    exact = {12 * n: (4, False), 16 * n: (4, True), 24 * n: (8, False), 28 * n: (8, True)}
    if size in exact:
        return exact[size]
    # Extra bytes after the data: float32, with IBLANK if the words after the coordinates
    # are plausible blanking flags (small integers) rather than more reals.
    if size >= 16 * n:
        flags = np.frombuffer(raw, dtype=order + "i4", count=n, offset=_HEADER_BYTES + 12 * n)
        return 4, bool(np.all(np.abs(flags) < 1 << 16))
    return 4, False


def read_plot3d_grid(path) -> tuple[np.ndarray, tuple[int, int, int], dict[str, np.ndarray]]:
    """(points (N,3) float64, dims, {"iblank": ...} or {}) of a PLOT3D XYZ file."""
    path = Path(path)
    raw = _read_bytes(path)
    order, dims, n = _dims_and_byte_order(raw, path, lambda n: _HEADER_BYTES + 12 * n)
    real_size, has_iblank = _xyz_layout(raw, order, n)
    coords = np.frombuffer(raw, dtype=f"{order}f{real_size}", count=3 * n, offset=_HEADER_BYTES)
    points = coords.reshape(3, n).T.astype(np.float64)
    fields = {}
    if has_iblank:
        iblank = np.frombuffer(raw, dtype=order + "i4", count=n, offset=_HEADER_BYTES + 3 * n * real_size)
        fields["iblank"] = iblank.astype(np.float64)
    return points, dims, fields


def read_plot3d_solution(path, dims) -> tuple[dict[str, np.ndarray], list[str]]:
    """The Q file's fields (see module docstring) for a grid of `dims`, and warnings."""
    path = Path(path)
    raw = _read_bytes(path)
    order, q_dims, n = _dims_and_byte_order(raw, path, lambda n: _HEADER_BYTES + 16 + 20 * n)
    if q_dims != tuple(dims):
        raise ReaderError(f"{path}: solution dims {q_dims} do not match the grid's {tuple(dims)}")
    # float64 only when the size says so exactly; otherwise float32 with trailing bytes.
    real_size = 8 if len(raw) == _HEADER_BYTES + 32 + 40 * n else 4
    offset = _HEADER_BYTES + 4 * real_size  # skip Mach, alpha, Re, time
    q = np.frombuffer(raw, dtype=f"{order}f{real_size}", count=5 * n, offset=offset).reshape(5, n)
    fields = {name: q[i].astype(np.float64) for i, name in enumerate(Q_FIELD_NAMES)}
    density = fields["density"]
    momentum = np.sqrt(fields["momentum_x"] ** 2 + fields["momentum_y"] ** 2 + fields["momentum_z"] ** 2)
    # Zero density only occurs at blanked or unused points; 0 keeps the field finite there.
    fields["velocity_magnitude"] = np.divide(momentum, density, out=np.zeros(n), where=density != 0)
    warnings = []
    if np.any(density == 0):
        warnings.append(
            f"{path.name}: velocity_magnitude set to 0 at {int(np.sum(density == 0))} points of zero density"
        )
    return fields, warnings


def is_solution_name(path) -> bool:
    """True for a Q file by name: extension .q, or a name like ``bluntfinq.bin``."""
    path = Path(path)
    return path.suffix.lower() == ".q" or (path.stem.lower().endswith("q") and not path.stem.lower().endswith("xyz"))


def solution_candidates(grid_path) -> list[Path]:
    """Where the Q file of a grid file is usually found: ``foo xyz.bin -> foo q.bin``, ``foo.xyz -> foo.q``."""
    grid_path = Path(grid_path)
    stem, suffix = grid_path.stem, grid_path.suffix
    candidates = []
    if stem.lower().endswith("xyz"):
        candidates.append(grid_path.with_name(stem[:-3] + "q" + suffix))
    if suffix.lower() in PLOT3D_GRID_EXTENSIONS:
        candidates.append(grid_path.with_suffix(".q"))
    return candidates


def grid_candidates(solution_path) -> list[Path]:
    """The inverse of `solution_candidates`: ``foo q.bin -> foo xyz.bin``, ``foo.q -> foo.xyz``..."""
    solution_path = Path(solution_path)
    stem, suffix = solution_path.stem, solution_path.suffix
    candidates = []
    if stem.lower().endswith("q"):
        candidates.append(solution_path.with_name(stem[:-1] + "xyz" + suffix))
    if suffix.lower() == ".q":
        candidates += [solution_path.with_suffix(ext) for ext in PLOT3D_GRID_EXTENSIONS]
    return candidates


def read_plot3d(xyz_path, q_path=None, tets: bool = False) -> VolumeData:
    """A PLOT3D grid and, when `q_path` is given, its solution fields as a `VolumeData`."""
    xyz_path = Path(xyz_path)
    points, dims, fields = read_plot3d_grid(xyz_path)
    warnings = []
    source = str(xyz_path)
    if q_path is not None:
        q_fields, warnings = read_plot3d_solution(q_path, dims)
        fields.update(q_fields)
        source = f"{xyz_path} + {Path(q_path).name}"
    return structured_volume(points, dims, fields, source, tets=tets, warnings=warnings)
