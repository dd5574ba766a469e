"""h5py, for the readers of HDF5-based files (CGNS, netCDF-4 Exodus), or a clear error."""

from __future__ import annotations

from pathlib import Path

from ..volume import ReaderError


def import_h5py(path: Path, reading: str):
    """The h5py module, or a ReaderError naming the file `reading` (what reading it is: "reading
    CGNS") needs h5py for, and why h5py is not there."""
    try:
        import h5py
    except ImportError as exc:
        raise ReaderError(f"{path}: {reading} needs the Python module h5py, which is not installed") from exc
    except Exception as exc:
        # A Blender that has the system's HDF5 library loaded (Debian's 4.3.2) makes the bundled
        # h5py's modules bind to it instead of the HDF5 in their wheel: they fail at import
        # ("Not a datatype").
        raise ReaderError(
            f"{path}: {reading} needs the Python module h5py, which fails to load in this Blender "
            f"({type(exc).__name__}: {exc}); this Blender has another HDF5 library loaded, which the "
            f"bundled h5py cannot work with"
        ) from exc
    return h5py
