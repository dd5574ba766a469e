"""What finding the cells that fold (native/src/folds.rs) costs a mesh build: the cells of
the orientation fewer cells were given in are tested against their neighbours, so a mesh
given in one orientation pays nothing and one given half each way the most. The core is
given the same tetrahedra (an n^3 block, six a cube) with none, a tenth and half of them
written the other way round (two vertices swapped, chosen at random), each built `rounds`
times, the three interleaved; the table gives each one's median build time and its ratio
to the mesh given in one orientation (the mirroring of the inverted cells is in both: a
core without the test pays it too).

    .venv/bin/python -m bench.fold_bench [--side 60] [--rounds 7]
"""

from __future__ import annotations

import argparse
import statistics

import cellcast_core
import numpy as np

from fixtures import meshgen, stress_meshes

SHARES = {"one orientation": 0.0, "a tenth inverted": 0.1, "half inverted": 0.5}


def meshes(side: int) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    points, cells, _ = meshgen.block(side, "six")
    cells = cells.astype(np.uint32)
    return points, {name: stress_meshes.invert_some(cells, share, seed=0)[0] for name, share in SHARES.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--side", type=int, default=60)
    parser.add_argument("--rounds", type=int, default=7)
    args = parser.parse_args()
    points, given = meshes(args.side)
    times: dict[str, list[float]] = {name: [] for name in given}
    info = {}
    for _ in range(args.rounds):
        for name, cells in given.items():
            mesh = cellcast_core.Mesh(points, cells)
            info[name] = mesh.info()
            times[name].append(info[name]["build_s"])
    base = statistics.median(times["one orientation"])
    print(f"{len(points):,} points, {len(given['one orientation']):,} tetrahedra, {args.rounds} rounds")
    print("| given | inverted cells | folded cells | build (median) | / one orientation |")
    print("|---|---|---|---|---|")
    for name, ts in times.items():
        median = statistics.median(ts)
        row = (
            name,
            f"{info[name]['inverted_cells']:,}",
            info[name].get("folded_cells", "(not counted)"),
            f"{median:.3f} s",
        )
        print("| " + " | ".join(map(str, row)) + f" | {median / base:.2f} |")


if __name__ == "__main__":
    main()
