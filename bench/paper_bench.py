"""Time and memory per dataset x method x image size (the paper's section 4.3), ours and VTK's.

For every case this renders the oblique view of bench/scene.py and records the core's own
statistics (build and render time, cell steps, bytes per data structure, failed pixels,
degenerate events) and the peak RSS of the process while it builds and renders; the VTK
peers (methods vtk-raycast and vtk-zsweep, bench/vtk_peer.py) record the same times and
memory, where VTK has them.

Each case runs in a fresh child process (measure.run_isolated) so that its peak RSS is
its own and not that of the largest case before it. Ours builds a `Mesh` once and renders
it `repeat` times, as an application would, except ME, which gets a fresh `Mesh` each
time: it creates Faces_VEC on demand while rendering (section 3.1), so a mesh rendered
before would start with the faces of the earlier image and make its time and bytes look
smaller. VTK builds its structures inside its first render, so its mapper renders once
cold and then `repeat` times warm.

    .venv/bin/python -m bench.paper_bench --quick
    .venv/bin/python -m bench.paper_bench --methods me eme bunyk zsweep vtk-raycast --repeat 3
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import cellcast_core

from bench import vtk_peer
from bench.datasets import DATASETS, PAPER_DATASETS, available
from bench.measure import core_build_id, machine_info, peak_rss_mb, reset_peak_rss, run_isolated, spread
from bench.renderers import ALL_METHODS
from bench.scene import oblique_camera, semi_transparent_tf
from fixtures.data import data_dir

DEFAULT_METHODS = ("me", "eme")  # the paper's two; the baselines and VTK's mappers can be asked for by name
SIZES = (128, 256, 512, 1024)
QUICK_DATASETS = ("bluntfin", "combustion")
QUICK_SIZES = (128, 256)


def run_case(dataset: str, method: str, size: int, repeat: int, threads: int, data_dir: str) -> dict:
    """One dataset x core method x size, `repeat` times, each with a fresh Mesh; runs in
    a child process."""
    build = core_build_id()  # of the module just imported, before anything can replace it
    spec = DATASETS[dataset]
    volume = spec.load(Path(data_dir))
    mesh_args = volume.core_mesh_args(spec.field)
    scalars = volume.field(spec.field)[0]
    try:
        camera = cellcast_core.Camera(**oblique_camera(volume.points, size))
        tf = cellcast_core.TransferFunction(**semi_transparent_tf(volume.points, scalars))
        rss_loaded = reset_peak_rss()
        runs, mesh = [], None
        for _ in range(repeat):
            start = time.perf_counter()
            if mesh is None or method == "me":
                # Structured grids collapse rows of points (Blunt Fin: 77 flat tets, all in Table 1).
                mesh = cellcast_core.Mesh(**mesh_args, flat_cells="keep")
            mesh_s = time.perf_counter() - start
            start = time.perf_counter()
            result = cellcast_core.render(mesh, camera, tf, method=method, threads=threads)
            wall_s = time.perf_counter() - start
            runs.append(dict(mesh_s=mesh_s, wall_s=wall_s, stats=result.stats, info=mesh.info()))
            del result
    except ValueError as exc:  # the core refused the mesh or the view: a result, not a crash
        return dict(dataset=dataset, title=spec.title, method=method, size=size, error=str(exc))

    stats = [run["stats"] for run in runs]
    render_s = spread([s["render_s"] for s in stats])
    first, info = stats[0], runs[0]["info"]
    peak = peak_rss_mb()
    return dict(
        dataset=dataset,
        title=spec.title,
        method=method,
        size=size,
        repeat=repeat,
        threads=first["threads"],
        vertices=info["vertices"],
        cells=info["cells"],
        faces=info["faces"],
        flat_cells=info["flat_cells"],
        mesh_s=runs[0]["mesh_s"],
        build_s=spread([s["build_s"] for s in stats])["median"],
        render_s=render_s,
        wall_s=spread([run["wall_s"] for run in runs])["median"],
        rays=first["rays"],
        cell_steps=first["cell_steps"],
        cell_steps_per_s=first["cell_steps"] / render_s["median"],
        bytes=first["bytes"],
        bytes_total=first["bytes_total"],
        faces_created=first.get("faces_created"),
        failed_pixels=first["failed_pixels"],
        degenerate_events=first["degenerate_events"],
        integration=first.get("integration"),
        rss_after_load_mb=rss_loaded,
        peak_rss_mb=peak,
        render_rss_mb=peak - rss_loaded,
        load_average_1min=os.getloadavg()[0],
        core_build=build,
    )


def measure_case(dataset: str, method: str, size: int, repeat: int, threads: int, data_dir: Path) -> dict:
    """One case in its own process: ours through run_case, VTK's through vtk_peer.run_case."""
    run = vtk_peer.run_case if method in vtk_peer.MAPPERS else run_case
    case = run_isolated(
        run, dataset=dataset, method=method, size=size, repeat=repeat, threads=threads, data_dir=str(data_dir)
    )
    case.setdefault("dataset", dataset)
    case.setdefault("title", DATASETS[dataset].title)
    case.setdefault("method", method)
    case.setdefault("size", size)
    return case


def describe(case: dict) -> str:
    head = f"{case['dataset']:10s} {case['method']:11s} {case['size']:4d}^2"
    if "error" in case:
        return f"{head}  ERROR {case['error']}"
    memory = f"{case['bytes_total'] / 2**20:8.1f} MB" if case["bytes_total"] is not None else "       - MB"
    return (
        f"{head}  render {case['render_s']['median']:8.3f} s  build {case['build_s']:6.3f} s  {memory}"
        f"  failed {case['failed_pixels']}  peak RSS {case['peak_rss_mb']:.0f} MB"
    )


def run_cases(plan, repeat: int, threads: int, data_dir: Path, on_case=None, repeat_caps=None) -> list[dict]:
    """measure_case over `plan`, a list of (dataset, method, size), `repeat` renders each
    (at most repeat_caps[method]); `on_case(cases)` after each, so that partial results
    can be saved."""
    cases = []
    for dataset, method, size in plan:
        times = min(repeat, (repeat_caps or {}).get(method, repeat))
        cases.append(measure_case(dataset, method, size, times, threads, data_dir))
        print(describe(cases[-1]), flush=True)
        if on_case:
            on_case(cases)
    builds = {case["core_build"] for case in cases if "core_build" in case}
    if len(builds) > 1:
        print(f"paper_bench: WARNING: the core was rebuilt during the run (builds {sorted(builds)})", file=sys.stderr)
    return cases


def parse_args(argv=None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--datasets", nargs="+", choices=list(DATASETS), default=list(PAPER_DATASETS))
    parser.add_argument("--methods", nargs="+", choices=ALL_METHODS, default=list(DEFAULT_METHODS))
    parser.add_argument("--sizes", nargs="+", type=int, default=list(SIZES))
    parser.add_argument("--repeat", type=int, default=1, help="renders per case; times are the median")
    parser.add_argument("--quick", action="store_true", help=f"sizes {QUICK_SIZES} on {', '.join(QUICK_DATASETS)}")
    parser.add_argument("--threads", type=int, default=0, help="render threads, 0 = all cores")
    parser.add_argument("--data", type=Path, default=data_dir(), help="the shared data folder")
    parser.add_argument("--out", type=Path, default=Path("/tmp/paper_bench.json"))
    args = parser.parse_args(argv)
    if args.quick:
        args.datasets, args.sizes = list(QUICK_DATASETS), list(QUICK_SIZES)
    return args


def main(argv=None) -> int:
    args = parse_args(argv)
    datasets, skipped = available(args.datasets, args.data)
    for name, why in skipped.items():
        print(f"paper_bench: skipping {name}: {why}", file=sys.stderr)
    command = "python -m bench.paper_bench " + " ".join(argv if argv is not None else sys.argv[1:])
    results = dict(machine=machine_info(args.threads), command=command.strip(), skipped=skipped)
    plan = [(d, m, s) for d in datasets for s in args.sizes for m in args.methods]

    def save(cases):
        args.out.write_text(json.dumps(dict(results, cases=cases), indent=1))

    save(run_cases(plan, args.repeat, args.threads, args.data, save))
    print(f"paper_bench: wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
