"""Time and memory of ME-Raycast and EME-Raycast on the paper's datasets (section 4.3).

For every dataset x method x image size this renders the oblique view of bench/scene.py
and records the core's own statistics (build and render time, cell steps, bytes per data
structure, failed pixels, degenerate events) and the process's peak RSS.

Each case runs in a fresh child process so that its peak RSS (getrusage) is its own and
not that of the largest case before it, and each repetition builds a fresh `Mesh`: ME
creates Faces_VEC on demand while rendering (section 3.1), so a mesh rendered before
would start with the faces of the earlier image and make its time and bytes look smaller.

    .venv/bin/python bench/paper_bench.py --quick
    .venv/bin/python bench/paper_bench.py --repeat 3 --out bench/results.json
    .venv/bin/python bench/report.py bench/results.json
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from paper_datasets import DATASETS, missing_files  # noqa: E402  (bench/ is the script's folder)
from scene import oblique_camera, semi_transparent_tf  # noqa: E402

METHODS = ("me", "eme")  # the default; the core's baselines can be asked for by name
ALL_METHODS = METHODS + ("bunyk", "zsweep")
SIZES = (128, 256, 512, 1024)
QUICK_DATASETS = ("bluntfin", "combustion")
QUICK_SIZES = (128, 256)


def default_data_dir() -> Path:
    return Path(os.environ.get("CELLCAST_DATA", REPO.parent / "shared" / "data"))


def rss_mb_now() -> float:
    with open("/proc/self/statm") as statm:
        return int(statm.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def core_build_id() -> str:
    """Short hash of the installed core's extension module: a rebuild mid-run shows up."""
    import cellcast_core

    digest = hashlib.sha256()
    for library in sorted(Path(cellcast_core.__file__).parent.glob("*.so")):
        digest.update(library.read_bytes())
    return digest.hexdigest()[:12]


def run_case(dataset: str, method: str, size: int, repeat: int, threads: int, data_dir: Path) -> dict:
    """One dataset x method x size, `repeat` times, each with a fresh Mesh; runs in the child."""
    import cellcast_core

    build = core_build_id()  # of the module just imported, before anything can replace it
    spec = DATASETS[dataset]
    volume = spec.load(data_dir)
    mesh_args = volume.core_mesh_args(spec.field)
    scalars = volume.field(spec.field)[0]
    camera = cellcast_core.Camera(**oblique_camera(volume.points, size))
    tf = cellcast_core.TransferFunction(**semi_transparent_tf(volume.points, scalars))
    rss_loaded = rss_mb_now()

    runs = []
    for _ in range(repeat):
        start = time.perf_counter()
        # Structured grids collapse rows of points (Blunt Fin: 77 flat tets, all in Table 1).
        mesh = cellcast_core.Mesh(**mesh_args, flat_cells="keep")
        mesh_s = time.perf_counter() - start
        start = time.perf_counter()
        result = cellcast_core.render(mesh, camera, tf, method=method, threads=threads)
        wall_s = time.perf_counter() - start
        runs.append(dict(mesh_s=mesh_s, wall_s=wall_s, stats=result.stats, info=mesh.info()))
        del mesh, result

    stats = [run["stats"] for run in runs]
    render_s = [s["render_s"] for s in stats]
    first = stats[0]
    return dict(
        dataset=dataset,
        title=spec.title,
        method=method,
        size=size,
        repeat=repeat,
        threads=first["threads"],
        vertices=runs[0]["info"]["vertices"],
        cells=runs[0]["info"]["cells"],
        flat_cells=runs[0]["info"]["flat_cells"],
        mesh_s=statistics.median(run["mesh_s"] for run in runs),
        build_s=statistics.median(s["build_s"] for s in stats),
        render_s=dict(median=statistics.median(render_s), min=min(render_s), max=max(render_s)),
        wall_s=statistics.median(run["wall_s"] for run in runs),
        rays=first["rays"],
        cell_steps=first["cell_steps"],
        cell_steps_per_s=first["cell_steps"] / statistics.median(render_s),
        bytes=first["bytes"],
        bytes_total=first["bytes_total"],
        faces_created=first.get("faces_created"),
        failed_pixels=first["failed_pixels"],
        degenerate_events=first["degenerate_events"],
        rss_after_load_mb=rss_loaded,
        load_average_1min=os.getloadavg()[0],
        core_build=build,
        peak_rss_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    )


def machine_info(threads: int) -> dict:
    cpu = next(
        (line.split(":", 1)[1].strip() for line in open("/proc/cpuinfo") if line.startswith("model name")),
        platform.processor() or "unknown",
    )

    def git(*args) -> str | None:
        try:
            return subprocess.run(["git", *args], cwd=REPO, capture_output=True, text=True, check=True).stdout.strip()
        except (OSError, subprocess.CalledProcessError):
            return None

    import cellcast_core
    import numpy

    return dict(
        cpu=cpu,
        cores=os.cpu_count(),
        cores_available=len(os.sched_getaffinity(0)),
        threads_requested=threads,
        memory_gb=round(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30, 1),
        os=platform.platform(),
        python=platform.python_version(),
        numpy=numpy.__version__,
        cellcast_core=getattr(cellcast_core, "__version__", None),
        core_build=core_build_id(),
        git_commit=git("rev-parse", "HEAD"),
        git_dirty=bool(git("status", "--porcelain")),
        date=time.strftime("%Y-%m-%d %H:%M:%S %z"),
        load_average_start=os.getloadavg(),  # other work on the machine skews the times
    )


def parse_args(argv=None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--datasets", nargs="+", choices=list(DATASETS), default=list(DATASETS))
    parser.add_argument("--methods", nargs="+", choices=ALL_METHODS, default=list(METHODS))
    parser.add_argument("--sizes", nargs="+", type=int, default=list(SIZES))
    parser.add_argument("--repeat", type=int, default=1, help="renders per case; times are the median")
    parser.add_argument("--quick", action="store_true", help=f"sizes {QUICK_SIZES} on {', '.join(QUICK_DATASETS)}")
    parser.add_argument("--threads", type=int, default=0, help="render threads, 0 = all cores")
    parser.add_argument("--data", type=Path, default=default_data_dir(), help="the shared data folder")
    parser.add_argument("--out", type=Path, default=REPO / "bench" / "results.json")
    parser.add_argument("--case", nargs=3, metavar=("DATASET", "METHOD", "SIZE"), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.quick:
        args.datasets, args.sizes = list(QUICK_DATASETS), list(QUICK_SIZES)
    return args


def main(argv=None) -> int:
    args = parse_args(argv)
    if args.case:  # child process: one case, result as JSON on stdout
        dataset, method, size = args.case
        try:
            case = run_case(dataset, method, int(size), args.repeat, args.threads, args.data)
        except ValueError as exc:  # the core refused the mesh or the view: a result, not a crash
            case = dict(dataset=dataset, title=DATASETS[dataset].title, method=method, size=int(size), error=str(exc))
        print(json.dumps(case))
        return 0

    try:
        import cellcast_core  # noqa: F401  (fail here, not in every child)
    except ImportError as exc:
        print(f"paper_bench: cellcast_core cannot be imported ({exc}); build and install the core first", file=sys.stderr)
        return 1
    skipped = {}
    for name in args.datasets:
        missing = missing_files(name, args.data)
        if missing:
            skipped[name] = f"missing {', '.join(str(m) for m in missing)}"
            print(f"paper_bench: skipping {name}: {skipped[name]} (use --data or CELLCAST_DATA)", file=sys.stderr)
    datasets = [name for name in args.datasets if name not in skipped]
    if not datasets:
        print("paper_bench: no dataset available; nothing benchmarked (skipped)", file=sys.stderr)
        return 0

    command = "bench/paper_bench.py " + " ".join(argv if argv is not None else sys.argv[1:])
    results = dict(machine=machine_info(args.threads), command=command.strip(), skipped=skipped, cases=[])
    for dataset in datasets:
        for size in args.sizes:
            for method in args.methods:
                child = [sys.executable, __file__, "--case", dataset, method, str(size),
                         "--repeat", str(args.repeat), "--threads", str(args.threads), "--data", str(args.data)]  # fmt: skip
                done = subprocess.run(child, capture_output=True, text=True)
                if done.returncode != 0:
                    print(done.stderr, file=sys.stderr)
                    raise SystemExit(f"paper_bench: case {dataset} {method} {size} failed")
                case = json.loads(done.stdout.strip().splitlines()[-1])
                results["cases"].append(case)
                args.out.write_text(json.dumps(results, indent=1))  # partial results survive an interrupt
                if "error" in case:
                    print(f"{dataset:10s} {method:3s} {size:4d}^2  ERROR {case['error']}", flush=True)
                    continue
                print(
                    f"{dataset:10s} {method:3s} {size:4d}^2  render {case['render_s']['median']:8.3f} s"
                    f"  build {case['build_s']:6.3f} s  {case['bytes_total'] / 2**20:8.1f} MB"
                    f"  failed {case['failed_pixels']}  peak RSS {case['peak_rss_mb']:.0f} MB",
                    flush=True,
                )
    results["machine"]["load_average_end"] = os.getloadavg()
    builds = {case["core_build"] for case in results["cases"] if "core_build" in case}
    if len(builds) > 1:
        print(f"paper_bench: WARNING: the core was rebuilt during the run (builds {sorted(builds)})", file=sys.stderr)
    args.out.write_text(json.dumps(results, indent=1))
    print(f"paper_bench: wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
