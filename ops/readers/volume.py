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


class ReaderError(ValueError):
    """A volume file could not be turned into a `VolumeData`; the message names the file."""


@dataclasses.dataclass
class VolumeData:
    """A volume mesh with its scalar fields, ready for `cellcast_core.Mesh`.

    ``point_fields`` arrays have one value per point, ``cell_fields`` one per cell; all are
    1-D float64 (readers turn vector fields into ``<name>_magnitude``). ``source`` is the
    file (or generator) the mesh came from and is used in error messages. ``warnings``
    collects what a reader had to approximate (higher-order cells reduced to their corners,
    renumbered indices...) so that the UI can show it.
    """

    points: np.ndarray
    cells: np.ndarray
    cell_types: Optional[np.ndarray]
    offsets: Optional[np.ndarray]
    point_fields: dict[str, np.ndarray]
    cell_fields: dict[str, np.ndarray]
    source: str
    warnings: list[str] = dataclasses.field(default_factory=list)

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
        for kind, fields, count in (
            ("point", self.point_fields, len(self.points)),
            ("cell", self.cell_fields, self.n_cells),
        ):
            for name, values in fields.items():
                if values.shape != (count,):
                    raise ReaderError(
                        f"{self.source}: {kind} field {name!r} has shape {values.shape}, expected ({count},)"
                    )

    @property
    def n_points(self) -> int:
        return len(self.points)

    @property
    def n_cells(self) -> int:
        return len(self.cell_types) if self.cell_types is not None else len(self.cells)

    @property
    def field_names(self) -> list[str]:
        """Point fields first, then cell fields, each in the order the file stored them."""
        return list(self.point_fields) + [n for n in self.cell_fields if n not in self.point_fields]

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
