"""Render time whatever the density, the logarithmic range and where the camera is (issue
32): a first render (the pre-integration table built with it, as on the first F12) at
192×108, one thread, CPU time, median of `repeat`, under each integration rule:

* `density`: the room fire (10,462 hexahedra, temperature), relative density (optical
  depth across the bounding box's diagonal) 10^0 to 10^9;
* `log`: the fire's mixture fraction (0 .. 0.52, its smallest positive value 8e-45) on a
  logarithmic scale over 1 to 44 decades below its top (44: the automatic range), against
  the same field on a linear scale;
* `camera`: the disk (disk_out_ref.vtu, 7,472 curved hexahedra, temperature) seen from
  outside and from inside, and the time per cell step of each (a camera inside covers
  every pixel and crosses more cells: the cost of the same work is the time per step).

With a baseline core (`baseline_commit`, built by core_targets_bench.build_core, or
`baseline_site`, a folder holding one), the same cases run on it beside this one; a
baseline case slower than CUTOFF_S stops that rule's sweep there (the later, denser ones
would only be slower).

    .venv/bin/python -m bench.density_bench [--baseline-site DIR] [--repeat 3]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from bench.measure import run_isolated
from bench.scene import oblique_camera
from fixtures.data import data_dir

WIDTH, HEIGHT = 192, 108
DENSITIES = tuple(10.0**k for k in range(10))
DECADES = (1, 4, 11, 22, 44)
CUTOFF_S = 10.0
INTEGRATIONS = ("average", "preintegrated", "exact")


def ramp(entries=256):
    """The add-on's table size; red rises, blue falls, green peaks mid-way, opacity rises."""
    t = np.linspace(0.0, 1.0, entries)
    return np.column_stack([t, 0.2 + 0.6 * (1.0 - np.abs(2.0 * t - 1.0)), 1.0 - t, 0.05 + 0.95 * t])


def _camera(cc, volume, eye=None, target=None):
    """The benchmark's oblique view at 192×108, or one from `eye` towards `target`."""
    view = oblique_camera(volume.points, WIDTH)
    if eye is not None:
        back = np.subtract(eye, target) / np.linalg.norm(np.subtract(eye, target))
        right = np.cross(-back, [0.0, 0.0, 1.0])
        right /= np.linalg.norm(right)
        view["cam_to_world"][:3, :] = np.column_stack([right, np.cross(back, right), back, eye])
    left, right_edge, bottom, top = view["frame"]
    aspect = HEIGHT / WIDTH
    return cc.Camera(**dict(view, height=HEIGHT, frame=(left, right_edge, bottom * aspect, top * aspect)))


def _time(cc, mesh, camera, tf_args, integration, repeat) -> dict:
    """Median CPU time of a first render (a new TransferFunction each time), and its cell steps."""
    times = []
    for _ in range(repeat):
        tf = cc.TransferFunction(**tf_args)
        start = time.process_time()
        result = cc.render(mesh, camera, tf, integration=integration, threads=1)
        times.append(time.process_time() - start)
        if times[-1] > CUTOFF_S:
            break
    return dict(seconds=statistics.median(times), cell_steps=int(result.stats["cell_steps"]))


def measure(data: str, repeat: int, cutoff: bool) -> dict:
    """Every case on the imported core; runs in a child process. `cutoff`: stop a rule's
    density sweep after a case slower than CUTOFF_S."""
    import cellcast_core as cc

    from volume_data import read_volume

    rows = []
    fire = read_volume(Path(data) / "real" / "fire_ug.vtu")
    diagonal = float(np.linalg.norm(fire.points.max(axis=0) - fire.points.min(axis=0)))
    camera = _camera(cc, fire)
    mesh = cc.Mesh(**fire.core_mesh_args("t"))
    t = fire.field("t")[0]
    for integration in INTEGRATIONS:
        for density in DENSITIES:
            tf_args = dict(table=ramp(), scalar_range=(float(t.min()), float(t.max())), density=density / diagonal)
            rows.append(
                dict(
                    part="density",
                    integration=integration,
                    density=density,
                    **_time(cc, mesh, camera, tf_args, integration, repeat),
                )
            )
            if cutoff and rows[-1]["seconds"] > CUTOFF_S:
                break
    mesh = cc.Mesh(**fire.core_mesh_args("mfrac"))
    m = fire.field("mfrac")[0]
    top = float(m.max())
    for integration in INTEGRATIONS:
        scales = [("linear", 0, (float(m.min()), top))] + [("log", d, (top * 10.0**-d, top)) for d in DECADES]
        for scale, decades, scalar_range in scales:
            tf_args = dict(table=ramp(), scalar_range=scalar_range, density=10.0 / diagonal, scale=scale)
            rows.append(
                dict(
                    part="log",
                    integration=integration,
                    scale=scale,
                    decades=decades,
                    **_time(cc, mesh, camera, tf_args, integration, repeat),
                )
            )
    disk = read_volume(Path(data) / "real" / "disk_out_ref.vtu")
    mesh = cc.Mesh(**disk.core_mesh_args("Temp"))
    temp = disk.field("Temp")[0]
    diagonal = float(np.linalg.norm(disk.points.max(axis=0) - disk.points.min(axis=0)))
    cameras = {"outside": _camera(cc, disk), "inside": _camera(cc, disk, eye=(3.0, 0.5, 2.0), target=(-3.0, 0.0, 0.0))}
    for integration in INTEGRATIONS:
        for where, camera in cameras.items():
            tf_args = dict(table=ramp(), scalar_range=(float(temp.min()), float(temp.max())), density=2.0 / diagonal)
            rows.append(
                dict(
                    part="camera",
                    integration=integration,
                    camera=where,
                    **_time(cc, mesh, camera, tf_args, integration, repeat),
                )
            )
    return dict(rows=rows)


def run(data=None, repeat=3, baseline_commit=None, baseline_site=None) -> dict:
    """This core's cases, and the baseline's beside them when one is given."""
    data = str(data or data_dir())
    out = dict(
        size=[WIDTH, HEIGHT],
        repeat=repeat,
        threads=1,
        clock="cpu",
        current=run_isolated(measure, data=data, repeat=repeat, cutoff=False),
    )
    if baseline_commit and not baseline_site:
        from bench.core_targets_bench import build_core

        baseline_site = str(build_core(Path(tempfile.mkdtemp(prefix="density-baseline-")), baseline_commit))
    if baseline_site:
        out["baseline"] = dict(
            commit=baseline_commit,
            site=baseline_site,
            **run_isolated(measure, core_site=baseline_site, data=data, repeat=repeat, cutoff=True),
        )
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--baseline-site", help="a folder holding another build of cellcast_core to measure beside")
    parser.add_argument("--baseline-commit", help="build the core of this commit and measure it beside")
    parser.add_argument("--json", type=Path, help="write the results here")
    args = parser.parse_args(argv)
    results = run(repeat=args.repeat, baseline_commit=args.baseline_commit, baseline_site=args.baseline_site)
    text = json.dumps(results, indent=1)
    if args.json:
        args.json.write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
