"""The paper's benchmark datasets (Table 1, section 4.2), loaded as the paper used them.

Blunt Fin, Combustion Chamber and Oxygen Post are the PLOT3D grids split into 5
tetrahedra per hexahedron; SPX is the public base mesh refined 1:8 twice; the Delta Wing
is the synthetic stand-in of the same dimensions (the original grid is not available).
Each entry names the scalar field rendered: density where it varies, velocity magnitude
for the Oxygen Post (its density is constant 1.0, see ../shared/data/README.md).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Callable

from fixtures.grids import delta_wing_standin
from volume_data import VolumeData, read_volume, refine_tets


@dataclasses.dataclass(frozen=True)
class Dataset:
    title: str
    files: tuple[str, ...]  # relative to the data folder; empty for generated data
    field: str
    load: Callable[[Path], VolumeData]


def _plot3d(xyz: str) -> Callable[[Path], VolumeData]:
    return lambda data_dir: read_volume(data_dir / xyz, tets=True)


DATASETS = {
    "bluntfin": Dataset("Blunt Fin", ("paper/bluntfinxyz.bin", "paper/bluntfinq.bin"), "density",
                        _plot3d("paper/bluntfinxyz.bin")),
    "combustion": Dataset("Combustion Chamber", ("paper/combxyz.bin", "paper/combq.bin"), "density",
                          _plot3d("paper/combxyz.bin")),
    "oxygen": Dataset("Oxygen Post", ("paper/postxyz.bin", "paper/postq.bin"), "velocity_magnitude",
                      _plot3d("paper/postxyz.bin")),
    "spx": Dataset("SPX (refined twice)", ("paper/spx.vtk",), "scalars",
                   lambda data_dir: refine_tets(read_volume(data_dir / "paper/spx.vtk"), levels=2)),
    "delta": Dataset("Delta Wing (stand-in)", (), "vorticity", lambda data_dir: delta_wing_standin()),
}  # fmt: skip

