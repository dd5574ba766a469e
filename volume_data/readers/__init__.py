"""Volume mesh readers: files in, `VolumeData` (the core's Mesh inputs) out.

Pure Python + numpy, with meshio, h5py and the core (VTK's formats) for the files they read; no bpy (see the package's docstring).

`read_volume` picks the reader from the file name:

* PLOT3D (.xyz, .x, .g, .grd, .q, .bin): plot3d.py, unless the file is netCDF (a Genesis
  `.g`: formats.reader_of). Given the grid file, the solution is
  `q_path` or, when that is None, the usual neighbour (``bluntfinxyz.bin`` ->
  ``bluntfinq.bin``, ``wing.xyz`` -> ``wing.q``); given the solution file, the grid is
  found the same way in reverse.
* Silva's tetrahedral .off: off.py.
* VTK's own formats (.vtk, .vtu, .vts, .vtr, .vti and the parallel .pvtu, .pvts, .pvtr,
  .pvti): vtk_files.py, read by the core.
* ParaView's collections, .pvd (time steps) and .vtm (blocks): paraview_collections.py.
* CGNS (.cgns, HDF5 flavour): cgns.py (`base` and `solution` pick one; None: the first).
* Exodus II and Genesis (.e, .exo, .ex2, .gen, and a netCDF .g): exodus.py (one time step
  per frame).
* everything else: meshio (meshio_reader.py).

formats.py lists the formats offered (the import dialog's filter); `time_steps`,
`files_read` and `plot3d_files` answer, for any file, what a frame sequence and a render-farm
pack need. A collection's or parallel file's pieces are read where `piece_folders` says they
are now (piece_folders.py), else where it names them.
"""

from __future__ import annotations

from pathlib import Path

from .cgns import cgns_bases_and_solutions, read_cgns
from .exodus import exodus_time_steps, read_exodus
from .formats import reader_of
from .meshio_reader import read_meshio
from .off import read_off
from .paraview_collections import (
    pvd_step_files,
    pvd_time_steps,
    read_pvd,
    read_vtm,
    read_vtm_blocks,
    vtm_block_files,
    vtm_blocks,
)
from .piece_folders import Locate, nested, piece_locator
from .plot3d import grid_candidates, is_solution_name, read_plot3d, solution_candidates
from .vtk_files import parallel_piece_files, read_vtk_file
from ..volume import NoVolumeCells, ReaderError, VolumeData

__all__ = [
    "cgns_bases_and_solutions",
    "exodus_time_steps",
    "files_read",
    "has_blocks",
    "plot3d_files",
    "read_cgns",
    "read_exodus",
    "read_meshio",
    "read_off",
    "read_plot3d",
    "read_volume",
    "read_vtk_file",
    "read_vtm_blocks",
    "time_steps",
    "vtm_blocks",
]

# VTK's PolyData files (by the suffix VTK's writers give them) hold surfaces, lines and
# points only: collections name them (foamToVTK's boundary patches), the dialog does not.
_POLYDATA_SUFFIXES = (".vtp", ".pvtp")

# The time steps of each format whose files hold several (a volume object shows one per frame).
_TIME_STEPS = {"pvd": pvd_time_steps, "exodus": exodus_time_steps}


def _first_existing(candidates: list[Path]) -> Path | None:
    return next((c for c in candidates if c.is_file()), None)


def plot3d_files(path, q_path=None) -> tuple[Path, Path | None]:
    """(grid, solution or None) that a PLOT3D read of `path` opens: `q_path` when given, else
    the usual neighbour of a grid file (none when there is none), or the grid of a solution
    file. Raises ReaderError when a solution file has no grid beside it."""
    path = Path(path)
    if q_path is not None:
        return path, Path(q_path)
    if is_solution_name(path):
        grid = _first_existing(grid_candidates(path))
        if grid is None:
            looked = ", ".join(c.name for c in grid_candidates(path))
            raise ReaderError(
                f"{path}: looks like a PLOT3D solution (Q) file, but no grid file found (looked for {looked})"
            )
        return grid, path
    return path, _first_existing(solution_candidates(path))


def _read_plot3d_pair(path: Path, tets: bool, q_path) -> VolumeData:
    """Resolve which file is the grid and which the solution, then read them."""
    grid, solution = plot3d_files(path, q_path)
    volume = read_plot3d(grid, solution, tets=tets)
    if solution is None:
        looked = ", ".join(c.name for c in solution_candidates(path)) or "none by name"
        volume.warnings.append(f"{path.name}: no PLOT3D solution file found (looked for {looked}); geometry only")
    return volume


def _reader(path: Path) -> str:
    return reader_of(path) or "meshio"


def time_steps(path) -> list[float] | None:
    """The time of each step of a file holding several (a .pvd), increasing; None for a
    format whose files hold one."""
    steps = _TIME_STEPS.get(_reader(Path(path)))
    return steps(path) if steps else None


def has_blocks(path) -> bool:
    """Whether the file is made of blocks `read_volume(path, block=...)` reads one by one (.vtm)."""
    return _reader(Path(path)) == "vtm"


def _pieces_named(path: Path, step: int | None, block: str | None) -> list[Path]:
    """The pieces the file names, as it names them: a collection's (of the step or block), a
    parallel file's; [] for a file of none."""
    reader = _reader(path)
    if reader == "pvd":
        return pvd_step_files(path, step or 0)
    if reader == "vtm":
        return vtm_block_files(path, block)
    return parallel_piece_files(path) if reader == "vtk" else []


def _files_located(path: Path, locate: Locate, step: int | None, block: str | None) -> list[Path]:
    files = [path]
    for named in _pieces_named(path, step, block):
        # A piece may name pieces itself (a .pvd of .vtm files): theirs too. A missing one
        # is listed as it is, for the caller to report.
        found = locate(named)
        files += _files_located(found, nested(locate, named, found), None, None) if found.is_file() else [found]
    return files


def files_read(path, step: int | None = None, block: str | None = None, piece_folders=None) -> list[Path]:
    """The files `read_volume(path, step=step, block=block, piece_folders=piece_folders)`
    opens: the file, and the pieces of a collection or parallel file, theirs too (a PLOT3D
    solution file is the caller's `q_path`, see `plot3d_files`). Without `piece_folders`,
    the pieces where the files name them."""
    return _files_located(Path(path), piece_locator(path, piece_folders), step, block)


def read_volume(
    path,
    tets: bool = False,
    q_path=None,
    step: int | None = None,
    block: str | None = None,
    base: str | None = None,
    solution: str | None = None,
    piece_folders=None,
    views=None,
) -> VolumeData:
    """Read any supported volume file into a `VolumeData`.

    `tets=True` splits structured (PLOT3D, VTK) grids into 5 tetrahedra per hexahedron, as the
    paper does for its Table 1 datasets. `step` picks the time step of a file holding
    several (an index into `time_steps(path)`; None: the first), `block` one block of a
    .vtm by name (`vtm_blocks`; None: every block merged), `base` and `solution` a CGNS
    file's base and flow solution by name (None: the first). Unstructured files keep their
    own cells (the core renders hexahedra, wedges and pyramids natively), and the request
    is noted in `warnings`. `q_path` names a PLOT3D solution file explicitly. `piece_folders`
    ({folder of pieces as named, relative to `path`'s folder: the folder they are in now})
    reads the pieces of a collection or parallel file from where a packer moved them. Every failure (missing,
    truncated or corrupt file, no volume cells, bad cells or fields) raises `ReaderError`
    naming the file. Fields with NaN or infinite values are read (they render transparent)
    and counted in `warnings`. `views` (as `cellcast_core.Mesh`'s) culls the unstructured
    cells of the VTK files the core reads as they are read (`read_vtk_file`); the other
    formats are read whole.
    """
    return read_located(
        path,
        piece_locator(path, piece_folders),
        tets=tets,
        q_path=q_path,
        step=step,
        block=block,
        base=base,
        solution=solution,
        views=views,
    )


def read_located(
    path,
    locate: Locate,
    tets: bool = False,
    q_path=None,
    step: int | None = None,
    block: str | None = None,
    base: str | None = None,
    solution: str | None = None,
    views=None,
) -> VolumeData:
    """`read_volume`, the pieces the file names read where `locate` finds them (piece_folders.py)."""
    path = Path(path)
    if not path.is_file():
        raise ReaderError(f"{path}: no such file")
    if path.suffix.lower() in _POLYDATA_SUFFIXES:
        raise NoVolumeCells(f"{path}: a VTK PolyData file holds surfaces, lines and points only, no volume cells")
    reader = _reader(path)
    if step is not None and reader not in _TIME_STEPS:
        raise ReaderError(f"{path}: asked for time step {step}, but a {path.suffix} file holds one")
    if block is not None and not has_blocks(path):
        raise ReaderError(f"{path}: asked for block {block!r}, but only a .vtm file has blocks")
    if (base or solution) and reader != "cgns":
        raise ReaderError(f"{path}: asked for a CGNS base or solution, but it is not a CGNS file")
    if reader == "pvd":  # its pieces were read by read_volume, their warnings made there
        return read_pvd(path, step or 0, tets=tets, locate=locate)
    if reader == "vtm":
        return read_vtm(path, block, tets=tets, locate=locate)
    if reader == "plot3d" or q_path is not None:
        volume = _read_plot3d_pair(path, tets, q_path)
    elif reader == "cgns":
        volume = read_cgns(path, base, solution, tets=tets)
    elif reader == "vtk":
        volume = read_vtk_file(path, tets=tets, locate=locate, views=views)
    else:
        if reader == "exodus":
            volume = read_exodus(path, step or 0)
        else:
            volume = read_off(path) if reader == "off" else read_meshio(path)
        if tets and (volume.cell_types is not None or volume.cells.shape[1] != 4):
            volume.warnings.append(f"{path.name}: tets=True applies to structured grids only; cells kept as they are")
    for kind, name, count in volume.nonfinite_values():
        total = volume.n_points if kind == "point" else volume.n_cells
        volume.warnings.append(
            f"{path.name}: {kind} field {name!r} has {count:,} NaN or infinite values of {total:,}; "
            f"they render transparent"
        )
    return volume
