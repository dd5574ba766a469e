"""The formats the bundled readers read: one table, which the import dialog's file filter
(ops/import_volume.py), `read_volume`'s dispatch and the Formats section of docs/MANUAL.md follow,
so that none of them offers a format the others do not read.

Each row is one format: its name, its file suffixes and the reader module that reads it
(`reader`, a key of `read_volume`'s dispatch; readers/__init__.py says which hold several
time steps, shown one per frame). A format is listed only once a file written by its own
writer imports and renders in Blender (tests/blender/test_import_formats.py); the HDF5
ones (CGNS, netCDF-4 Exodus, MED, XDMF, H5M) read with the bundled h5py.
"""

from __future__ import annotations

import dataclasses
import os

from .exodus import is_netcdf
from .plot3d import PLOT3D_EXTENSIONS
from .vtk_files import PARALLEL_SUFFIXES


@dataclasses.dataclass(frozen=True)
class Format:
    name: str
    suffixes: tuple[str, ...]
    reader: str  # "vtk", "meshio", "plot3d", "off", "pvd", "vtm", "cgns", "exodus": the module reading it


FORMATS = (
    Format("VTK XML unstructured grid", (".vtu",), "vtk"),
    Format("VTK XML structured, rectilinear and image grids", (".vts", ".vtr", ".vti"), "vtk"),
    Format("VTK XML parallel (pieces)", PARALLEL_SUFFIXES, "vtk"),
    Format("VTK legacy", (".vtk",), "vtk"),
    Format("ParaView data (time series of pieces)", (".pvd",), "pvd"),
    Format("VTK multiblock", (".vtm",), "vtm"),
    Format("Gmsh, ANSYS", (".msh",), "meshio"),
    Format("Abaqus", (".inp",), "meshio"),
    Format("Medit", (".mesh", ".meshb"), "meshio"),
    Format("Nastran", (".bdf", ".fem", ".nas"), "meshio"),
    Format("FLAC3D", (".f3grid",), "meshio"),
    Format("Tecplot", (".dat", ".tec"), "meshio"),
    Format("UGRID", (".ugrid",), "meshio"),
    Format("SU2", (".su2",), "meshio"),
    Format("MED (Salome)", (".med",), "meshio"),
    Format("XDMF", (".xdmf", ".xmf"), "meshio"),
    Format("H5M (MOAB)", (".h5m",), "meshio"),
    Format("CGNS (HDF5)", (".cgns",), "cgns"),
    Format("Exodus II and Genesis", (".e", ".exo", ".ex2", ".gen"), "exodus"),
    Format("Silva's tetrahedral OFF", (".off",), "off"),
    Format("PLOT3D grid and solution (Q)", PLOT3D_EXTENSIONS, "plot3d"),
)

_BY_SUFFIX = {suffix: entry for entry in FORMATS for suffix in entry.suffixes}


def format_of(path) -> Format | None:
    """The table's row for `path`'s suffix (any case), or None when it is not listed."""
    return _BY_SUFFIX.get(os.path.splitext(str(path))[1].lower())


def reader_of(path) -> str | None:
    """The reader of the file `path`: its row's, but a file with a PLOT3D suffix that is
    netCDF (by its first bytes) is a Genesis/Exodus mesh: `.g` is both PLOT3D's grid suffix
    and Genesis', and a PLOT3D grid starts with its dimensions, never with netCDF's or
    HDF5's signature. None when the suffix is not listed."""
    entry = format_of(path)
    if entry is None:
        return None
    if entry.reader == "plot3d":
        try:
            with open(path, "rb") as f:
                if is_netcdf(f.read(8)):
                    return "exodus"
        except OSError:
            pass  # a missing or unreadable file: its reader says so
    return entry.reader


def file_patterns() -> str:
    """Every listed suffix as a file browser's filter, `*.vtu;*.vtk;...`."""
    return ";".join(f"*{suffix}" for entry in FORMATS for suffix in entry.suffixes)
