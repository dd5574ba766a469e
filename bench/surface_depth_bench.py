"""How long `cellcast_core.surface_depth` takes beside a volume render of the same view.

Random triangles (10^4, 10^5, 10^6) scattered through the Blunt Fin's bounding box, each a
small random triangle (vertices within about 0.5% of the box's diagonal of its centre),
seen at 1920x1080 by the benchmark's oblique camera (bench.scene) widened to 16:9; beside
them an EME render of the Blunt Fin (187,395 tetrahedra) of the same view and size. Each
time is the median of `--repeats` runs on `--threads` threads.

    .venv/bin/python -m bench.surface_depth_bench [--threads 2] [--repeats 3]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import cellcast_core as cc
from bench.scene import semi_transparent_tf, widened_camera
from fixtures.data import data_dir
from volume_data import read_volume

WIDTH, HEIGHT = 1920, 1080
COUNTS = (10_000, 100_000, 1_000_000)


def random_triangles(count: int, lo: np.ndarray, hi: np.ndarray, seed: int = 12) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    size = 0.005 * float(np.linalg.norm(hi - lo))
    centres = rng.uniform(lo, hi, size=(count, 3))
    points = (centres[:, None, :] + rng.normal(0.0, size, size=(count, 3, 3))).reshape(-1, 3)
    return points, np.arange(3 * count, dtype=np.int64).reshape(count, 3)


def median_time(run, repeats: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        out = run()
        times.append(time.perf_counter() - start)
    return statistics.median(times), out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()

    volume = read_volume(data_dir() / "paper/bluntfinxyz.bin", tets=True)
    points = volume.points
    camera = cc.Camera(**widened_camera(points, WIDTH, HEIGHT))
    lo, hi = points.min(axis=0), points.max(axis=0)
    print(f"surface_depth at {WIDTH}x{HEIGHT}, {args.threads} threads, median of {args.repeats}")
    for count in COUNTS:
        tri_points, triangles = random_triangles(count, lo, hi)
        seconds, depth = median_time(
            lambda: cc.surface_depth(tri_points, triangles, camera, threads=args.threads), args.repeats
        )
        covered = float(np.isfinite(depth).mean())
        print(f"  {count:>9,} triangles: {seconds:7.3f} s  ({covered:.0%} of pixels covered)")

    scalars = volume.point_fields["density"]
    mesh = cc.Mesh(points, volume.cells, point_scalars=scalars, flat_cells="keep")
    tf = cc.TransferFunction(**semi_transparent_tf(points, scalars))
    seconds, result = median_time(lambda: cc.render(mesh, camera, tf, method="eme", threads=args.threads), args.repeats)
    print(
        f"  EME volume render, Blunt Fin ({len(volume.cells):,} tetrahedra): {seconds:7.3f} s "
        f"(render_s {result.stats['render_s']:.3f} s)"
    )


if __name__ == "__main__":
    main()
