"""The add-on's own path's peak memory (issue 27): a .vtu read by `read_volume` into a
`VolumeData` and built into a `cellcast_core.Mesh` as export/volume_meshes.py builds it, with
main's volume_data (before) and this tree's (after), against the mesh's structures
(`Mesh.info()["bytes"]`, adopted arrays included).

The file is the Delta Wing stand-in of `--side`³ points (5 (side - 1)³ tetrahedra: 10,001,880
at side 127), written by VTK's XML writer (bench/read_culling_bench.py's: Int64 connectivity,
Float64 points and field) under `--dir` (never the repository); `--float32-field` stores the
field as Float32; `--layered` writes bench/billion_tets_bench.py's file instead, a layer at a
time (10⁸ tetrahedra held whole for VTK's writer take more than this machine's 24 GB): zlib
blocks, Int32 connectivity, Float32 points and field, as large-data writers store them
(the core's reader widens them all to int64 and float64). Each path runs in a child process of its own: its
peak is the child's VmHWM (the interpreter and numpy included; the "nothing" row is a child
that reads nothing), "build peak" the high-water mark from the end of the read on (reset
then: bench.measure.reset_peak_rss), while the mesh is built and the VolumeData still alive.

    .venv/bin/python -m bench.input_memory_bench [--side 127] [--float32-field | --layered] [--dir /tmp]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
FIELD = "vorticity"


def child(tree: str, path: str) -> None:
    """In a child process: the add-on's path with `tree`'s volume_data (nothing for path "");
    prints its peaks and the mesh's structures."""
    sys.path.insert(0, tree)  # before the repository: whose volume_data is measured
    from bench.measure import peak_rss_mb, reset_peak_rss

    result = {"tree": tree}
    if path:
        import cellcast_core
        import volume_data

        assert Path(volume_data.__file__).is_relative_to(tree), volume_data.__file__
        volume = volume_data.read_volume(path)
        result.update(read_peak=peak_rss_mb() * 2**20, after_read=reset_peak_rss() * 2**20)
        mesh = cellcast_core.Mesh(  # as export/volume_meshes.py's _core_mesh builds it
            volume.points,
            volume.cells,
            volume.cell_types,
            volume.offsets,
            point_scalars=volume.point_fields[FIELD],
            flat_cells="keep",
            # a culled read's whole-file scale: volume_data (and cores) before issue 28 have none
            **({"whole": volume.whole} if hasattr(volume, "whole") else {}),
        )
        info = mesh.info()
        result.update(
            build_peak=peak_rss_mb() * 2**20,
            bytes=sum(info["bytes"].values()),
            adopted=sorted(info["adopted"]),
            cells=info["cells"],
            dtypes=[str(volume.cells.dtype), str(volume.point_fields[FIELD].dtype)],
        )
    else:
        result.update(read_peak=peak_rss_mb() * 2**20)
    print(json.dumps(result))


def measure(tree, path) -> dict:
    args = [sys.executable, "-m", "bench.input_memory_bench", "--child", str(tree), str(path)]
    run = subprocess.run(args, check=True, capture_output=True, text=True, cwd=REPO)
    return json.loads(run.stdout.splitlines()[-1])


def main_tree(folder: Path) -> Path:
    """main's volume_data (at its merge base with this branch), unpacked into `folder`."""
    base = subprocess.run(["git", "merge-base", "HEAD", "main"], cwd=REPO, check=True, capture_output=True, text=True)
    archive = subprocess.run(
        ["git", "archive", base.stdout.strip(), "volume_data"], cwd=REPO, check=True, capture_output=True
    )
    folder.mkdir()
    subprocess.run(["tar", "-x", "-C", str(folder)], input=archive.stdout, check=True)
    return folder


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--side", type=int, default=127)
    parser.add_argument("--float32-field", action="store_true")
    parser.add_argument("--layered", action="store_true", help="bench/billion_tets_bench.py's file instead")
    parser.add_argument("--dir", default=tempfile.gettempdir(), help="where the .vtu goes (not the repository)")
    parser.add_argument("--child", nargs=2, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        return child(*args.child)
    # Not in a child: these import this tree's volume_data.
    from bench import billion_tets_bench
    from bench.read_culling_bench import write_grid

    with tempfile.TemporaryDirectory(dir=args.dir) as folder:
        before = main_tree(Path(folder) / "main")
        if args.layered:
            path = Path(folder) / f"grid{args.side}.vtu"
            billion_tets_bench.write_grid(path, args.side)
        else:
            path = write_grid(args.side, "none", folder, np.float32 if args.float32_field else np.float64)[0]
        kind = "Float32" if args.float32_field or args.layered else "Float64"
        print(
            f"{path.name}: {5 * (args.side - 1) ** 3:,} tetrahedra, {path.stat().st_size / 2**20:.0f} MiB, field {kind}"
        )
        print(f"interpreter alone: {measure(REPO, '')['read_peak'] / 2**20:.0f} MiB")
        print(
            "| volume_data | cells, field to the core | adopted | structures MiB | read peak MiB (× structures) | build peak MiB (×) |"
        )
        print("|---|---|---|---:|---:|---:|")
        for name, tree in (("main", before), ("this branch", REPO)):
            r = measure(tree, path)
            print(
                f"| {name} | {', '.join(r['dtypes'])} | {', '.join(r['adopted']) or 'none'} | {r['bytes'] / 2**20:.0f} | "
                f"{r['read_peak'] / 2**20:.0f} ({r['read_peak'] / r['bytes']:.2f}) | "
                f"{r['build_peak'] / 2**20:.0f} ({r['build_peak'] / r['bytes']:.2f}) |"
            )


if __name__ == "__main__":
    main()
