"""Volume meshes as data, without Blender: `VolumeData`, the one type every reader returns,
and what is derived from it.

Pure Python + numpy (+ meshio, h5py and the core's VTK reader for the formats they read), no bpy: the add-on imports it
relatively, and tests, benchmarks and users' scripts import it as the package
`volume_data` with the repository root on the path (pytest.ini puts it there for tests).

* readers/: files in, VolumeData out (`read_volume` picks the reader from the name);
* structured.py: curvilinear grids as hexahedra or 5-tetrahedra splits;
* refine.py: regular 1:8 refinement of tetrahedral meshes (the paper's SPX);
* boundary.py: the boundary surface, which becomes a volume object's Blender mesh;
* mean_chord.py: the mean chord 4V/S, the length the relative density is across;
* demo.py: the generated demonstration volume.
* default_field.py: the field a fresh import renders (a physical quantity, not a flag).
* frame_sequences.py: one file per frame, named by a '#' pattern.
"""

from .boundary import boundary_surface
from .default_field import default_field
from .demo import demo_volume
from .mean_chord import MeanChord
from .readers import read_volume
from .refine import refine_tets
from .structured import structured_volume
from .volume import ReaderError, VolumeData, finite_range, positive_range

__all__ = [
    "MeanChord",
    "ReaderError",
    "VolumeData",
    "boundary_surface",
    "default_field",
    "demo_volume",
    "finite_range",
    "positive_range",
    "read_volume",
    "refine_tets",
    "structured_volume",
]
