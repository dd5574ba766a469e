"""Several builds of the core timed side by side in one process: each build's extension
loaded under its own module object, the same grid, camera and transfer function rendered
by each in turn, round after round (interleaved, so that a shared machine's load falls
on all of them alike), at each thread count; per build, the median and fastest render
time, the 1 -> N speed-up of the medians, and a digest of the image (colour, depth and
cells: equal digests, bit-identical images).

Each build is a folder holding `cellcast_core/` (the `site` of `core_targets_bench.build_core`,
or `native/target/release/libcellcast_core.so` copied to `cellcast_core/cellcast_core.abi3.so`):

    .venv/bin/python -m bench.cores_side_by_side /tmp/before /tmp/after --datasets combustion bluntfin --size 256 --threads 1 2
    .venv/bin/python -m bench.cores_side_by_side /tmp/before /tmp/after --datasets cube-40 cube-130 cube-273 --size 128 --threads 1
"""

from __future__ import annotations

import argparse
import hashlib
import importlib.machinery
import importlib.util
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np


def load_core(folder: Path):
    """The extension in `folder`/cellcast_core as a module object of its own (the module's
    name stays `cellcast_core`, which its init function needs; sys.modules keeps none)."""
    path = next((folder / "cellcast_core").glob("cellcast_core*.so"))
    loader = importlib.machinery.ExtensionFileLoader("cellcast_core", str(path))
    module = importlib.util.module_from_spec(
        importlib.util.spec_from_file_location("cellcast_core", path, loader=loader)
    )
    loader.exec_module(module)
    sys.modules.pop("cellcast_core", None)
    return module


def digest(result) -> str:
    arrays = (np.asarray(result.rgba), np.asarray(result.depth), np.asarray(result.cells))
    return hashlib.sha1(b"".join(a.tobytes() for a in arrays)).hexdigest()[:12]


def inputs(dataset: str, size: int) -> tuple[dict, dict, dict]:
    """(Mesh's arguments, the camera's, the transfer function's) of a benchmark dataset, or
    of "cube-N": core_targets_bench's sheared cube of N points a side (5 (N-1)^3 tetrahedra:
    cube-130 about 10^7, cube-273 about 10^8, meshes far past the caches), or "cellcube-N":
    that cube with a field one a cell (each tetrahedron its vertices' mean)."""
    from bench import core_targets_bench
    from bench.scene import oblique_camera, semi_transparent_tf
    from fixtures.data import data_dir

    kind, _, side = dataset.partition("-")
    if kind in ("cube", "cellcube"):
        points, tets, scalars = core_targets_bench._cube_tets(int(side))
        field = dict(point_scalars=scalars) if kind == "cube" else dict(cell_scalars=scalars[tets].mean(axis=1))
        mesh = dict(points=points, cells=tets, **field)
        return mesh, oblique_camera(points, size), semi_transparent_tf(points, scalars)
    volume, spec, view, tf_args = core_targets_bench._scene(dataset, size, str(data_dir()))
    return volume.core_mesh_args(spec.field), view, tf_args


def render_time(scene: tuple, method: str, threads: int, cpu_time: bool) -> float:
    """The render's own time (its `render_s`), or with `cpu_time` the CPU time of the process
    over the render: the other work of a shared machine stretches the first, not the second
    (it counts every thread's time, the render's setup included)."""
    core, mesh, camera, tf = scene
    if not cpu_time:
        return core.render(mesh, camera, tf, method=method, threads=threads).stats["render_s"]
    start = time.process_time()
    core.render(mesh, camera, tf, method=method, threads=threads)
    return time.process_time() - start


def measure(
    cores: dict, dataset: str, size: int, threads: list[int], rounds: int, method: str, cpu_time: bool = False
) -> dict:
    mesh_args, view, tf_args = inputs(dataset, size)
    scenes = {}
    for name, core in cores.items():
        mesh = core.Mesh(**mesh_args, flat_cells="keep")
        camera, tf = core.Camera(**view), core.TransferFunction(**tf_args)
        first = core.render(mesh, camera, tf, method=method, threads=threads[-1])  # warm: the table, the structures
        scenes[name] = (core, mesh, camera, tf, digest(first), first.stats["cell_steps"])
    times = {(name, t): [] for name in cores for t in threads}
    for _ in range(rounds):
        for t in threads:
            for name, scene in scenes.items():
                times[name, t].append(render_time(scene[:4], method, t, cpu_time))
    out = dict(dataset=dataset, size=size, method=method, rounds=rounds, clock="cpu" if cpu_time else "render_s")
    for name in cores:
        median = {t: statistics.median(times[name, t]) for t in threads}
        steps = scenes[name][5]  # the same at any thread count: the image's rays, marched once each
        out[name] = dict(
            image=scenes[name][4],
            cell_steps=steps,
            median_s=median,
            fastest_s={t: min(times[name, t]) for t in threads},
            speedup=median[threads[0]] / median[threads[-1]],
            # ns a cell step on each thread: the render's time times its threads (CPU time: all
            # of theirs already) over its steps
            ns_a_step={t: median[t] * (1 if cpu_time else t) / steps * 1e9 for t in threads},
        )
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("cores", nargs="+", type=Path, help="folders holding cellcast_core/, the first the baseline")
    parser.add_argument(
        "--datasets",
        nargs="+",
        default=["combustion", "bluntfin", "oxygen"],
        help="benchmark datasets, or cube-N, cellcube-N",
    )
    parser.add_argument("--size", type=int, default=256)
    parser.add_argument("--threads", nargs="+", type=int, default=[1, 2])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--method", default="eme")
    parser.add_argument("--cpu-time", action="store_true", help="time renders by the process's CPU time")
    args = parser.parse_args(argv)
    cores = {str(folder): load_core(folder) for folder in args.cores}
    sys.modules["cellcast_core"] = next(iter(cores.values()))  # what bench's modules import
    for dataset in args.datasets:
        print(
            json.dumps(measure(cores, dataset, args.size, args.threads, args.rounds, args.method, args.cpu_time)),
            flush=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
