"""Pre-integration (issue 14): how long a new transfer function's table takes to build, and
whether a changed core renders the paper's datasets as another build does.

    python -m bench.preintegration_check build-time [--threads N] [--repeat R]
    python -m bench.preintegration_check render OUT.npz [--size S]
    python -m bench.preintegration_check compare A.npz B.npz [--tolerance T]

`build-time` renders one pixel of Blunt Fin with a fresh TransferFunction (the benchmark's,
and the add-on's Viridis table, each on a linear and on a logarithmic scale) and with the
same one again: the difference is the table's build, in wall-clock time and in the
process's CPU time (all threads: steadier than the wall clock on a loaded machine).
`render` writes the images of Blunt Fin, Combustion Chamber and Oxygen Post (EME and ME,
the default integration, both scales) with whichever cellcast_core is imported
(PYTHONPATH picks the build), and `compare` reports the largest difference per channel
between two such files, failing above the tolerance.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import cellcast_core
import numpy as np

from bench.datasets import DATASETS
from bench.scene import oblique_camera, semi_transparent_tf
from export.transfer_functions import TABLE_SAMPLES
from volume_object.colormap_data import COLORMAP_DATA

CHECKED = ("bluntfin", "combustion", "oxygen")
DATA = Path(os.environ.get("CELLCAST_DATA", Path(__file__).resolve().parents[1] / "../shared/data"))
# A logarithmic scale needs a positive range: the benchmark's, its low end raised to a
# thousandth of its high end where the data reach zero (the Oxygen Post's speed).
LOG_FLOOR = 1e-3


def transfer_functions(points, scalars) -> dict[str, dict]:
    """The benchmark's transfer function on a linear and on a logarithmic scale."""
    linear = semi_transparent_tf(points, scalars)
    lo, hi = linear["scalar_range"]
    log = dict(linear, scalar_range=(max(lo, LOG_FLOOR * hi), hi), scale="log")
    return {"linear": linear, "log": log}


def colormap_tf(tf_args: dict) -> dict:
    """`tf_args` with the add-on's table instead: Viridis's 32 stops on 256 entries
    (export.transfer_functions.TABLE_SAMPLES), the benchmark's alpha ramp: a bend at
    every stop, as a colour map in Blender has."""
    stops = COLORMAP_DATA["VIRIDIS"][3]
    t = np.linspace(0.0, 1.0, TABLE_SAMPLES)
    rgb = [np.interp(t, [p for p, _ in stops], [c[k] for _, c in stops]) for k in range(3)]
    return dict(tf_args, table=np.column_stack([*rgb, 0.05 + 0.95 * t]))


def load(name: str):
    spec = DATASETS[name]
    volume = spec.load(DATA)
    mesh = cellcast_core.Mesh(**volume.core_mesh_args(spec.field), flat_cells="keep")
    return volume, mesh, volume.field(spec.field)[0]


def build_time(threads: int, repeat: int) -> None:
    volume, mesh, scalars = load("bluntfin")
    view = oblique_camera(volume.points, 64)
    camera = cellcast_core.Camera(**view, region=(32, 32, 33, 33))
    cases = [(f"{name} table, {scale}", args)
             for scale, bench_args in transfer_functions(volume.points, scalars).items()
             for name, args in (("benchmark", bench_args), ("viridis", colormap_tf(bench_args)))]
    for label, tf_args in cases:
        builds, cpu = [], []
        for _ in range(repeat):
            tf = cellcast_core.TransferFunction(**tf_args)
            times = []
            for _ in ("fresh", "cached"):
                start = time.process_time()
                times.append((cellcast_core.render(mesh, camera, tf, threads=threads).stats["render_s"],
                              time.process_time() - start))
            (fresh, fresh_cpu), (cached, cached_cpu) = times
            builds.append(fresh - cached)
            cpu.append(fresh_cpu - cached_cpu)
        print(f"{label}: pre-integration table build {1e3 * statistics.median(builds):.1f} ms wall, "
              f"{1e3 * statistics.median(cpu):.1f} ms CPU (all threads), medians of {repeat}, threads={threads}")


def render(out: str, size: int) -> None:
    images = {}
    for name in CHECKED:
        volume, mesh, scalars = load(name)
        camera = cellcast_core.Camera(**oblique_camera(volume.points, size))
        for scale, tf_args in transfer_functions(volume.points, scalars).items():
            tf = cellcast_core.TransferFunction(**tf_args)
            for method in ("eme", "me"):
                result = cellcast_core.render(mesh, camera, tf, method=method)
                images[f"{name}/{scale}/{method}"] = result.rgba
                print(f"{name} {scale} {method}: {result.stats['render_s']:.3f} s, "
                      f"{result.stats['failed_pixels']} failed", flush=True)
    np.savez_compressed(out, **images)


def compare(a: str, b: str, tolerance: float) -> int:
    first, second = np.load(a), np.load(b)
    worst = 0.0
    for key in sorted(first.files):
        diff = np.abs(first[key].astype(np.float64) - second[key].astype(np.float64)).max(axis=(0, 1))
        worst = max(worst, float(diff.max()))
        print(f"{key}: largest difference per channel (R, G, B, A) {', '.join(f'{d:.2e}' for d in diff)}")
    for name in CHECKED:
        for scale in ("linear", "log"):
            eme, me = second[f"{name}/{scale}/eme"], second[f"{name}/{scale}/me"]
            print(f"{name}/{scale}: ME and EME bit-identical in {b}: {np.array_equal(eme, me)}")
    print(f"largest: {worst:.2e} (tolerance {tolerance:.0e})")
    return 0 if worst <= tolerance else 1


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    timing = sub.add_parser("build-time")
    timing.add_argument("--threads", type=int, default=0)
    timing.add_argument("--repeat", type=int, default=5)
    images = sub.add_parser("render")
    images.add_argument("out")
    images.add_argument("--size", type=int, default=256)
    check = sub.add_parser("compare")
    check.add_argument("a")
    check.add_argument("b")
    check.add_argument("--tolerance", type=float, default=1e-6)
    args = parser.parse_args()
    if args.command == "build-time":
        build_time(args.threads, args.repeat)
    elif args.command == "render":
        render(args.out, args.size)
    else:
        return compare(args.a, args.b, args.tolerance)
    return 0


if __name__ == "__main__":
    sys.exit(main())
