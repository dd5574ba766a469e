"""Every dataset the benchmark renders, by name.

* the paper's five (Table 1, section 4.2), from ../shared/data/paper, loaded as the paper
  used them: Blunt Fin, Combustion Chamber and Oxygen Post are the PLOT3D grids split into
  5 tetrahedra per hexahedron; SPX is the public base mesh refined 1:8 twice; the Delta
  Wing is the synthetic stand-in of the same dimensions (the original grid is not
  available). Each entry names the scalar field rendered: density where it varies,
  velocity magnitude for the Oxygen Post (its density is constant 1.0, see
  ../shared/data/README.md);
* a real hexahedral simulation result from ../shared/data/real (the room fire, 10,462
  hexahedra), where interpolation="cell" differs from the paper's face interpolation;
* generated grids of growing size for time against cell count, which need no files: the
  Delta Wing stand-in's curvilinear grid and field (fixtures.grids.delta_wing_standin) at
  n x n x n points, split 5 tetrahedra per hexahedron, so the cost is measured on the same
  kind of mesh from 10^4 to 10^7 cells.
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


PAPER_DATASETS = {
    "bluntfin": Dataset(
        "Blunt Fin", ("paper/bluntfinxyz.bin", "paper/bluntfinq.bin"), "density", _plot3d("paper/bluntfinxyz.bin")
    ),
    "combustion": Dataset(
        "Combustion Chamber", ("paper/combxyz.bin", "paper/combq.bin"), "density", _plot3d("paper/combxyz.bin")
    ),
    "oxygen": Dataset(
        "Oxygen Post", ("paper/postxyz.bin", "paper/postq.bin"), "velocity_magnitude", _plot3d("paper/postxyz.bin")
    ),
    "spx": Dataset(
        "SPX (refined twice)",
        ("paper/spx.vtk",),
        "scalars",
        lambda data_dir: refine_tets(read_volume(data_dir / "paper/spx.vtk"), levels=2),
    ),
    "delta": Dataset("Delta Wing (stand-in)", (), "vorticity", lambda data_dir: delta_wing_standin()),
}


def _generated_grid(side: int) -> Dataset:
    return Dataset(
        f"generated grid {side}³ ({5 * (side - 1) ** 3:,} tets)",
        (),
        "vorticity",
        lambda data_dir: delta_wing_standin((side, side, side)),
    )


REAL_DATASETS = {
    "fire": Dataset(
        "Room fire (hexahedra)", ("real/fire_ug.vtu",), "t", lambda data_dir: read_volume(data_dir / "real/fire_ug.vtu")
    ),
}
# Points per side for about 10^k cells: 5 (side - 1)^3 tetrahedra.
_SIDES = {f"grid-{label}": round((float(label) / 5) ** (1 / 3)) + 1 for label in ("1e4", "1e5", "1e6", "1e7")}
GENERATED_CELLS = {name: 5 * (side - 1) ** 3 for name, side in _SIDES.items()}
GENERATED_DATASETS = {name: _generated_grid(side) for name, side in _SIDES.items()}
DATASETS = {**PAPER_DATASETS, **REAL_DATASETS, **GENERATED_DATASETS}
# Cells of each dataset as loaded (Table 1 for the paper's, which the readers reproduce),
# to plan which methods run on it before loading it.
CELLS = {
    "bluntfin": 187_395,
    "combustion": 215_040,
    "oxygen": 513_375,
    "spx": 827_904,
    "delta": 1_005_675,
    "fire": 10_462,
    **GENERATED_CELLS,
}
TETRAHEDRAL = set(DATASETS) - set(REAL_DATASETS)  # the others need methods that take any cell


def missing_files(name: str, data_dir: Path) -> list[Path]:
    """The files dataset `name` needs that are not under `data_dir`."""
    return [data_dir / f for f in DATASETS[name].files if not (data_dir / f).is_file()]


def available(names, data_dir: Path) -> tuple[list[str], dict[str, str]]:
    """(the names whose files are there, {skipped name: why})."""
    skipped = {}
    for name in names:
        missing = missing_files(name, data_dir)
        if missing:
            skipped[name] = f"missing {', '.join(str(m) for m in missing)} (use --data or CELLCAST_DATA)"
    return [name for name in names if name not in skipped], skipped
