"""Exodus II and Genesis files (.e, .exo, .ex2, .gen, .g): element blocks, nodal and element variables, time steps.

An Exodus II file is a netCDF file with fixed variable names (the Exodus II API manual,
"the netCDF mapping"): coordinates ``coordx``/``coordy``/``coordz`` (or one ``coord``
array in old files), element block i's 1-based connectivity ``connect<i>`` with its
``elem_type`` attribute, block ids ``eb_prop1`` and names ``eb_names``, times
``time_whole``, variable names ``name_nod_var``/``name_elem_var`` (char arrays), nodal
values ``vals_nod_var<j>`` (or one ``vals_nod_var`` array in old files) and element
values ``vals_elem_var<j>eb<i>``, whose truth table ``elem_var_tab`` says on which
blocks each variable exists. netCDF-4 files are HDF5 and are read with h5py; the classic
formats (CDF-1, CDF-2, CDF-5) with netcdf_classic.py.

Volume blocks are kept: TETRA, HEX, WEDGE and PYRAMID, in any of their node counts (the
higher-order ones reduced to their corners, which Exodus lists first). Shell, face, bar
and other blocks are skipped with a note, their element variables with them. An element
variable absent from a block (truth table 0) is NaN there, with a warning. Exodus's
wedge, like CGNS's, has its first triangle facing the second: its corners are turned to
VTK's order (cgns.TO_VTK_ORDER).
"""

from __future__ import annotations

import contextlib
from pathlib import Path

import numpy as np

from ..volume import (
    VTK_CELL_SIZES,
    VTK_HEXAHEDRON,
    VTK_PYRAMID,
    VTK_TETRA,
    VTK_WEDGE,
    ReaderError,
    VolumeData,
    cell_layout,
)
from .cgns import CORRUPT_FILE_ERRORS, HDF5_SIGNATURE, TO_VTK_ORDER, as_text
from .hdf5 import import_h5py
from .netcdf_classic import MAGIC, VERSIONS, NetCDFClassic

# elem_type prefixes (upper case) of the volume elements: TETRA4, TET10, HEX8, HEX27, WEDGE15...
_VOLUME_TYPES = (("TET", VTK_TETRA), ("HEX", VTK_HEXAHEDRON), ("WEDGE", VTK_WEDGE), ("PYRAMID", VTK_PYRAMID))


class _HDF5Variables:
    """The variables of a netCDF-4 file, read with h5py (each one an HDF5 dataset)."""

    def __init__(self, path: Path):
        self._file = import_h5py(path, "reading a netCDF-4 Exodus file").File(path, "r")

    def __contains__(self, name: str) -> bool:
        return name in self._file

    def read(self, name: str) -> np.ndarray:
        return self._file[name][()]

    def attribute(self, name: str, key: str):
        return self._file[name].attrs.get(key)

    def close(self) -> None:
        self._file.close()


class _ClassicVariables:
    """The variables of a classic netCDF file (netcdf_classic.py)."""

    def __init__(self, path: Path):
        self._file = NetCDFClassic(path)

    def __contains__(self, name: str) -> bool:
        return name in self._file.variables

    def read(self, name: str) -> np.ndarray:
        return self._file.read(name)

    def attribute(self, name: str, key: str):
        return self._file.variables[name].attributes.get(key)

    def close(self) -> None:
        self._file.close()


def is_netcdf(head: bytes) -> bool:
    """Whether a file starting with `head` (its first 8 bytes) is netCDF: classic ("CDF"
    and the version byte) or netCDF-4 (HDF5), as every Exodus and Genesis file is."""
    return (head[:3] == MAGIC and head[3:4] in [bytes([v]) for v in VERSIONS]) or head.startswith(HDF5_SIGNATURE)


@contextlib.contextmanager
def _opened(path: Path):
    """The file's variables, whichever netCDF flavour it is; every read error a ReaderError."""
    if not path.is_file():
        raise ReaderError(f"{path}: no such file")
    with open(path, "rb") as f:
        head = f.read(8)
    if head.startswith(MAGIC):
        kind = _ClassicVariables
    elif head.startswith(HDF5_SIGNATURE):
        kind = _HDF5Variables
    else:
        raise ReaderError(
            f"{path}: not an Exodus II file (neither netCDF classic nor netCDF-4/HDF5; starts with {head!r})"
        )
    try:
        variables = kind(path)
        try:
            yield variables
        finally:
            variables.close()
    except ReaderError:
        raise
    except CORRUPT_FILE_ERRORS as exc:
        raise ReaderError(
            f"{path}: cannot read it as Exodus II (truncated or corrupt file?): {type(exc).__name__}: {exc}"
        ) from exc


def _names(variables, name: str) -> list[str]:
    """The strings of a char array variable (one per row), or [] when it is absent."""
    if name not in variables:
        return []
    rows = np.atleast_2d(variables.read(name))
    return [as_text(row) for row in rows]


def _time_steps(variables) -> np.ndarray:
    return (
        np.asarray(variables.read("time_whole"), dtype=np.float64).ravel() if "time_whole" in variables else np.zeros(0)
    )


def exodus_time_steps(path) -> list[float]:
    """The times of the file's time steps (``time_whole``), in order; [] when it has none."""
    path = Path(path)
    with _opened(path) as variables:
        return _time_steps(variables).tolist()


def _points(variables, path: Path) -> np.ndarray:
    if "coord" in variables:  # old files: one (num_dim, num_nodes) array
        coord = np.asarray(variables.read("coord"), dtype=np.float64)
        if coord.shape[0] != 3:
            raise ReaderError(f"{path}: a {coord.shape[0]}-D mesh; only 3-D meshes hold volume cells")
        return coord.T.copy()
    missing = [axis for axis in ("coordx", "coordy", "coordz") if axis not in variables]
    if missing == ["coordz"]:
        raise ReaderError(f"{path}: a 2-D mesh (no coordz); only 3-D meshes hold volume cells")
    if missing:
        raise ReaderError(f"{path}: no node coordinates ({', '.join(missing)} missing)")
    axes = [np.asarray(variables.read(axis), dtype=np.float64).ravel() for axis in ("coordx", "coordy", "coordz")]
    if len({len(a) for a in axes}) != 1:
        raise ReaderError(f"{path}: coordx, coordy, coordz have {', '.join(str(len(a)) for a in axes)} values")
    return np.stack(axes, axis=1)


def _block_count(variables) -> int:
    if "eb_prop1" in variables:
        return len(np.ravel(variables.read("eb_prop1")))
    count = 0
    while f"connect{count + 1}" in variables:
        count += 1
    return count


def _volume_type(elem_type: str) -> int | None:
    upper = elem_type.upper()
    return next((vtk for prefix, vtk in _VOLUME_TYPES if upper.startswith(prefix)), None)


def _node_values(variables, j: int, step: int, n_nodes: int, name: str, path: Path) -> np.ndarray:
    if f"vals_nod_var{j + 1}" in variables:
        values = variables.read(f"vals_nod_var{j + 1}")
    elif "vals_nod_var" in variables:  # old files: (time_step, num_nod_var, num_nodes)
        values = variables.read("vals_nod_var")[:, j]
    else:
        raise ReaderError(f"{path}: nodal variable {name!r} has no values (vals_nod_var{j + 1} missing)")
    values = np.asarray(values, dtype=np.float64)
    if values.ndim != 2 or values.shape[1] != n_nodes or step >= values.shape[0]:
        raise ReaderError(
            f"{path}: nodal variable {name!r} has shape {values.shape}, expected "
            f"(time steps > {step}, {n_nodes} nodes) (truncated file?)"
        )
    return values[step]


def read_exodus(path, step: int = 0) -> VolumeData:
    """The volume blocks of an Exodus II file with its nodal and element variables at time
    step `step` (0-based, as `exodus_time_steps` lists them), as a `VolumeData`."""
    path = Path(path)
    with _opened(path) as variables:
        return _read(variables, path, step)


def _check_step(times: np.ndarray, step: int, path: Path) -> None:
    if len(times) and not 0 <= step < len(times):
        raise ReaderError(f"{path}: no time step {step}; the file has {len(times)} (0 to {len(times) - 1})")
    if not len(times) and step != 0:
        raise ReaderError(f"{path}: no time step {step}; the file has no time steps")


def _block_labels(variables, n_blocks: int) -> list[str]:
    """How messages name each element block: by its id (eb_prop1) and name (eb_names)."""
    names = _names(variables, "eb_names")
    ids = np.ravel(variables.read("eb_prop1")).tolist() if "eb_prop1" in variables else list(range(1, n_blocks + 1))
    return [
        f"element block {ids[i]}" + (f" ({names[i]!r})" if i < len(names) and names[i] else "") for i in range(n_blocks)
    ]


def _volume_blocks(variables, labels: list[str], n_points: int, path: Path, warnings: list[str]):
    """([(VTK type, (M, k) 0-based VTK-ordered connectivity)], [the blocks' numbers]) of the
    volume blocks; the others are noted in `warnings`."""
    blocks, kept, skipped = [], [], []
    for i, label in enumerate(labels):
        connect = f"connect{i + 1}"
        if connect not in variables:
            continue  # an empty block has no connectivity variable
        elem_type = as_text(variables.attribute(connect, "elem_type") or b"")
        vtk_type = _volume_type(elem_type)
        if vtk_type is None:
            skipped.append(f"{label}: {elem_type or 'no elem_type'}")
            continue
        conn = np.asarray(variables.read(connect))
        corners = VTK_CELL_SIZES[vtk_type]
        if conn.ndim != 2 or not np.issubdtype(conn.dtype, np.integer) or conn.shape[1] < corners:
            raise ReaderError(
                f"{path}: {label} ({elem_type}) has connectivity of shape {conn.shape} "
                f"and type {conn.dtype}; {corners} or more integer node numbers per element needed"
            )
        if conn.shape[1] > corners:
            warnings.append(
                f"{path.name}: {label}: {len(conn)} {elem_type} elements reduced to their {corners} corners"
            )
        conn = conn[:, :corners].astype(np.int64) - 1
        bad = (conn < 0) | (conn >= n_points)
        if bad.any():
            row, column = np.unravel_index(int(np.argmax(bad)), bad.shape)
            raise ReaderError(
                f"{path}: {label} element {row + 1} refers to node {int(conn[row, column]) + 1}; "
                f"the file has nodes 1 to {n_points}"
            )
        blocks.append((vtk_type, conn[:, TO_VTK_ORDER[vtk_type]]))
        kept.append(i)
    if skipped:
        warnings.append(f"{path.name}: blocks without volume cells skipped: {'; '.join(skipped)}")
    if not blocks:
        raise ReaderError(
            f"{path}: no volume element blocks (TETRA, HEX, WEDGE, PYRAMID)"
            + (f"; found {'; '.join(skipped)}" if skipped else "")
        )
    return blocks, kept


def _element_fields(variables, blocks, kept, labels, step: int, path: Path, warnings: list[str]):
    """{name: values over the kept blocks' elements} of the element variables at `step`; NaN
    on a block the truth table leaves the variable off."""
    names = _names(variables, "name_elem_var")
    truth = (
        np.asarray(variables.read("elem_var_tab")).reshape(len(labels), -1)
        if "elem_var_tab" in variables
        else np.ones((len(labels), len(names)), dtype=int)
    )
    fields = {}
    for j, name in enumerate(names):
        parts = []
        for (_vtk_type, conn), i in zip(blocks, kept):
            values_name = f"vals_elem_var{j + 1}eb{i + 1}"
            if not truth[i, j]:
                warnings.append(f"{path.name}: element variable {name!r} is not defined on {labels[i]}; NaN there")
                parts.append(np.full(len(conn), np.nan))
                continue
            if values_name not in variables:
                raise ReaderError(
                    f"{path}: element variable {name!r} has no values on {labels[i]} ({values_name} missing)"
                )
            values = np.asarray(variables.read(values_name), dtype=np.float64)
            if values.ndim != 2 or values.shape[1] != len(conn) or step >= values.shape[0]:
                raise ReaderError(
                    f"{path}: element variable {name!r} on {labels[i]} has shape {values.shape}, "
                    f"expected (time steps > {step}, {len(conn)} elements) (truncated file?)"
                )
            parts.append(values[step])
        fields[name] = np.concatenate(parts)
    return fields


def _read(variables, path: Path, step: int) -> VolumeData:
    warnings: list[str] = []
    times = _time_steps(variables)
    _check_step(times, step, path)
    points = _points(variables, path)
    labels = _block_labels(variables, _block_count(variables))
    blocks, kept = _volume_blocks(variables, labels, len(points), path, warnings)
    point_fields, cell_fields = {}, {}
    if len(times):  # variables have values at time steps only
        point_fields = {
            name: _node_values(variables, j, step, len(points), name, path)
            for j, name in enumerate(_names(variables, "name_nod_var"))
        }
        cell_fields = _element_fields(variables, blocks, kept, labels, step, path, warnings)
    cells, cell_types, offsets = cell_layout(blocks)
    return VolumeData(
        points=points,
        cells=cells,
        cell_types=cell_types,
        offsets=offsets,
        point_fields=point_fields,
        cell_fields=cell_fields,
        source=str(path),
        warnings=warnings,
    )
