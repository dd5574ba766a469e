"""View culling (issue 28): what a mesh built for a close-up costs against the whole mesh.

The generated grid of `--side`³ points (5 (side - 1)³ tetrahedra, the benchmark's grid-1e7
at side 127: 9,765,625 tets; fixtures.grids.delta_wing_standin) is built whole, then for
cameras that see a fraction of it: orthographic views straight down on a centred window of
that fraction of the grid's plan, and a perspective close-up from above one corner. For
each: the cells kept, the structures' bytes (Mesh.info()["bytes"], every structure), the
build time (median of `--repeats` builds, the cull included) and their ratios to the whole
mesh's; then each view is rendered (EME, 64x64) from both meshes and compared bit for bit.

    .venv/bin/python -m bench.culling_bench [--side 127] [--repeats 3]
"""

from __future__ import annotations

import argparse
import statistics

import numpy as np

import cellcast_core as cc
from bench.scene import semi_transparent_tf
from fixtures.cameras import look_at
from fixtures.grids import delta_wing_standin

FRACTIONS = (0.01, 0.1, 0.3)
SIZE = 64


def top_view(lo, hi, fraction):
    """An orthographic camera looking down -Z on a centred window of `fraction` of the plan."""
    centre, extent = (lo + hi) / 2, (hi - lo) * np.sqrt(fraction) / 2
    pose = np.eye(4)
    pose[:3, 3] = (centre[0], centre[1], hi[2] + 1.0)
    return cc.Camera(pose, "orthographic", SIZE, SIZE, (-extent[0], extent[0], -extent[1], extent[1]))


def close_up(lo, hi):
    """A perspective camera above the grid's first corner, looking down at it."""
    target = lo + (hi - lo) * np.array([0.2, 0.25, 0.0])
    eye = target + (hi - lo) * np.array([0.05, 0.05, 0.9]) + np.array([0.0, 0.0, hi[2] - lo[2]])
    return cc.Camera(look_at(eye, target), "perspective", SIZE, SIZE, (-0.2, 0.2, -0.2, 0.2))


def build(volume, repeats, views=None):
    """(mesh, median build seconds) of `repeats` builds."""
    times, mesh = [], None
    for _ in range(repeats):
        mesh = None  # the previous build's memory is freed before the next
        mesh = cc.Mesh(volume.points, volume.cells, point_scalars=volume.point_fields["vorticity"], views=views)
        times.append(mesh.info()["build_s"])
    return mesh, statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--side", type=int, default=127)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    volume = delta_wing_standin((args.side,) * 3)
    lo, hi = volume.points.min(axis=0), volume.points.max(axis=0)
    field = volume.point_fields["vorticity"]
    tf = cc.TransferFunction(**semi_transparent_tf(volume.points, field))
    whole, whole_s = build(volume, args.repeats)
    whole_bytes = sum(whole.info()["bytes"].values())
    cells = whole.info()["cells"]
    print(f"{cells:,} tetrahedra: whole build {whole_s:.2f} s, {whole_bytes / 2**20:.1f} MiB")
    print("| view | cells kept | fraction | MiB | bytes ratio | build s | time ratio | images |")
    print("|---|---:|---:|---:|---:|---:|---:|---|")
    views = [(f"top, {f:.0%} of the plan", top_view(lo, hi, f)) for f in FRACTIONS]
    views.append(("perspective close-up", close_up(lo, hi)))
    for name, camera in views:
        culled, culled_s = build(volume, args.repeats, [camera])
        info = culled.info()
        culled_bytes = sum(info["bytes"].values())
        a, b = (cc.render(m, camera, tf, method="eme") for m in (whole, culled))
        same = all(np.array_equal(x, y) for x, y in [(a.rgba, b.rgba), (a.depth, b.depth), (a.cells, b.cells)])
        print(
            f"| {name} | {info['cells']:,} | {info['cells'] / cells:.3f} | {culled_bytes / 2**20:.1f} | "
            f"{culled_bytes / whole_bytes:.3f} | {culled_s:.3f} | {culled_s / whole_s:.3f} | "
            f"{'bit-identical' if same else 'DIFFER'} |"
        )
        culled = None


if __name__ == "__main__":
    main()
