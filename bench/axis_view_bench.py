"""Time of exact axis views of structured hexahedral grids against oblique views of the
same grid at the same image size (issue 13): seen along a grid axis, every side face of
every cell is edge-on to the rays, and rays run inside face planes, along edges and
through the split diagonals of quads, the degenerate cases of section 3.3. The target:
EME takes at most 1.5x its oblique time on an axis view.

Each grid (uniform and graded rectilinear, n^3 hexahedra kept as hexahedra, a smooth
field, a semi-transparent ramp) is rendered in these views, all `size` x `size` pixels,
opacity threshold 1 (every ray crosses the whole grid):

* `axis{a} ortho`: orthographic along axis a, framing the grid, pixel centres off the
  lattice lines (every ray still runs parallel to four side faces of each cell);
* `axis{a} ortho on lattice`: the same with a pixel centre on every lattice line of the
  uniform grid (a row and a column of rays per line lie in face planes or on edges; on
  the graded grid the lines fall between them);
* `axis{a} persp`: perspective from the lattice point on the grid's axis, the centre row
  and column of rays in face planes;
* `oblique ortho` / `oblique persp`: the grid from an oblique direction, framed alike.

Every render of a case runs in one process, views interleaved repeat by repeat, and the
table gives medians of `repeat` renders: seconds, the ratio to the oblique view of the
same projection (and per cell step), the ratio to ZSweep's time on the same view, cell
steps, degenerate events (docs/CORE_API.md), failed pixels. ZSweep, which has no degenerate
handling, shows what a view's geometry alone costs: an axis view crosses more cells than the
oblique one framed alike.

    .venv/bin/python -m bench.axis_view_bench [--quick] [--n 30] [--size 256 512] [--repeat 5] [--threads 1 --clock cpu]
    [--interpolation faces]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import cellcast_core as cc
import numpy as np

from bench.measure import machine_info, run_isolated
from fixtures import meshgen
from fixtures import stress_meshes as sm
from fixtures.cameras import axis_view, look_at
from fixtures.methods import CAPABILITIES

METHODS = ("eme", "zsweep")
GRIDS = ("uniform", "graded")
OBLIQUE = np.array([1.0, 0.7, 0.45])
TARGET = 1.5  # axis / oblique, EME


def graded_axis(n: int) -> np.ndarray:
    """n cells over [0, n], each 1.15 times the one before."""
    widths = 1.15 ** np.arange(n)
    return np.concatenate([[0.0], np.cumsum(widths)]) * n / widths.sum()


def grid_arrays(kind: str, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(points, hexahedra, field) of an n^3 structured grid over [0, n]^3."""
    points, cells, _ = meshgen.hexahedra(n)
    if kind == "graded":
        r = graded_axis(n)
        points = sm.rectilinear_points(r, r[::-1][0] - r[::-1], r)  # graded up along x and z, down along y
    c = points / n
    field = np.sin(3.0 * c[:, 0]) * np.cos(2.0 * c[:, 1]) + c[:, 2]
    return points, cells, field


def ramp() -> cc.TransferFunction:
    """A 16-entry ramp over the field's range [-1, 2], thin enough to see through the grid."""
    table = np.column_stack(
        [np.linspace(0, 1, 16), np.linspace(1, 0, 16), np.full(16, 0.3), np.linspace(0.01, 0.12, 16)]
    )
    return cc.TransferFunction(table, (-1.0, 2.0))


def views(n: int, size: int, points: np.ndarray | None = None) -> dict[str, tuple]:
    """(cam_to_world, projection, width, height, frame) of every view of the n^3 grid over
    [0, n]^3 (`points`: its lattice, for the perspective eye; the uniform one if None)."""
    out = {}
    lattice = [np.arange(n + 1.0)] * 3 if points is None else [np.unique(points[:, a]) for a in range(3)]
    centre = np.full(3, n / 2.0)
    step = (n + 2.0) / size  # the grid and a unit of margin on each side
    for axis in range(3):
        # Camera X and Y are world axes through the origin: frame coordinates are world ones.
        cam = axis_view(axis, 1.0, 2.0 * n, np.zeros(3))
        off = -1.0 + step / 6.0  # centre k at -1 + (k + 2/3) step: on no lattice line when step is 1/2^m
        out[f"axis{axis} ortho"] = (cam, "orthographic", size, size, (off, off + size * step) * 2)
        on = -1.0 - 0.5 * step  # centre k at -1 + k step: on a line wherever k step is whole
        out[f"axis{axis} ortho on lattice"] = (cam, "orthographic", size, size, (on, on + size * step) * 2)
        # Perspective from a lattice point on the grid's axis, far enough for the near face
        # and a unit around it to fill the frame; pixel directions on multiples of a power
        # of two, the centre row and column exactly in face planes.
        pixel = 2.0 ** np.floor(np.log2(0.5 / size))
        half = size * pixel / 2.0
        eye = np.array([c[np.argmin(np.abs(c - n / 2.0))] for c in lattice])  # the lattice point nearest the middle
        eye[axis] = 0.0
        cam = axis_view(axis, 1.0, n + np.ceil((n / 2.0 + 1.0) / half), eye)
        lo = -(size // 2) * pixel - 0.5 * pixel
        out[f"axis{axis} persp"] = (cam, "perspective", size, size, (lo, lo + size * pixel) * 2)
    # Oblique: the grid's corners framed as tightly as in the axis views (the same margin).
    d = OBLIQUE / np.linalg.norm(OBLIQUE)
    corners = np.array(np.meshgrid(*[[0.0, float(n)]] * 3)).reshape(3, -1).T
    margin = (n + 2.0) / n
    for projection, distance in (("orthographic", 2.0 * n), ("perspective", n / 2.0 + np.ceil((n / 2.0 + 1.0) / half))):
        cam = look_at(centre + distance * d, centre)
        local = (corners - cam[:3, 3]) @ cam[:3, :3]  # camera coordinates
        if projection == "perspective":
            local = local[:, :2] / -local[:, 2:]
        half = margin * np.abs(local[:, :2]).max()
        out[f"oblique {projection[:5]}"] = (cam, projection, size, size, (-half, half) * 2)
    return out


def reference_view(name: str) -> str:
    return "oblique persp" if name.endswith("persp") else "oblique ortho"


def measure(
    kind: str,
    n: int,
    size: int,
    repeat: int,
    methods: list[str],
    threads: int,
    clock: str = "wall",
    interpolation: str | None = None,
) -> dict:
    """Every view of one grid at one size with each method, repeats interleaved (a slow
    spell of the machine then hits every view alike); runs in a child process."""
    points, cells, field = grid_arrays(kind, n)
    mesh = cc.Mesh(points, cells, point_scalars=field)
    tf = ramp()
    cameras = {name: cc.Camera(*view) for name, view in views(n, size, points).items()}
    times = {(m, v): [] for m in methods for v in cameras}
    stats = {}
    for _ in range(repeat):
        for method in methods:
            for name, camera in cameras.items():
                cpu = time.process_time()
                # Each method's default for an interpolation it does not take (ZSweep: the faces' only).
                how = (
                    dict(interpolation=interpolation) if interpolation in CAPABILITIES[method]["interpolations"] else {}
                )
                result = cc.render(mesh, camera, tf, method=method, threads=threads, opacity_threshold=1.0, **how)
                cpu = time.process_time() - cpu
                times[method, name].append(cpu if clock == "cpu" else result.stats["render_s"])
                stats[method, name] = dict(
                    cell_steps=result.stats["cell_steps"],
                    degenerate_events=result.stats["degenerate_events"],
                    failed_pixels=result.stats["failed_pixels"],
                    alpha=float(result.rgba[..., 3].mean()),
                )
    rows = []
    zsweep = {name: statistics.median(times["zsweep", name]) for name in cameras} if "zsweep" in methods else {}
    for method in methods:
        for name in cameras:
            median = statistics.median(times[method, name])
            ref = reference_view(name)
            base = statistics.median(times[method, ref])
            per_step = (median / stats[method, name]["cell_steps"]) / (base / stats[method, ref]["cell_steps"])
            rows.append(
                dict(
                    grid=kind,
                    n=n,
                    size=size,
                    method=method,
                    view=name,
                    time_s=median,
                    times=times[method, name],
                    vs_oblique=median / base,
                    vs_oblique_per_step=per_step,
                    vs_zsweep=median / zsweep[name] if zsweep else None,
                    **stats[method, name],
                )
            )
    return dict(rows=rows)


def print_rows(rows: list[dict]) -> None:
    for r in rows:
        zsweep = f", x{r['vs_zsweep']:5.2f} of ZSweep's" if r.get("vs_zsweep") and r["method"] != "zsweep" else ""
        print(
            f"axis-views {r['grid']:7s} {r['n']}^3 {r['size']:4d}^2 {r['method']:6s} {r['view']:24s} {r['time_s']:7.3f} s "
            f"x{r['vs_oblique']:5.2f} of oblique (x{r['vs_oblique_per_step']:5.2f} per step{zsweep})  steps {r['cell_steps']:9d}  "
            f"degenerate {r['degenerate_events']:7d}  failed {r['failed_pixels']}",
            flush=True,
        )


def worst(rows: list[dict], method: str = "eme") -> float | None:
    """The largest axis/oblique ratio of `method`."""
    ratios = [r["vs_oblique"] for r in rows if r["method"] == method and not r["view"].startswith("oblique")]
    return max(ratios, default=None)


def run(
    grids=GRIDS,
    n: int = 30,
    sizes=(256, 512),
    repeat: int = 5,
    methods=METHODS,
    threads: int = 0,
    clock: str = "wall",
    interpolation: str | None = None,
) -> dict:
    rows = []
    for size in sizes:
        for kind in grids:
            done = run_isolated(
                measure,
                kind=kind,
                n=n,
                size=size,
                repeat=repeat,
                methods=list(methods),
                threads=threads,
                clock=clock,
                interpolation=interpolation,
            )
            if "error" in done:
                print(f"axis-views {kind} {size}: ERROR {done['error']}", flush=True)
                continue
            print_rows(done["rows"])
            rows += done["rows"]
    ratio = worst(rows)
    if ratio is not None:
        print(f"axis-views: EME's worst axis/oblique ratio {ratio:.2f} (target <= {TARGET})", flush=True)
    return dict(
        n=n,
        sizes=list(sizes),
        repeat=repeat,
        threads=threads,
        clock=clock,
        interpolation=interpolation,
        target=TARGET,
        worst_eme_ratio=ratio,
        rows=rows,
    )


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="a 14^3 grid at 128^2, 3 repeats")
    parser.add_argument("--n", type=int, default=30, help="cells along each axis")
    parser.add_argument("--size", type=int, nargs="+", default=[256, 512], help="image sides")
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--threads", type=int, default=0, help="render threads, 0 = all cores")
    parser.add_argument(
        "--clock",
        choices=("wall", "cpu"),
        default="wall",
        help="time a render by its wall clock (stats render_s) or by the process's CPU time, "
        "steadier on a loaded machine (with --threads 1)",
    )
    parser.add_argument(
        "--interpolation",
        choices=("faces", "cell"),
        help="EME's interpolation (default: the core's own default for it); ZSweep takes faces",
    )
    parser.add_argument("--grids", nargs="+", choices=GRIDS, default=list(GRIDS))
    parser.add_argument("--methods", nargs="+", choices=cc.METHODS, default=list(METHODS))
    parser.add_argument("--out", type=Path, default=Path("/tmp/axis_view_bench.json"))
    args = parser.parse_args(argv)
    if args.quick:
        args.n, args.size, args.repeat = 14, [128], 3
    results = run(
        args.grids, args.n, args.size, args.repeat, args.methods, args.threads, args.clock, args.interpolation
    )
    results["machine"] = machine_info(args.threads)
    args.out.write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
