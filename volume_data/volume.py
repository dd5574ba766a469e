"""The in-memory volume mesh every reader returns.

`VolumeData` holds exactly the arrays `cellcast_core.Mesh(points, cells, cell_types,
offsets, point_scalars, cell_scalars)` takes (docs/CORE_API.md), plus every scalar field
the file carried, so that the add-on can offer the fields by name and hand one of them to
the core without knowing which reader produced the mesh.

Cell layouts (vertex order is VTK's in all three):

* ``cells`` (M, 4): tetrahedra; ``cell_types`` and ``offsets`` are None.
* ``cells`` (M, 8): hexahedra; ``cell_types`` and ``offsets`` are None.
* ``cells`` flat (sum of cell sizes,): mixed cells; ``cell_types`` (M,) uint8 VTK ids and
  ``offsets`` (M+1,) int64 with cell i = ``cells[offsets[i]:offsets[i+1]]``.

This module must not import bpy: the readers run in tests and benchmarks outside Blender.
"""

from __future__ import annotations

import dataclasses
from typing import Optional

import numpy as np

VTK_TETRA = 10
VTK_HEXAHEDRON = 12
VTK_WEDGE = 13
VTK_PYRAMID = 14

#: Number of vertices of each volume cell type the core accepts.
VTK_CELL_SIZES = {VTK_TETRA: 4, VTK_HEXAHEDRON: 8, VTK_WEDGE: 6, VTK_PYRAMID: 5}
VTK_CELL_NAMES = {VTK_TETRA: "tetrahedra", VTK_HEXAHEDRON: "hexahedra", VTK_WEDGE: "wedges", VTK_PYRAMID: "pyramids"}


def finite_range(values) -> tuple[float, float]:
    """(min, max) of the finite values, what an automatic colour-map range spans; (0, 1)
    when none is finite."""
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return (0.0, 1.0)
    return (float(finite.min()), float(finite.max()))


def positive_range(values) -> Optional[tuple[float, float]]:
    """(min, max) of the finite positive values, what an automatic range spans on a
    logarithmic scale; None when none is positive."""
    positive = values[np.isfinite(values) & (values > 0)]
    if positive.size == 0:
        return None
    return (float(positive.min()), float(positive.max()))


class ReaderError(ValueError):
    """A volume file could not be turned into a `VolumeData`; the message names the file."""


class NoVolumeCells(ReaderError):
    """The file holds no volume cells (only surfaces, lines or points, or no cells): a
    collection skips such a piece, where a file on its own is refused."""


VECTOR_COMPONENTS = ("x", "y", "z")


def vector_fields(name, values) -> dict:
    """The scalar fields of a vector field `name` of (n, 2) or (n, 3) `values`, as ParaView
    offers a vector's: its magnitude ``<name>_magnitude`` and each component, ``<name>_x``,
    ``<name>_y`` (and ``<name>_z``); 1-D float64 each."""
    values = np.asarray(values, dtype=np.float64)
    fields = {f"{name}_magnitude": np.linalg.norm(values, axis=1)}
    for k, component in enumerate(VECTOR_COMPONENTS[: values.shape[1]]):
        fields[f"{name}_{component}"] = np.ascontiguousarray(values[:, k])
    return fields


def field_values(values) -> np.ndarray:
    """1-D `values` of a field as `VolumeData` keeps them: float32 where that loses nothing
    (a field stored as float32, as cellcast_core.read_vtk returns a Float32 array, also one
    a reader widened), which `cellcast_core.Mesh` adopts in place (docs/CORE_API.md);
    else float64, the values the file holds (the core rounds those to the float32 it stores)."""
    values = np.asarray(values)
    if values.dtype != np.float32:
        values = values.astype(np.float64, copy=False)
        with np.errstate(over="ignore", invalid="ignore"):
            narrow = values.astype(np.float32)
        if np.array_equal(narrow, values, equal_nan=True):
            values = narrow
    return np.ascontiguousarray(values)


def adoptable_cells(cells, n_points) -> np.ndarray:
    """(M, 4) or (M, 8) `cells` checked to index `n_points` points, as uint32, what the core
    adopts in place, where every index fits (int64 otherwise; the core converts those)."""
    return cells.astype(np.uint32, copy=False) if n_points <= 2**32 else cells


@dataclasses.dataclass
class VolumeData:
    """A volume mesh with its scalar fields, ready for `cellcast_core.Mesh`.

    ``point_fields`` arrays have one value per point, ``cell_fields`` one per cell; all are
    1-D, float32 where that loses nothing (the core adopts those in place: no float64 copy
    lives while it builds the mesh), else float64 (`field_values`; readers turn a vector field
    into its magnitude and components, `vector_fields`). Tetrahedra and hexahedra in (M, 4)
    or (M, 8) are kept as uint32 where the indices fit (`adoptable_cells`), which the core
    adopts in place too. ``source`` is the
    file (or generator) the mesh came from and is used in error messages. ``warnings``
    collects what a reader had to approximate (higher-order cells reduced to their corners,
    renumbered indices...) so that the UI can show it.

    Construction refuses, with a `ReaderError` naming ``source``, what no reader may pass
    on: inconsistent shapes, no cells, vertex indices out of range, non-finite
    coordinates, fields of the wrong length. NaN and infinite field values are allowed
    (the core renders them transparent); `nonfinite_values` counts them.
    """

    points: np.ndarray
    cells: np.ndarray
    cell_types: Optional[np.ndarray]
    offsets: Optional[np.ndarray]
    point_fields: dict[str, np.ndarray]
    cell_fields: dict[str, np.ndarray]
    source: str
    warnings: list[str] = dataclasses.field(default_factory=list)
    # Of a read culled to views (read_vtk_file's `views`): {"cells": the volume cells the
    # whole file gives, "bounds": its points' bounding box}, the scale of the mesh built of
    # it (`cellcast_core.Mesh(whole=...)`); None when read whole.
    whole: Optional[dict] = None

    def __post_init__(self) -> None:
        # Catch a reader's shape mistakes here, where the file name is still known,
        # rather than as an anonymous error deep inside the core.
        if self.points.ndim != 2 or self.points.shape[1] != 3:
            raise ReaderError(f"{self.source}: points must be (N, 3), got {self.points.shape}")
        flat = self.cell_types is not None
        if flat != (self.offsets is not None):
            raise ReaderError(f"{self.source}: cell_types and offsets go together")
        if flat:
            if self.cells.ndim != 1 or len(self.offsets) != len(self.cell_types) + 1:
                raise ReaderError(f"{self.source}: flat cells need offsets of length M+1")
        elif self.cells.ndim != 2 or self.cells.shape[1] not in (4, 8):
            raise ReaderError(f"{self.source}: cells must be (M, 4) or (M, 8), got {self.cells.shape}")
        if self.n_cells == 0:
            raise NoVolumeCells(f"{self.source}: no volume cells (the file's cell lists are empty)")
        if flat:
            self._check_flat_layout()
        self._check_vertex_indices()
        if not flat:
            self.cells = adoptable_cells(self.cells, self.n_points)
        self._check_points_finite()
        for kind, fields, count in (
            ("point", self.point_fields, len(self.points)),
            ("cell", self.cell_fields, self.n_cells),
        ):
            for name, values in fields.items():
                if values.shape != (count,):
                    raise ReaderError(
                        f"{self.source}: {kind} field {name!r} has shape {values.shape}, expected ({count},)"
                        f" (one value per {kind}; truncated or inconsistent file?)"
                    )
        self.point_fields = {name: field_values(values) for name, values in self.point_fields.items()}
        self.cell_fields = {name: field_values(values) for name, values in self.cell_fields.items()}

    # The checks below repeat ones the core makes, so that a bad file is refused with its
    # name while it is still known (the core's ValueError names only the cell), and before
    # anything else indexes with the cells (the boundary surface numpy-indexes points by
    # them, and a negative index would silently wrap around).

    def _check_flat_layout(self) -> None:
        known = np.isin(self.cell_types, list(VTK_CELL_SIZES))
        if not known.all():
            cell = int(np.argmin(known))
            raise ReaderError(
                f"{self.source}: cell {cell} has VTK type {int(self.cell_types[cell])}, not a volume cell"
            )
        size_of_type = np.zeros(256, dtype=np.int64)
        size_of_type[list(VTK_CELL_SIZES)] = list(VTK_CELL_SIZES.values())
        wrong = np.diff(self.offsets) != size_of_type[self.cell_types]
        if self.offsets[0] != 0 or self.offsets[-1] != len(self.cells) or wrong.any():
            cell = int(np.argmax(wrong)) if wrong.any() else 0
            raise ReaderError(f"{self.source}: cell offsets do not match the cell types (first at cell {cell})")

    def _check_vertex_indices(self) -> None:
        if not np.issubdtype(self.cells.dtype, np.integer):
            raise ReaderError(f"{self.source}: cell vertex indices must be integers, got {self.cells.dtype}")
        n = len(self.points)
        if len(self.cells) and 0 <= self.cells.min() and self.cells.max() < n:
            return  # the usual file: the masks below (a byte a vertex each) are made only to name a bad index
        bad = (self.cells < 0) | (self.cells >= n)
        if bad.any():
            position = np.unravel_index(int(np.argmax(bad)), bad.shape)
            value = int(self.cells[position])
            cell = position[0] if self.cells.ndim == 2 else int(np.searchsorted(self.offsets, position[0], "right")) - 1
            raise ReaderError(
                f"{self.source}: cell {cell} refers to vertex {value}, but the file has {n} points "
                f"(indices 0 to {n - 1})"
            )

    def _check_points_finite(self) -> None:
        finite = np.isfinite(self.points).all(axis=1)
        if not finite.all():
            point = int(np.argmin(finite))
            x, y, z = self.points[point]
            raise ReaderError(
                f"{self.source}: point {point} has a coordinate that is not finite ({x}, {y}, {z}); "
                f"{int(np.sum(~finite))} such points"
            )

    @property
    def n_points(self) -> int:
        return len(self.points)

    @property
    def n_cells(self) -> int:
        return len(self.cell_types) if self.cell_types is not None else len(self.cells)

    def cell_counts(self) -> dict[str, int]:
        """{kind name (VTK_CELL_NAMES): count} of the kinds of cell the volume has, in VTK's order."""
        if self.cell_types is None:
            return {VTK_CELL_NAMES[VTK_TETRA if self.cells.shape[1] == 4 else VTK_HEXAHEDRON]: self.n_cells}
        counts = np.bincount(self.cell_types, minlength=max(VTK_CELL_NAMES) + 1)
        return {name: int(counts[t]) for t, name in VTK_CELL_NAMES.items() if counts[t]}

    @property
    def field_names(self) -> list[str]:
        """Point fields first, then cell fields, each in the order the file stored them."""
        return list(self.point_fields) + [n for n in self.cell_fields if n not in self.point_fields]

    def nonfinite_values(self) -> list[tuple[str, str, int]]:
        """(``"point"`` or ``"cell"``, field name, count) of each field with NaN or infinite values.

        Counted as the core stores scalars, in float32, so a finite value beyond float32's
        range counts too: the core renders all of them transparent.
        """
        found = []
        for kind, fields in (("point", self.point_fields), ("cell", self.cell_fields)):
            for name, values in fields.items():
                with np.errstate(over="ignore"):
                    count = int(np.count_nonzero(~np.isfinite(values.astype(np.float32))))
                if count:
                    found.append((kind, name, count))
        return found

    def field(self, name: str) -> tuple[np.ndarray, str]:
        """The field called `name` and where it lives, ``"point"`` or ``"cell"``.

        A point field wins over a cell field of the same name, as it renders smoother.
        """
        if name in self.point_fields:
            return self.point_fields[name], "point"
        if name in self.cell_fields:
            return self.cell_fields[name], "cell"
        available = ", ".join(self.field_names) or "none"
        raise ReaderError(f"{self.source}: no field {name!r}; available fields: {available}")

    def core_mesh_args(self, field_name: Optional[str] = None) -> dict:
        """Keyword arguments of `cellcast_core.Mesh` for this mesh, scalars from `field_name`."""
        args = dict(
            points=self.points,
            cells=self.cells,
            cell_types=self.cell_types,
            offsets=self.offsets,
            point_scalars=None,
            cell_scalars=None,
        )
        if field_name is not None:
            values, where = self.field(field_name)
            args[f"{where}_scalars"] = values
        return args


def cell_layout(blocks) -> tuple[np.ndarray, Optional[np.ndarray], Optional[np.ndarray]]:
    """(cells, cell_types, offsets) of `VolumeData` from blocks of cells of one kind each.

    `blocks` is a sequence of (VTK type, (M, k) int connectivity); the cells keep the
    blocks' order. All tetrahedra or all hexahedra give the (M, 4) or (M, 8) array (the
    core's fastest layout; uint32 where the indices fit, which it adopts), anything else the flat layout with types and offsets.
    """
    kinds = {vtk_type for vtk_type, conn in blocks if len(conn)}
    if len(kinds) == 1 and kinds <= {VTK_TETRA, VTK_HEXAHEDRON}:
        conns = [np.asarray(conn) for _, conn in blocks if len(conn)]
        # uint32, what the core adopts, made at once (no int64 copy beside it) where every
        # index fits; else int64, so that VolumeData names a negative index as the file has it.
        fits = all(0 <= conn.min() and conn.max() < 2**32 for conn in conns)
        return np.concatenate(conns, dtype=np.uint32 if fits else np.int64, casting="unsafe"), None, None
    cells = np.concatenate([np.asarray(conn, dtype=np.int64).ravel() for _, conn in blocks])
    cell_types = np.concatenate([np.full(len(conn), vtk_type, dtype=np.uint8) for vtk_type, conn in blocks])
    sizes = np.concatenate([np.full(len(conn), VTK_CELL_SIZES[vtk_type], dtype=np.int64) for vtk_type, conn in blocks])
    return cells, cell_types, np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
