"""Anti-aliasing's cost against its error (issue 31): samples per pixel, adaptive against
uniform, on the Blunt Fin (187,395 tetrahedra) at 480x270 under the benchmark's oblique
camera (bench.scene) widened to 16:9, EME, Filter Size 1.5 (Blender's default), with the
benchmark's semi-transparent transfer function and with it 20 times denser (a nearly
opaque volume: hard silhouettes).

The reference is the uniform render of `--reference` samples per pixel; each row gives
the render's time, its rays per pixel (all passes), and its error against the reference in
8-bit levels of premultiplied RGBA (the largest channel's): the mean over all pixels, the
mean over the edge pixels (those the reference shows more than 2/255 off the one-sample
render) and the largest.

    .venv/bin/python -m bench.antialiasing_bench [--threads 2] [--reference 64]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import cellcast_core as cc
from bench.scene import semi_transparent_tf, widened_camera
from fixtures.data import data_dir
from volume_data import read_volume

WIDTH, HEIGHT = 480, 270
SAMPLES = (1, 4, 16)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--reference", type=int, default=64)
    args = parser.parse_args()

    volume = read_volume(data_dir() / "paper/bluntfinxyz.bin", tets=True)
    scalars = volume.point_fields["density"]
    mesh = cc.Mesh(volume.points, volume.cells, point_scalars=scalars, flat_cells="keep")
    camera = cc.Camera(**widened_camera(volume.points, WIDTH, HEIGHT))
    tf_args = semi_transparent_tf(volume.points, scalars)
    for name, factor in (("semi-transparent", 1.0), ("20 times denser", 20.0)):
        tf = cc.TransferFunction(**dict(tf_args, density=tf_args["density"] * factor))
        report(name, [(mesh, tf, np.eye(4))], camera, args)


def report(name, volumes, camera, args) -> None:
    def render(samples, adaptive):
        start = time.perf_counter()
        result = cc.render_scene(volumes, camera, threads=args.threads, samples=samples, adaptive=adaptive)
        return time.perf_counter() - start, result

    _, reference = render(args.reference, False)
    _, centre = render(1, True)
    edges = np.abs(reference.rgba - centre.rgba).max(axis=-1) > 2 / 255
    print(
        f"\nBlunt Fin {WIDTH}x{HEIGHT}, {name}, EME, {args.threads} threads; reference: {args.reference} uniform "
        f"samples; {edges.sum():,} edge pixels ({edges.mean():.1%})\n"
    )
    print("| samples | sampling | time (s) | rays per pixel | mean error | mean error at edges | largest error |")
    print("|---:|---|---:|---:|---:|---:|---:|")
    for samples in SAMPLES:
        for adaptive in (False, True) if samples > 1 else (True,):
            seconds, result = render(samples, adaptive)
            error = np.abs(result.rgba - reference.rgba).max(axis=-1) * 255
            label = "one ray" if samples == 1 else ("adaptive" if adaptive else "uniform")
            print(
                f"| {samples} | {label} | {seconds:.2f} | {result.stats['rays'] / (WIDTH * HEIGHT):.2f} | "
                f"{error.mean():.2f} | {error[edges].mean():.2f} | {error.max():.1f} |"
            )


if __name__ == "__main__":
    main()
