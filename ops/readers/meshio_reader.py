"""Every volume format meshio reads (.vtu, .vtk, .msh, .inp, .med, .xdmf, ...).

Only the volume cells the core renders are kept: tetra, hexahedron, wedge and pyramid
blocks (meshio uses VTK's vertex order for all of them). Surface, line and vertex cells
(boundary triangles, edges, physical points of a Gmsh file) are dropped. Higher-order
cells (tetra10, hexahedron20/27, wedge15/18, pyramid13/14) keep only their corner
vertices, which meshio lists first, and the reduction is reported in `warnings`.

Fields are kept when they are numeric and per point (point_data) or per cell (cell_data,
which meshio stores as one array per cell block; the arrays of the kept blocks are
concatenated in block order, the order of the cells). Scalars keep their name; vector
fields become ``<name>_magnitude``; tensors are skipped with a warning.
"""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

import meshio
import numpy as np

from .volume import VTK_CELL_SIZES, VTK_HEXAHEDRON, VTK_PYRAMID, VTK_TETRA, VTK_WEDGE, ReaderError, VolumeData

_VTK_TYPE_OF_MESHIO = {"tetra": VTK_TETRA, "hexahedron": VTK_HEXAHEDRON, "wedge": VTK_WEDGE, "pyramid": VTK_PYRAMID}
_VOLUME_CELL_NAME = re.compile(r"(tetra|hexahedron|wedge|pyramid)(\d*)$")


def _volume_cell_type(meshio_type: str) -> int | None:
    """VTK id of a meshio volume cell type, linear or higher order; None for other cells."""
    match = _VOLUME_CELL_NAME.match(meshio_type)
    return _VTK_TYPE_OF_MESHIO[match.group(1)] if match else None


def _scalar_fields(data: dict, kind: str, source: str, warnings: list[str]) -> dict[str, np.ndarray]:
    """1-D float64 fields from meshio arrays: scalars as they are, vectors as magnitudes."""
    fields = {}
    for name, values in data.items():
        values = np.asarray(values)
        if not np.issubdtype(values.dtype, np.number):
            warnings.append(f"{source}: {kind} field {name!r} is not numeric; skipped")
        elif values.ndim == 1 or (values.ndim == 2 and values.shape[1] == 1):
            fields[name] = values.reshape(-1).astype(np.float64)
        elif values.ndim == 2:
            fields[f"{name}_magnitude"] = np.linalg.norm(values.astype(np.float64), axis=1)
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
    chatter = io.StringIO()
    try:
        with contextlib.redirect_stdout(chatter), contextlib.redirect_stderr(chatter):
            mesh = meshio.read(path)
    except (Exception, SystemExit) as exc:
        detail = " ".join(chatter.getvalue().split()) or f"{type(exc).__name__}: {exc}"
        raise ReaderError(f"{path}: meshio cannot read it: {detail}") from exc

    source = str(path)
    warnings: list[str] = []
    kept_blocks, vtk_types, connectivity = [], [], []
    for index, block in enumerate(mesh.cells):
        vtk_type = _volume_cell_type(block.type)
        if vtk_type is None:
            continue
        corners = VTK_CELL_SIZES[vtk_type]
        if block.data.shape[1] != corners:
            warnings.append(f"{path.name}: {len(block.data)} {block.type} cells reduced to their {corners} corner vertices")
        kept_blocks.append(index)
        vtk_types.append(np.full(len(block.data), vtk_type, dtype=np.uint8))
        connectivity.append(np.asarray(block.data[:, :corners], dtype=np.int64))
    if not kept_blocks:
        found = ", ".join(sorted({block.type for block in mesh.cells})) or "no cells"
        raise ReaderError(f"{path}: no volume cells (tetra, hexahedron, wedge, pyramid); found {found}")
    dropped = sorted({block.type for i, block in enumerate(mesh.cells) if i not in kept_blocks})
    if dropped:
        warnings.append(f"{path.name}: non-volume cells dropped: {', '.join(dropped)}")

    cell_types = np.concatenate(vtk_types)
    if len(set(cell_types.tolist())) == 1 and cell_types[0] in (VTK_TETRA, VTK_HEXAHEDRON):
        cells, cell_types, offsets = np.concatenate(connectivity), None, None
    else:
        cells = np.concatenate([c.ravel() for c in connectivity])
        sizes = np.concatenate([np.full(len(c), c.shape[1], dtype=np.int64) for c in connectivity])
        offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)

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
