"""Anti-aliasing's cost against its error (issue 31): uniform and adaptive sampling at
several samples per pixel on the paper datasets at 1920x1080 (the `antialiasing` part of
bench.run_all).

Each dataset is seen by the benchmark's oblique camera widened to 16:9 (bench.scene),
rendered by EME under Filter Size 1.5 (Blender's default), with the benchmark's
semi-transparent transfer function and with it 20 times denser (nearly opaque: hard
silhouettes). The reference is the uniform render of `reference` samples per pixel (the
uniform row of as many samples is the reference itself: timed, no error). A render's time
is the process's CPU time on one thread (steadier than a wall clock on a shared machine),
the median of `repeat`, relative to the one-ray render of the same case; its rays per
pixel count every ray cast, the adaptive centre pass included. Errors are 8-bit levels of
premultiplied RGBA (the largest channel) against the reference: the mean over all pixels,
the mean over the edge pixels (where the reference is more than 2/255 off one ray per
pixel) and the largest.

    .venv/bin/python -m bench.antialiasing_bench [--datasets bluntfin] [--width 960 --height 540] [--repeat 3]
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

import cellcast_core
from bench.datasets import PAPER_DATASETS, available
from bench.scene import semi_transparent_tf, widened_camera
from fixtures.data import data_dir

SAMPLINGS = ((1, True), (4, False), (4, True), (8, True), (16, True))  # (samples, adaptive); then the reference
VOLUMES = {"semi-transparent": 1.0, "20 times denser": 20.0}  # the transfer function's density factor
EDGE_STEP = 2 / 255


def label(samples: int, adaptive: bool) -> str:
    return "one ray" if samples == 1 else ("adaptive" if adaptive else "uniform")


def measure(name, width, height, reference, samplings, repeat, threads, data) -> list[dict]:
    """One dataset's rows: per volume, each sampling's time, rays and errors."""
    spec = PAPER_DATASETS[name]
    volume = spec.load(data)
    mesh = cellcast_core.Mesh(**volume.core_mesh_args(spec.field), flat_cells="keep")
    tf_args = semi_transparent_tf(volume.points, volume.field(spec.field)[0])
    camera = cellcast_core.Camera(**widened_camera(volume.points, width, height))
    rows = []
    for kind, factor in VOLUMES.items():
        tf = cellcast_core.TransferFunction(**dict(tf_args, density=tf_args["density"] * factor))
        cellcast_core.render_scene([(mesh, tf, np.eye(4))], camera, threads=threads)  # warm: the table, the structures
        times, images = {}, {}
        for _ in range(repeat):  # rounds interleaved: a slow spell of the machine hits every case alike
            for samples, adaptive in samplings:
                cpu = time.process_time()
                result = cellcast_core.render_scene(
                    [(mesh, tf, np.eye(4))], camera, threads=threads, samples=samples, adaptive=adaptive
                )
                times.setdefault((samples, adaptive), []).append(time.process_time() - cpu)
                images[samples, adaptive] = result
        ref = images[reference, False].rgba
        one_ray = statistics.median(times[1, True])
        edges = np.abs(ref - images[1, True].rgba).max(axis=-1) > EDGE_STEP
        for samples, adaptive in samplings:
            result = images[samples, adaptive]
            error = np.abs(result.rgba - ref).max(axis=-1) * 255
            seconds = statistics.median(times[samples, adaptive])
            rows.append(
                dict(
                    dataset=spec.title,
                    volume=kind,
                    samples=samples,
                    sampling=label(samples, adaptive),
                    reference=samples == reference and not adaptive,
                    cpu_s=seconds,
                    relative=seconds / one_ray,
                    rays_per_pixel=result.stats["rays"] / (width * height),
                    refined=float((result.samples > 1).mean()),
                    # Cell steps of the one-ray render at the pixels this one refines, and everywhere.
                    refined_cells=float(images[1, True].cells[result.samples > 1].mean()) if samples > 1 else None,
                    cells=float(images[1, True].cells.mean()),
                    edge_pixels=int(edges.sum()),
                    mean=float(error.mean()),
                    edge_mean=float(error[edges].mean()) if edges.any() else 0.0,
                    largest=float(error.max()),
                )
            )
        print(f"antialiasing_bench: {spec.title}, {kind}", flush=True)
    return rows


def run(datasets=None, width=1920, height=1080, reference=16, repeat=1, threads=1, data=None) -> dict:
    """Every dataset's rows (those whose files are missing are named in `skipped`)."""
    data = Path(data) if data else data_dir()
    names, skipped = available(datasets or list(PAPER_DATASETS), data)
    samplings = [(s, a) for s, a in SAMPLINGS if s <= reference] + [(reference, False)]
    rows = [r for n in names for r in measure(n, width, height, reference, samplings, repeat, threads, data)]
    return dict(
        width=width, height=height, reference=reference, repeat=repeat, threads=threads, skipped=skipped, rows=rows
    )


def main(argv=None) -> int:
    from bench.report_tables import antialiasing_tables

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--datasets", nargs="+", choices=list(PAPER_DATASETS))
    parser.add_argument("--width", type=int, default=1920)
    parser.add_argument("--height", type=int, default=1080)
    parser.add_argument("--reference", type=int, default=16, help="samples per pixel of the uniform reference")
    parser.add_argument("--repeat", type=int, default=1)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args(argv)
    results = run(args.datasets, args.width, args.height, args.reference, args.repeat, args.threads)
    print(antialiasing_tables(results))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
