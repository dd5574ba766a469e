"""Whether numbering cells and points along a space-filling curve makes a large mesh step
faster (issue #27: 10^8 tetrahedra stepped at 198 ns, 10^7 at 126; the neighbour ->
vertex -> point chain misses to memory). The core is given the benchmark's sheared cube
(core_targets_bench's `_cube_tets`, five tetrahedra a hexahedron) in three numberings, made
here with numpy before the core sees them, so that the answer is known before the core
learns to renumber:

* `given`: as generated, hexahedra in rows along x, then y, then z (a reader's order);
* `morton`: cells by the Morton code (Z-order: the bits of the three coordinates
  interleaved, 21 a coordinate over the bounding box) of their centroid, points by their
  own; what a renumbering that knows nothing of the grid would make;
* `vertex morton`: points by the Morton code of their position, cells by their lowest
  point in that order (ties in the given order): an order the core could make of any
  mesh, which keeps most of a split hexahedron's tetrahedra together (a counting sort,
  as the face-neighbour build's);
* `hex morton`: the hexahedra by the Morton code of their grid index, each one's five
  tetrahedra kept together, points by theirs: the best case of the curve, which the core
  cannot know from tetrahedra alone.

Each mesh is built once, then rendered by EME (the benchmark's oblique view and
semi-transparent ramp, one thread) round after round, the numberings interleaved; the
table gives each one's build time, face-neighbour bytes and median ns per cell step.

    .venv/bin/python -m bench.cell_order_bench [--side 127] [--size 256] [--rounds 7] [--orders given morton "vertex morton" "hex morton"]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys

import cellcast_core
import numpy as np

from bench.core_targets_bench import _cube_tets
from bench.scene import oblique_camera, semi_transparent_tf

ORDERS = ("given", "morton", "vertex morton", "hex morton")
BITS = 21  # a coordinate's bits in a 63-bit Morton code


def _spread(v: np.ndarray) -> np.ndarray:
    """The low 21 bits of `v`, two zero bits after each (the magic-number bit spread)."""
    v = v.astype(np.uint64) & np.uint64(0x1FFFFF)
    for shift, mask in (
        (32, 0x1F00000000FFFF),
        (16, 0x1F0000FF0000FF),
        (8, 0x100F00F00F00F00F),
        (4, 0x10C30C30C30C30C3),
        (2, 0x1249249249249249),
    ):
        v = (v | (v << np.uint64(shift))) & np.uint64(mask)
    return v


def morton(ijk: np.ndarray) -> np.ndarray:
    """Morton codes of integer coordinates (n, 3)."""
    return _spread(ijk[:, 0]) | (_spread(ijk[:, 1]) << np.uint64(1)) | (_spread(ijk[:, 2]) << np.uint64(2))


def _quantized(xyz: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    return ((xyz - lo) / (hi - lo) * (2**BITS - 1)).clip(0, 2**BITS - 1).astype(np.uint64)


def _grid_index(n: int, dims: int) -> np.ndarray:
    """(i, j, k) of the first n entries of a dims^3 grid numbered along x, then y, then z."""
    i = np.arange(n)
    return np.column_stack([i % dims, i // dims % dims, i // (dims * dims)])


def renumbered(points, tets, scalars, point_order, cell_order):
    """The mesh with point `point_order[k]` as point k and cell `cell_order[k]` as cell k."""
    new_index = np.empty_like(point_order)
    new_index[point_order] = np.arange(len(point_order))
    return points[point_order], new_index[tets[cell_order]].astype(np.uint32), scalars[point_order]


def numbered(order: str, side: int, points, tets, scalars):
    if order == "given":
        return points, tets, scalars
    lo, hi = points.min(0), points.max(0)
    if order == "vertex morton":
        point_order = np.argsort(morton(_quantized(points, lo, hi)), kind="stable")
        new_index = np.empty_like(point_order)
        new_index[point_order] = np.arange(len(point_order))
        cell_order = np.argsort(new_index[tets].min(axis=1), kind="stable")
        return renumbered(points, tets, scalars, point_order, cell_order)
    if order == "morton":
        point_order = np.argsort(morton(_quantized(points, lo, hi)), kind="stable")
        centroids = points[tets].mean(axis=1)
        cell_order = np.argsort(morton(_quantized(centroids, lo, hi)), kind="stable")
        return renumbered(points, tets, scalars, point_order, cell_order)
    hexes = (side - 1) ** 3
    point_order = np.argsort(morton(_grid_index(side**3, side)), kind="stable")
    hex_order = np.argsort(morton(_grid_index(hexes, side - 1)), kind="stable")
    cell_order = (hex_order[:, None] * 5 + np.arange(5)).ravel()
    return renumbered(points, tets, scalars, point_order, cell_order)


def run(side: int, size: int, rounds: int, orders=ORDERS, threads: int = 1) -> dict:
    points, tets, scalars = _cube_tets(side)
    camera = cellcast_core.Camera(**oblique_camera(points, size))
    tf = cellcast_core.TransferFunction(**semi_transparent_tf(points, scalars))
    meshes, out = {}, {}
    for order in orders:
        p, t, s = numbered(order, side, points, tets, scalars)
        meshes[order] = cellcast_core.Mesh(p, t, point_scalars=s, flat_cells="keep")
        info = meshes[order].info()
        out[order] = dict(build_s=info["build_s"], face_neighbor_bytes=info["bytes"]["face_neighbors"], ns=[])
        del p, t, s
    for _ in range(rounds):
        for order, mesh in meshes.items():
            stats = cellcast_core.render(mesh, camera, tf, method="eme", threads=threads).stats
            out[order]["ns"].append(stats["render_s"] * threads / stats["cell_steps"] * 1e9)
            out[order]["cell_steps"] = stats["cell_steps"]
    for r in out.values():
        r["ns_per_step"] = statistics.median(r["ns"])
    return dict(cells=len(tets), side=side, size=size, threads=threads, rounds=rounds, orders=out)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--side", type=int, default=127, help="points a side (127: 10^7 tets, 273: 10^8)")
    parser.add_argument("--size", type=int, default=256)
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--orders", nargs="+", choices=ORDERS, default=list(ORDERS))
    args = parser.parse_args(argv)
    result = run(args.side, args.size, args.rounds, tuple(args.orders), args.threads)
    for order, r in result["orders"].items():
        rounds = " ".join(f"{ns:.0f}" for ns in r["ns"])
        print(
            f"{order:11s} build {r['build_s']:6.2f} s  face neighbours {r['face_neighbor_bytes'] / 1e6:8.1f} MB  "
            f"{r['ns_per_step']:6.1f} ns/step (rounds: {rounds})  steps {r['cell_steps']:,}"
        )
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
