"""The core's speed and memory targets (issue #14's table), measured the way that issue
measured them: side by side in one process, the renderers in interleaved rounds, medians.

* `side_by_side`: EME, ME, Bunyk and VTK's ray-cast mapper on one grid, camera and transfer
  function (bench/scene.py), rendered in turn `rounds` times: each one's median render
  time, EME's cell steps per second per thread, and the structures' bytes. Interleaving
  spreads the machine's other load over all of them alike, so their ratios hold where the
  absolute times of a shared machine do not.
* `build_and_bytes`: mesh build time and structure bytes per tetrahedron of generated
  grids (the scaling datasets), the median of `rounds` builds.
* `large_mesh`: a process that makes about 10^8 tetrahedra, builds the mesh and renders
  it once: its peak resident memory against the structures the core reports, and the time
  a cell step takes on each thread. The input arrays are the caller's (points float64,
  cells uint32) and count in the peak, as they would in Blender.
* `addon_path`: the add-on's own path at about 10^8 tetrahedra (bench/input_memory_bench.py:
  a .vtu read by `read_volume` into a `VolumeData`, built into a `Mesh` as
  export/volume_meshes.py builds it), with each core's own volume_data: the path's peak
  resident memory against the mesh's structures.
* `new_transfer_function`: the time from a new TransferFunction to the first pixel (the
  pre-integration table is built on the first render with it and kept in the object, see
  docs/CORE_API.md), linear and logarithmic: a tiny render with a new object minus the
  same render with a warm one.
* `thread_speedup`: EME at 1 and 2 threads, interleaved.
* `profile`: where EME's time goes, by function (valgrind's callgrind on a core built
  with symbols): the top entries by instructions executed in the function itself, and the
  instructions a cell step (the render's over its cell steps).

Each part runs in its own process (measure.run_isolated) so its memory is its own.

    .venv/bin/python -m bench.core_targets_bench --quick
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cellcast_core
import numpy as np

from bench import billion_tets_bench, input_memory_bench, vtk_peer
from bench.datasets import DATASETS
from bench.compare_cores import scales
from bench.measure import REPO, machine_info, peak_rss_mb, reset_peak_rss, run_isolated
from bench.scene import oblique_camera, semi_transparent_tf
from export.transfer_functions import TABLE_SAMPLES
from fixtures.data import data_dir
from volume_object.colormap_data import COLORMAP_DATA
from volume_data.structured import hex_parity, split_hexes_into_five_tets, structured_hexes

OURS = ("eme", "me", "bunyk")
PEER = "vtk-raycast"


def _scene(dataset: str, size: int, data: str):
    spec = DATASETS[dataset]
    volume = spec.load(Path(data))
    scalars = volume.field(spec.field)[0]
    return volume, spec, oblique_camera(volume.points, size), semi_transparent_tf(volume.points, scalars)


def side_by_side(dataset: str, size: int, rounds: int, threads: int, data: str) -> dict:
    """The issue's first four rows and the structure bytes, on one dataset and image size."""
    volume, spec, view, tf_args = _scene(dataset, size, data)
    mesh_args = volume.core_mesh_args(spec.field)
    tf = cellcast_core.TransferFunction(**tf_args)
    camera = cellcast_core.Camera(**view)
    vtk = vtk_peer.import_vtk()
    peer = vtk_peer.Peer(PEER, threads)
    peer.set_data(vtk_peer.unstructured_grid(vtk, **mesh_args), vtk_peer.volume_property(vtk, **tf_args))
    frame = (view["cam_to_world"], view["projection"], size, size, view["frame"])
    peer.render(*frame)  # VTK builds its structures in its first render
    meshes = {m: cellcast_core.Mesh(**mesh_args, flat_cells="keep") for m in OURS}
    for m in OURS:  # warm: the transfer function's table and each method's structures
        cellcast_core.render(meshes[m], camera, tf, method=m, threads=threads)
    times = {m: [] for m in (*OURS, PEER)}
    stats = {}
    for _ in range(rounds):
        for m in OURS:
            if m == "me":  # Faces_VEC is made while rendering (section 3.1): a fresh one each time
                meshes[m] = cellcast_core.Mesh(**mesh_args, flat_cells="keep")
            stats[m] = cellcast_core.render(meshes[m], camera, tf, method=m, threads=threads).stats
            times[m].append(stats[m]["render_s"])
        times[PEER].append(peer.render(*frame)[1])
    median = {m: statistics.median(t) for m, t in times.items()}
    eme = stats["eme"]
    return dict(
        dataset=dataset,
        title=spec.title,
        size=size,
        rounds=rounds,
        threads=eme["threads"],
        cells=int(volume.n_cells),
        render_s=median,
        bytes_total={m: stats[m]["bytes_total"] for m in OURS},
        eme_steps_per_s_per_thread=eme["cell_steps"] / median["eme"] / eme["threads"],
    )


def build_and_bytes(dataset: str, rounds: int) -> dict:
    """Build time and bytes per cell of a generated grid (EME's structures: what a render
    with it adds is the image and the transfer function's table)."""
    spec = DATASETS[dataset]
    volume = spec.load(Path("."))
    mesh_args = volume.core_mesh_args(spec.field)
    builds, info = [], None
    for _ in range(rounds):
        mesh = cellcast_core.Mesh(**mesh_args)
        info = mesh.info()
        builds.append(info["build_s"])
        del mesh
    tf = cellcast_core.TransferFunction(**semi_transparent_tf(volume.points, volume.field(spec.field)[0]))
    camera = cellcast_core.Camera(**oblique_camera(volume.points, 64))
    stats = cellcast_core.render(cellcast_core.Mesh(**mesh_args), camera, tf, method="eme").stats
    return dict(
        dataset=dataset,
        cells=int(volume.n_cells),
        threads=stats["threads"],
        build_s=statistics.median(builds),
        bytes_total=stats["bytes_total"],
        bytes_without_image_and_table=stats["bytes_total"]
        - sum(v for k, v in stats["bytes"].items() if k in ("image", "transfer_function")),
    )


def _cube_tets(side: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points (float64), tetrahedra (uint32) and a point field of a side^3-point grid of a
    gently sheared cube, 5 tetrahedra a hexahedron, made a slab at a time so that the
    largest temporary is one slab's, not the whole grid's int64 cells."""
    dims = (side, side, side)
    g = np.linspace(0.0, 1.0, side)
    z, y, x = np.meshgrid(g, g, g, indexing="ij")
    points = np.column_stack([(x + 0.2 * y).ravel(), (y + 0.1 * z).ravel(), z.ravel()])
    scalars = (np.sin(3.0 * x) * np.cos(2.0 * y) + z).ravel()
    del x, y, z
    hexes, odd = structured_hexes(dims), hex_parity(dims)
    tets = np.empty((5 * len(hexes), 4), dtype=np.uint32)
    slab = (side - 1) ** 2
    for start in range(0, len(hexes), slab):
        tets[5 * start : 5 * (start + slab)] = split_hexes_into_five_tets(
            hexes[start : start + slab], odd[start : start + slab]
        )
    del hexes, odd
    return points, tets, scalars


def large_mesh(side: int, size: int) -> dict:
    """Peak RSS of a process building and rendering (side-1)^3 * 5 tetrahedra."""
    points, tets, scalars = _cube_tets(side)
    rss_inputs = reset_peak_rss()
    mesh = cellcast_core.Mesh(points, tets, point_scalars=scalars, flat_cells="keep")
    tf = cellcast_core.TransferFunction(**semi_transparent_tf(points, scalars))
    stats = cellcast_core.render(mesh, cellcast_core.Camera(**oblique_camera(points, size)), tf, method="eme").stats
    input_bytes = points.nbytes + tets.nbytes + scalars.nbytes
    return dict(
        cells=len(tets),
        build_s=stats["build_s"],
        render_s=stats["render_s"],
        threads=stats["threads"],
        cell_steps=stats["cell_steps"],
        bytes_total=stats["bytes_total"],
        input_bytes=input_bytes,
        rss_inputs_mb=rss_inputs,
        peak_rss_mb=peak_rss_mb(),
    )


def addon_path(tree: str, path: str) -> dict:
    """The add-on's path over `path` with `tree`'s volume_data and the core this process
    imports (input_memory_bench's child, which inherits this process's PYTHONPATH)."""
    return input_memory_bench.measure(tree, path)


def colormap_tf(tf_args: dict) -> dict:
    """`tf_args` with the add-on's table instead: Viridis's stops on its 256 entries
    (export.transfer_functions.TABLE_SAMPLES) under the benchmark's alpha ramp, a bend at
    every stop, as a colour map in Blender has."""
    stops = COLORMAP_DATA["VIRIDIS"][3]
    t = np.linspace(0.0, 1.0, TABLE_SAMPLES)
    rgb = [np.interp(t, [p for p, _ in stops], [c[k] for _, c in stops]) for k in range(3)]
    return dict(tf_args, table=np.column_stack([*rgb, 0.05 + 0.95 * t]))


def _cpu_seconds(render) -> float:
    """The process's CPU time over `render()`: what one thread's work costs, whatever else the
    machine runs (wall clock counts the time the thread waits for a core)."""
    start = time.process_time()
    render()
    return time.process_time() - start


def new_transfer_function(dataset: str, rounds: int, data: str) -> dict:
    """CPU seconds from a new TransferFunction to the first pixel: the median over `rounds` of
    (a one-pixel render with a new object) - (the same with that object, now warm), one
    thread, for the benchmark's table and the add-on's Viridis, each on a linear and a log scale."""
    volume, spec, view, tf_args = _scene(dataset, 64, data)
    mesh = cellcast_core.Mesh(**volume.core_mesh_args(spec.field), flat_cells="keep")
    camera = cellcast_core.Camera(**view, region=(32, 32, 33, 33))
    cases = {
        f"{table} {scale}": make(args)
        for scale, args in scales(tf_args).items()
        for table, make in (("benchmark", dict), ("viridis", colormap_tf))
    }
    out = {}
    for label, args in cases.items():
        seconds = []
        for _ in range(rounds):
            tf = cellcast_core.TransferFunction(**args)
            cold, warm = (
                _cpu_seconds(lambda: cellcast_core.render(mesh, camera, tf, method="eme", threads=1)) for _ in "cw"
            )
            seconds.append(cold - warm)
        out[label] = statistics.median(seconds)
    return dict(dataset=dataset, rounds=rounds, seconds=out)


def thread_speedup(dataset: str, size: int, rounds: int, data: str) -> dict:
    volume, spec, view, tf_args = _scene(dataset, size, data)
    mesh = cellcast_core.Mesh(**volume.core_mesh_args(spec.field), flat_cells="keep")
    camera, tf = cellcast_core.Camera(**view), cellcast_core.TransferFunction(**tf_args)
    cellcast_core.render(mesh, camera, tf, method="eme", threads=2)
    times = {1: [], 2: []}
    for _ in range(rounds):
        for threads in times:
            times[threads].append(
                cellcast_core.render(mesh, camera, tf, method="eme", threads=threads).stats["render_s"]
            )
    median = {t: statistics.median(v) for t, v in times.items()}
    return dict(dataset=dataset, size=size, rounds=rounds, render_s=median, speedup=median[1] / median[2])


# --- the profile ---

# Run with the repository and the built core on PYTHONPATH.
PROFILE_SCRIPT = """
from bench.core_targets_bench import _scene
import cellcast_core
volume, spec, view, tf_args = _scene({dataset!r}, {size}, {data!r})
mesh = cellcast_core.Mesh(**volume.core_mesh_args(spec.field), flat_cells="keep")
tf = cellcast_core.TransferFunction(**tf_args)
cellcast_core.render(mesh, cellcast_core.Camera(**dict(view, width=4, height=4)), tf, method="eme", threads=1)
if {render}:
    stats = cellcast_core.render(mesh, cellcast_core.Camera(**view), tf, method="eme", threads=1).stats
    print("cell_steps", stats["cell_steps"])
"""
_ANNOTATED = re.compile(r"^\s*([\d,]+)\s+\(\s*[\d.]+%\)\s+(.+?):(.+?)(?: \[.*\])?$")


def build_core(out: Path, commit: str | None = None) -> Path:
    """The core built as the release one is, with line tables kept (what callgrind names;
    they do not change the code), from the working tree or from `commit`: the folder to
    import it from."""
    native = REPO / "native"
    if commit:  # its volume_data too, beside the site (`addon_path` reads with it)
        source = out / "source"
        source.mkdir(parents=True, exist_ok=True)
        archive = subprocess.run(
            ["git", "archive", commit, "native", "volume_data"], cwd=REPO, capture_output=True, check=True
        ).stdout
        subprocess.run(["tar", "-x", "-C", str(source)], input=archive, check=True)
        native = source / "native"
    env = dict(
        os.environ,
        CARGO_PROFILE_RELEASE_DEBUG="line-tables-only",
        CARGO_PROFILE_RELEASE_STRIP="none",
        CARGO_TARGET_DIR=str(out / "target"),
    )
    maturin = Path(sys.executable).with_name("maturin")
    shutil.rmtree(out / "wheel", ignore_errors=True)
    subprocess.run(
        [str(maturin), "build", "--release", "--quiet", "-m", str(native / "Cargo.toml"), "-o", str(out / "wheel")],
        env=env,
        check=True,
        capture_output=True,
    )
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "--quiet",
            "--no-deps",
            "--upgrade",
            "--target",
            str(out / "site"),
            *map(str, (out / "wheel").glob("*.whl")),
        ],
        check=True,
        capture_output=True,
    )
    return out / "site"


def _instructions(site: Path, tmp: Path, **script) -> tuple[dict[str, int], int]:
    """Instructions executed per function by PROFILE_SCRIPT under callgrind (a function's
    own, with what the compiler inlined into it), and the render's cell steps (0 without it)."""
    path = tmp / "profile.py"
    path.write_text(PROFILE_SCRIPT.format(**script))
    out = tmp / "callgrind.out"
    run = subprocess.run(
        ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", sys.executable, str(path)],
        env=dict(os.environ, PYTHONPATH=os.pathsep.join([str(site), str(REPO)])),
        check=True,
        capture_output=True,
        text=True,
    )
    steps = re.search(r"^cell_steps (\d+)$", run.stdout, re.MULTILINE)
    text = subprocess.run(
        ["callgrind_annotate", "--inclusive=no", "--threshold=100", "--auto=no", str(out)],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    counts: dict[str, int] = {}
    for line in text.splitlines():
        if (match := _ANNOTATED.match(line)) and "PROGRAM TOTALS" not in line:
            key = _short(match.group(3))
            counts[key] = counts.get(key, 0) + int(match.group(1).replace(",", ""))
    return counts, int(steps.group(1)) if steps else 0


def profile(dataset: str, size: int, data: str, top: int = 12, site: str | None = None) -> dict:
    """Where EME's render (one thread) spends its instructions, by function:
    the same script run twice under callgrind, with and without the size x size render,
    so that the difference is the render alone (callgrind's counts are exact and repeat,
    so the loading, the mesh build and the table's cancel out). The core is `site`'s (a
    `build_core` folder: built with line tables, as callgrind needs), or the working tree's
    built here."""
    if shutil.which("valgrind") is None:
        return dict(error="valgrind is not installed")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        site = Path(site) if site else build_core(Path(os.environ.get("CELLCAST_PROFILE_BUILD", tmp)))
        args = dict(dataset=dataset, size=size, data=data)
        (both, steps), (setup, _) = (_instructions(site, tmp, render=flag, **args) for flag in (True, False))
    render = {key: n - setup.get(key, 0) for key, n in both.items() if n > setup.get(key, 0)}
    total = sum(render.values())
    entries = sorted(render.items(), key=lambda kv: -kv[1])[:top]
    return dict(
        dataset=dataset,
        size=size,
        instructions=total,
        cell_steps=steps,
        entries=[dict(where=key, share=n / total) for key, n in entries],
    )


def _short(name: str) -> str:
    """A Rust symbol without its crate path and generic arguments: `RecomputedFaces::hit`."""
    while (shorter := re.sub(r"<[^<>]*>", "", name)) != name:
        name = shorter
    parts = [p for p in name.split("::") if p and not re.fullmatch(r"h[0-9a-f]{16}|\{\{closure\}\}", p)]
    return "::".join(parts[-2:]) if parts else name


# --- the whole part ---


# What --quick (and tools/bench.sh --quick) measures: `run`'s arguments. No 10^8 mesh, and no
# profile: it builds the core again with symbols and runs it under valgrind.
QUICK = dict(
    datasets=("bluntfin",),
    sizes=(256,),
    rounds=1,
    grids=("grid-1e5",),
    large_side=None,
    addon_side=None,
    profile_size=0,
)


def run(
    datasets=("bluntfin", "combustion", "oxygen"),
    sizes=(512, 1024),
    rounds=3,
    threads=2,
    grids=("grid-1e6", "grid-1e7"),
    large_side=273,
    addon_side=273,
    profile_size=256,
    data=None,
    baseline_commit=None,
) -> dict:
    """Every measurement above, each in a fresh process. `large_side` None skips the 10^8
    mesh (273 points a side: 100.6 million tetrahedra), `addon_side` None the add-on's
    path (the same size, written as a .vtu under the system's temporary folder),
    `profile_size` 0 the profile.
    `baseline_commit` (the core before a change) is built and measured too, each
    measurement right after the installed core's, so that both see the same machine; its
    results go under "baseline"."""
    data = str(data or data_dir())
    jobs = [
        ("side_by_side", f"{d} {s}²", side_by_side, dict(dataset=d, size=s, rounds=rounds, threads=threads, data=data))
        for d in datasets
        for s in sizes
    ]
    jobs += [("builds", g, build_and_bytes, dict(dataset=g, rounds=rounds)) for g in grids]
    if large_side:
        jobs.append(("large_mesh", f"{5 * (large_side - 1) ** 3:,} tets", large_mesh, dict(side=large_side, size=256)))
    jobs.append(
        (
            "transfer_function",
            "new transfer function",
            new_transfer_function,
            # a one-pixel render is cheap, and a few milliseconds swing with the machine's load: 9 rounds
            dict(dataset=datasets[0], rounds=max(rounds, 9), data=data),
        )
    )
    jobs += [
        (
            "thread_speedup",
            f"threads {d} {sizes[-1]}²",
            thread_speedup,
            dict(dataset=d, size=sizes[-1], rounds=rounds, data=data),
        )
        for d in datasets
    ]
    with tempfile.TemporaryDirectory() as tmp:
        cores = {"now": None}
        if baseline_commit:
            print(f"core_targets: building the core of {baseline_commit}", flush=True)
            cores["baseline"] = str(build_core(Path(tmp), baseline_commit))
        results = _measure(jobs, cores, dict(rounds=rounds, threads=threads))
        if addon_side:
            _measure_addon_path(addon_side, cores, results)
        if profile_size:  # the installed core has no line tables: build_core builds this tree's with them
            for name, site in cores.items():
                print(f"core_targets: profile ({name})", flush=True)
                results[name]["profile"] = run_isolated(
                    profile, dataset=datasets[0], size=profile_size, data=data, site=site
                )
    out = results["now"]
    if baseline_commit:
        out["baseline"] = dict(results["baseline"], label=baseline_commit)
    return out


def _measure_addon_path(side: int, cores: dict, results: dict) -> None:
    """`addon_path` with each core and its own volume_data (the baseline's beside its site,
    see build_core) over one file of `side`^3 points (bench/billion_tets_bench.py's)."""
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / f"grid{side}.vtu"
        print(f"core_targets: writing {path.name} for the add-on's path", flush=True)
        billion_tets_bench.write_grid(path, side)
        for name, site in cores.items():
            print(f"core_targets: the add-on's path ({name})", flush=True)
            tree = REPO if site is None else Path(site).parent / "source"
            results[name]["addon_path"] = run_isolated(addon_path, core_site=site, tree=str(tree), path=str(path))


def _measure(jobs, cores: dict, common: dict) -> dict:
    """{core name: {part: result(s)}}: each job run with each core in turn."""
    lists = {"side_by_side", "builds", "thread_speedup"}
    results = {name: dict(common) for name in cores}
    for key, label, function, kwargs in jobs:
        for name, site in cores.items():
            print(f"core_targets: {label}" + (f" ({name})" if len(cores) > 1 else ""), flush=True)
            result = run_isolated(function, core_site=site, **kwargs)
            if key in lists:
                results[name].setdefault(key, []).append(result)
            else:
                results[name][key] = result
    return results


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="as tools/bench.sh --quick measures it")
    parser.add_argument("--out", type=Path, default=Path("/tmp/core_targets.json"))
    parser.add_argument(
        "--baseline-commit", help="also build and measure the core of this commit, beside the installed one"
    )
    args = parser.parse_args(argv)
    kwargs = dict(QUICK if args.quick else {}, baseline_commit=args.baseline_commit)
    command = "python -m bench.core_targets_bench " + " ".join(argv if argv is not None else sys.argv[1:])
    results = dict(machine=machine_info(2), command=command.strip(), **run(**kwargs))
    args.out.write_text(json.dumps(results, indent=1))
    print(f"core_targets_bench: wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
