"""Speed against accuracy: every integration rule and interpolation against the
independent reference renderer, on the paper's datasets (issue: accuracy).

Each dataset is rendered at 512² (the benchmark's oblique view and transfer function,
bench/scene.py) by EME with each integration rule (average, preintegrated, exact) and, on
grids with other cells than tetrahedra, each interpolation; the reference
(method="reference": point location, each cell's own interpolation, adaptive quadrature)
renders a central window of the same image, since it is slow, and the errors are
measured on that window. Writes bench/accuracy_results.json and, with matplotlib,
docs/speed_vs_accuracy.png.

    .venv/bin/python bench/accuracy_bench.py                # all datasets, 512², a 96² window
    .venv/bin/python bench/accuracy_bench.py --datasets bluntfin --size 256 --window 64
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

import cellcast_core  # noqa: E402
from paper_bench import default_data_dir, machine_info  # noqa: E402
from paper_datasets import DATASETS, missing_files  # noqa: E402
from scene import oblique_camera, semi_transparent_tf  # noqa: E402

RULES = [("average", "faces"), ("preintegrated", "faces"), ("exact", "faces"), ("exact", "cell")]


def measure(dataset: str, size: int, window: int, repeat: int, data_dir: Path) -> list[dict]:
    spec = DATASETS[dataset]
    volume = spec.load(data_dir)
    mesh = cellcast_core.Mesh(**volume.core_mesh_args(spec.field), flat_cells="keep")
    scalars = volume.field(spec.field)[0]
    tf = cellcast_core.TransferFunction(**semi_transparent_tf(volume.points, scalars))
    view = oblique_camera(volume.points, size)
    lo = (size - window) // 2
    region = (lo, lo, lo + window, lo + window)
    start = time.perf_counter()
    reference = cellcast_core.render(mesh, cellcast_core.Camera(**view, region=region), tf, method="reference")
    reference_s = time.perf_counter() - start
    only_tets = set(mesh.info()["cells_by_type"]) == {"tetra"}
    rows = []
    for integration, interpolation in RULES:
        if interpolation == "cell" and only_tets:
            continue  # tetrahedra interpolate linearly either way
        windowed = cellcast_core.render(mesh, cellcast_core.Camera(**view, region=region), tf, integration=integration,
                                        interpolation=interpolation, opacity_threshold=1.0, reference=reference)
        times = []
        for _ in range(repeat):
            full = cellcast_core.render(mesh, cellcast_core.Camera(**view), tf, integration=integration,
                                        interpolation=interpolation, opacity_threshold=1.0)
            times.append(full.stats["render_s"])
        rows.append(dict(dataset=dataset, title=spec.title, size=size, window=window, integration=integration,
                         interpolation=interpolation, render_s=statistics.median(times), error=windowed.stats["error"],
                         reference_s=reference_s))
        print(f"{dataset:10s} {integration:13s} {interpolation:5s} {rows[-1]['render_s']:.3f} s  "
              f"max {rows[-1]['error']['max_abs']:.2e}  rms {rows[-1]['error']['rms']:.2e}", flush=True)
    return rows


def chart(rows: list[dict], path: Path, caption: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 5))
    markers = {"average": "o", "preintegrated": "s", "exact": "^"}
    for title in dict.fromkeys(r["title"] for r in rows):
        mine = [r for r in rows if r["title"] == title]
        line = ax.plot([r["render_s"] for r in mine], [r["error"]["max_abs"] for r in mine], "-", alpha=0.4)[0]
        for r in mine:
            ax.scatter(r["render_s"], r["error"]["max_abs"], marker=markers[r["integration"]], color=line.get_color(),
                       facecolors="none" if r["interpolation"] == "cell" else line.get_color())
        line.set_label(title)
    ax.axhline(1 / 255, color="grey", linestyle=":", label="1/255")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("EME render time at 512² (s, median)")
    ax.set_ylabel("max error against the reference (premultiplied RGBA)")
    ax.set_title("Speed against accuracy: ○ average, □ pre-integrated, △ exact (hollow: cell interpolation)", fontsize=9)
    ax.legend(fontsize=8)
    fig.text(0.01, 0.01, caption, fontsize=7)
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    fig.savefig(path, dpi=110)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--datasets", nargs="+", choices=list(DATASETS), default=list(DATASETS))
    parser.add_argument("--size", type=int, default=512)
    parser.add_argument("--window", type=int, default=96, help="side of the central window the reference renders")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--data", type=Path, default=default_data_dir())
    parser.add_argument("--out", type=Path, default=REPO / "bench" / "accuracy_results.json")
    parser.add_argument("--chart", type=Path, default=REPO / "docs" / "speed_vs_accuracy.png")
    args = parser.parse_args(argv)
    rows, skipped = [], {}
    for dataset in args.datasets:
        missing = missing_files(dataset, args.data)
        if missing:
            skipped[dataset] = f"missing {', '.join(map(str, missing))}"
            print(f"skip {dataset}: {skipped[dataset]}")
            continue
        rows += measure(dataset, args.size, args.window, args.repeat, args.data)
    command = "bench/accuracy_bench.py " + " ".join(argv if argv is not None else sys.argv[1:])
    machine = machine_info(0)
    args.out.write_text(json.dumps(dict(machine=machine, command=command, rows=rows, skipped=skipped), indent=1))
    if rows:
        chart(rows, args.chart, f"{machine['cpu']}, {machine['cores']} cores, all threads; command: {command.strip()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
