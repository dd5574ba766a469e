"""The reader's view culling (issue 28): the peak memory and time of reading a 10⁷-cell .vtu
whole against reading it for a view (`cellcast_core.read_vtk(path, views=...)`).

The generated grid of `--side`³ points (bench/culling_bench.py's: 5 (side - 1)³ tetrahedra,
10,001,880 at side 127) is written by VTK's XML writer under `--dir` (a temporary folder,
never the repository), appended raw data, `--compressor` none or zlib (VTK's default).
Each read runs in a child process of its own; its peak is the child's VmHWM (the high-water
mark of its resident set, the interpreter and numpy included: the first row is a child that
reads nothing; Linux), its time the read's wall clock, the file in the page cache. Views: bench/culling_bench.py's orthographic top views and its
perspective close-up (about a tenth of the grid), a top view of the whole plan (every cell kept)
and one looking away (none kept: the read's bookkeeping against the file's size, issue 28).
Then the mesh of each culled read that kept cells is built and its view rendered (EME, 64x64)
against the mesh built of the whole file, bit for bit. `--float32` stores the points and the
field as Float32 (as large-data writers do), the connectivity as Int32. `--legacy` writes a
legacy binary .vtk instead (VTK's legacy writer, its 5.1 layout: OFFSETS and CONNECTIVITY).
`--peaks N` measures only the peaks and times of the whole read and the reads that keep
nothing, everything and the close-up, each N times (medians; no mesh built), of the file
`--file` (written there if it is not: a second core, run by another interpreter, can read the
same file).

    .venv/bin/python -m bench.read_culling_bench [--side 127] [--compressor none] [--float32] [--legacy] [--dir /tmp]
    .venv/bin/python -m bench.read_culling_bench --legacy --peaks 3 --file /tmp/grid127.vtk
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import cellcast_core as cc
from bench.culling_bench import close_up, top_view
from bench.scene import semi_transparent_tf
from fixtures.grids import delta_wing_standin
from fixtures.vtk_writers import write_legacy, write_xml

VIEWS = {
    "top, 1% of the plan": 0.01,
    "top, 10% of the plan": 0.1,
    "perspective close-up": "close-up",
    "top, the whole plan": 1.0,
    "looking away": "away",
}


def away(lo, hi):
    """An orthographic camera above the grid looking up, away from it: it sees no cell."""
    pose = np.diag([1.0, -1.0, -1.0, 1.0])  # the camera's -Z is the mesh's +Z
    pose[:3, 3] = ((lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, hi[2] + 1.0)
    return cc.Camera(pose, "orthographic", 64, 64, (-1.0, 1.0, -1.0, 1.0))


def view(name, lo, hi):
    fraction = VIEWS[name]
    if fraction == "close-up":
        return close_up(lo, hi)
    return away(lo, hi) if fraction == "away" else top_view(lo, hi, fraction)


def write_grid(side, compressor, folder, field_type=np.float64, float32=False, legacy=False, path=None):
    """The grid as a .vtu in `folder` (VTK's writer, appended raw data, the field stored as
    `field_type`; with `float32` the points and field as Float32 and the connectivity as
    Int32), or with `legacy` as a binary legacy .vtk; at `path` when given (not written again
    if it is there); its bounds."""
    from vtk.util.numpy_support import numpy_to_vtk
    from vtkmodules import vtkCommonCore, vtkCommonDataModel

    volume = delta_wing_standin((side,) * 3)
    grid = vtkCommonDataModel.vtkUnstructuredGrid()
    points = vtkCommonCore.vtkPoints()
    points.SetData(numpy_to_vtk(volume.points.astype(np.float32 if float32 else np.float64), deep=True))
    grid.SetPoints(points)
    cells = vtkCommonDataModel.vtkCellArray()
    n = len(volume.cells)
    index = np.int32 if float32 else np.int64
    offsets = numpy_to_vtk(np.arange(n + 1, dtype=index) * 4, deep=True)
    cells.SetData(offsets, numpy_to_vtk(volume.cells.astype(index).ravel(), deep=True))
    types = numpy_to_vtk(np.full(n, 10, dtype=np.uint8), deep=True)  # VTK_TETRA
    grid.SetCells(types, cells)
    field = numpy_to_vtk(volume.point_fields["vorticity"].astype(np.float32 if float32 else field_type), deep=True)
    field.SetName("vorticity")
    grid.GetPointData().AddArray(field)
    lo, hi = volume.points.min(axis=0), volume.points.max(axis=0)
    path = Path(path) if path else Path(folder) / f"grid{side}.{'vtk' if legacy else 'vtu'}"
    if not path.exists():
        if legacy:
            write_legacy(path, grid, binary=True)
        else:
            write_xml(path, grid, "appended", compressor, 64, False)
    return path, lo, hi


def child(path, name, lo, hi):
    """In a child process: read `path` (for view `name`, or whole: "") and print its peak:
    VmHWM, the high-water mark of this program's resident set (ru_maxrss would carry the
    parent's over the exec)."""
    start = time.perf_counter()
    read = {}
    if name is not None:
        views = [view(name, np.array(lo), np.array(hi))] if name else None
        read = cc.read_vtk(path, views=views)
    seconds = time.perf_counter() - start
    status = Path("/proc/self/status").read_text().split("\n")
    peak = next(int(line.split()[1]) for line in status if line.startswith("VmHWM:")) * 1024  # kB
    print(json.dumps({"peak": peak, "s": seconds, "cells": len(read.get("types", ()))}))


def measure(path, name, lo, hi):
    """The child's {"peak", "s", "cells"} of one read."""
    args = [
        sys.executable,
        "-m",
        "bench.read_culling_bench",
        "--child",
        str(path),
        json.dumps([name, list(lo), list(hi)]),
    ]
    return json.loads(subprocess.run(args, check=True, capture_output=True, text=True).stdout)


def same_render(path, name, lo, hi):
    """(whether the view renders the same from the culled read's mesh as from the whole file's
    mesh, the culled read's mesh's build time and structures' bytes over the whole file's
    mesh built for no view: what a close-up costs to build when it is read culled)."""
    camera = view(name, lo, hi)
    meshes, tf, costs = [], None, []
    for views in (None, [camera]):
        read = cc.read_vtk(str(path), views=views)
        field = read["point_data"]["vorticity"]
        tf = tf or cc.TransferFunction(**semi_transparent_tf(read["points"], field))  # the whole file's range
        arrays = (read["points"], read["connectivity"], read["types"], read["offsets"])
        meshes.append(cc.Mesh(*arrays, point_scalars=field, views=[camera], whole=read["whole"]))
        if views is None:  # the whole mesh as a render with no view culling builds it
            info = cc.Mesh(*arrays, point_scalars=field).info()
        else:
            info = meshes[-1].info()
        costs.append((info["build_s"], sum(info["bytes"].values())))
        read = arrays = field = info = None
    a, b = (cc.render(m, camera, tf, method="eme") for m in meshes)
    same = all(np.array_equal(x, y) for x, y in [(a.rgba, b.rgba), (a.depth, b.depth), (a.cells, b.cells)])
    (whole_s, whole_bytes), (culled_s, culled_bytes) = costs
    return same, culled_s / whole_s, culled_bytes / whole_bytes


PEAKS = {
    "whole": "",
    "keeps nothing": "looking away",
    "keeps everything": "top, the whole plan",
    "close-up": "perspective close-up",
}


def peaks(path, lo, hi, repeat):
    """The median peak (MiB) and read time (s) of `repeat` reads for each case of `PEAKS`."""
    print("| read | cells | peak MiB | read s |")
    print("|---|---:|---:|---:|")
    for case, name in PEAKS.items():
        runs = [measure(path, name, lo, hi) for _ in range(repeat)]
        peak = statistics.median(r["peak"] for r in runs) / 2**20
        print(f"| {case} | {runs[0]['cells']:,} | {peak:.0f} | {statistics.median(r['s'] for r in runs):.2f} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--side", type=int, default=127)
    parser.add_argument("--compressor", choices=["none", "zlib"], default="none")
    parser.add_argument("--float32", action="store_true", help="Float32 points and field, Int32 connectivity")
    parser.add_argument(
        "--dir", default=tempfile.gettempdir(), help="where the generated .vtu goes (not the repository)"
    )
    parser.add_argument("--legacy", action="store_true", help="a legacy binary .vtk, not a .vtu")
    parser.add_argument("--peaks", type=int, default=0, help="only the peaks, of so many reads each (medians)")
    parser.add_argument("--file", help="the generated file's path, kept (read if it is there)")
    parser.add_argument("--child", nargs=2, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        name, lo, hi = json.loads(args.child[1])
        return child(args.child[0], name, lo, hi)
    with tempfile.TemporaryDirectory(dir=args.dir) as folder:
        path, lo, hi = write_grid(
            args.side, args.compressor, folder, float32=args.float32, legacy=args.legacy, path=args.file
        )
        size = path.stat().st_size
        kinds = "Float32, Int32" if args.float32 else "Float64, Int64"
        print(f"{path.name}: {size / 2**20:.0f} MiB ({args.compressor}, {kinds})")
        if args.peaks:
            return peaks(path, lo, hi, args.peaks)
        print(
            "| read | cells | peak MiB | peak ratio | read s | time ratio | build time ratio | bytes ratio | images |"
        )
        print("|---|---:|---:|---:|---:|---:|---:|---:|---|")
        base = measure(path, None, lo, hi)
        print(f"| nothing (the interpreter) | | {base['peak'] / 2**20:.0f} | | | | | | |")
        whole = measure(path, "", lo, hi)
        print(f"| whole | {whole['cells']:,} | {whole['peak'] / 2**20:.0f} | 1 | {whole['s']:.2f} | 1 | 1 | 1 | |")
        for name in VIEWS:
            culled = measure(path, name, lo, hi)
            if culled["cells"] == 0:  # no mesh to build or render
                print(
                    f"| {name} | 0 | {culled['peak'] / 2**20:.0f} | {culled['peak'] / whole['peak']:.3f} | "
                    f"{culled['s']:.2f} | {culled['s'] / whole['s']:.3f} | | | |"
                )
                continue
            same, build, size = same_render(path, name, lo, hi)
            print(
                f"| {name} | {culled['cells']:,} | {culled['peak'] / 2**20:.0f} | "
                f"{culled['peak'] / whole['peak']:.3f} | {culled['s']:.2f} | {culled['s'] / whole['s']:.3f} | "
                f"{build:.3f} | {size:.3f} | {'bit-identical' if same else 'DIFFER'} |"
            )


if __name__ == "__main__":
    main()
