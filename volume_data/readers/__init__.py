"""Volume mesh readers: files in, `VolumeData` (the core's Mesh inputs) out.

Pure Python + numpy + meshio, no bpy (see the package's docstring).

`read_volume` picks the reader from the file name:

* PLOT3D (.xyz, .x, .g, .grd, .q, .bin): plot3d.py. Given the grid file, the solution is
  `q_path` or, when that is None, the usual neighbour (``bluntfinxyz.bin`` ->
  ``bluntfinq.bin``, ``wing.xyz`` -> ``wing.q``); given the solution file, the grid is
  found the same way in reverse.
* Silva's tetrahedral .off: off.py.
* CGNS (.cgns, HDF5 flavour): cgns.py (the first base and solution; `read_cgns` picks others).
* Exodus II (.e, .exo, .ex2): exodus.py (time step 0; `read_exodus` picks others).
* VTK's own formats (.vtk, .vtu, .vts, .vtr, .vti, .pvtu, .pvts, .pvtr, .pvti): vtk_files.py,
  read by the core.
* everything else: meshio (meshio_reader.py).
"""

from __future__ import annotations

from pathlib import Path

from .cgns import cgns_bases_and_solutions, read_cgns
from .exodus import exodus_time_steps, read_exodus
from .meshio_reader import read_meshio
from .off import read_off
from .plot3d import PLOT3D_EXTENSIONS, grid_candidates, is_solution_name, read_plot3d, solution_candidates
from .vtk_files import VTK_EXTENSIONS, read_vtk_file
from ..volume import ReaderError, VolumeData

__all__ = [
    "cgns_bases_and_solutions",
    "exodus_time_steps",
    "read_cgns",
    "read_exodus",
    "read_meshio",
    "read_off",
    "read_plot3d",
    "read_volume",
    "read_vtk_file",
]

EXODUS_EXTENSIONS = (".e", ".exo", ".ex2")


def _first_existing(candidates: list[Path]) -> Path | None:
    return next((c for c in candidates if c.is_file()), None)


def _read_plot3d_pair(path: Path, tets: bool, q_path) -> VolumeData:
    """Resolve which file is the grid and which the solution, then read them."""
    if q_path is None and is_solution_name(path):
        grid = _first_existing(grid_candidates(path))
        if grid is None:
            looked = ", ".join(c.name for c in grid_candidates(path))
            raise ReaderError(f"{path}: looks like a PLOT3D solution (Q) file, but no grid file found (looked for {looked})")
        return read_plot3d(grid, path, tets=tets)
    if q_path is not None:
        return read_plot3d(path, q_path, tets=tets)
    found = _first_existing(solution_candidates(path))
    volume = read_plot3d(path, found, tets=tets)
    if found is None:
        looked = ", ".join(c.name for c in solution_candidates(path)) or "none by name"
        volume.warnings.append(f"{path.name}: no PLOT3D solution file found (looked for {looked}); geometry only")
    return volume


def read_volume(path, tets: bool = False, q_path=None) -> VolumeData:
    """Read any supported volume file into a `VolumeData`.

    `tets=True` splits structured (PLOT3D, VTK) grids into 5 tetrahedra per hexahedron, as the
    paper does for its Table 1 datasets. Unstructured files keep their own cells (the core
    renders hexahedra, wedges and pyramids natively), and the request is noted in
    `warnings`. `q_path` names a PLOT3D solution file explicitly. Every failure (missing,
    truncated or corrupt file, no volume cells, bad cells or fields) raises `ReaderError`
    naming the file. Fields with NaN or infinite values are read (they render transparent)
    and counted in `warnings`.
    """
    path = Path(path)
    if not path.is_file():
        raise ReaderError(f"{path}: no such file")
    suffix = path.suffix.lower()
    if suffix in PLOT3D_EXTENSIONS or q_path is not None:
        volume = _read_plot3d_pair(path, tets, q_path)
    elif suffix == ".cgns":
        volume = read_cgns(path, tets=tets)
    else:
        if suffix == ".off":
            volume = read_off(path)
        elif suffix in EXODUS_EXTENSIONS:
            volume = read_exodus(path)
        elif suffix in VTK_EXTENSIONS:
            volume = read_vtk_file(path, tets=tets)
        else:
            volume = read_meshio(path)
        if tets and (volume.cell_types is not None or volume.cells.shape[1] != 4):
            volume.warnings.append(f"{path.name}: tets=True applies to structured grids only; cells kept as they are")
    for kind, name, count in volume.nonfinite_values():
        total = volume.n_points if kind == "point" else volume.n_cells
        volume.warnings.append(
            f"{path.name}: {kind} field {name!r} has {count:,} NaN or infinite values of {total:,}; "
            f"they render transparent"
        )
    return volume
