"""Whether two builds of the core render alike: issue #14's rule for every speed or memory
change, "ME and EME bit-identical, images on the paper datasets within 1e-6 of the core
before it" (a change to the mesh build alone keeps them bit for bit: --tolerance 0).

`render` saves, with whichever cellcast_core is imported (PYTHONPATH picks the build), the
images of the benchmark's view (bench/scene.py) of each dataset, on a linear and on a
logarithmic scale, under every method that takes the mesh: colour, depth, cell indices
and failed pixels; with `--samples N`, also the adaptive and the uniform render of N
samples per pixel (issue 31), with each pixel's sample counts. `compare` reads two such
files: the largest colour and depth differences, any pixel whose failure, cell or
sample count changed, and whether ME and EME are bit-identical in the second; exit
status 1 if any of that breaks the rule.

    PYTHONPATH=<build A> python -m bench.compare_cores render /tmp/a.npz [--datasets bluntfin fire] [--size 96] [--samples 16]
    PYTHONPATH=<build B> python -m bench.compare_cores render /tmp/b.npz
    python -m bench.compare_cores compare /tmp/a.npz /tmp/b.npz [--tolerance 1e-6]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import cellcast_core
import numpy as np

from bench.datasets import DATASETS, PAPER_DATASETS, REAL_DATASETS, TETRAHEDRAL
from bench.renderers import RAY_CASTERS
from bench.scene import oblique_camera, semi_transparent_tf
from fixtures.data import data_dir
from fixtures.methods import tetrahedra_only

OUTPUTS = ("rgba", "depth", "cells", "failed")
SAMPLED_OUTPUTS = (*OUTPUTS, "samples", "failed_samples")
# A logarithmic scale needs a positive range: the benchmark's, its low end raised to a
# thousandth of its high end where the data reach zero (the Oxygen Post's speed).
LOG_FLOOR = 1e-3


def scales(tf_args: dict) -> dict[str, dict]:
    """The benchmark's transfer function on a linear and on a logarithmic scale."""
    lo, hi = tf_args["scalar_range"]
    return {"linear": tf_args, "log": dict(tf_args, scalar_range=(max(lo, LOG_FLOOR * hi), hi), scale="log")}


def render(out: Path, names: list[str], size: int, samples: int) -> None:
    images = {}

    def keep(case: str, result, outputs) -> None:
        for output in outputs:
            images[f"{case}/{output}"] = np.asarray(getattr(result, output))

    for name in names:
        spec = DATASETS[name]
        volume = spec.load(data_dir())
        mesh = cellcast_core.Mesh(**volume.core_mesh_args(spec.field), flat_cells="keep")
        camera = cellcast_core.Camera(**oblique_camera(volume.points, size))
        methods = [m for m in RAY_CASTERS if name in TETRAHEDRAL or not tetrahedra_only(m)]
        for scale, tf_args in scales(semi_transparent_tf(volume.points, volume.field(spec.field)[0])).items():
            tf = cellcast_core.TransferFunction(**tf_args)
            for method in methods:
                keep(f"{name}/{scale}/{method}", cellcast_core.render(mesh, camera, tf, method=method), OUTPUTS)
                for adaptive in (True, False) if samples > 1 else ():
                    result = cellcast_core.render_scene(
                        [(mesh, tf, np.eye(4))], camera, method=method, samples=samples, adaptive=adaptive
                    )
                    sampling = "adaptive" if adaptive else "uniform"
                    keep(f"{name}/{scale}/{method}/{sampling}{samples}", result, SAMPLED_OUTPUTS)
        print(f"compare_cores: rendered {name}", flush=True)
    np.savez_compressed(out, **images)


def _largest_difference(a: np.ndarray, b: np.ndarray) -> float:
    """Over the pixels where `a` and `b` differ (infinite depth is no hit; NaN = NaN)."""
    a, b = a.astype(np.float64), b.astype(np.float64)
    differ = (a != b) & ~(np.isnan(a) & np.isnan(b))
    return float(np.abs(a[differ] - b[differ]).max()) if differ.any() else 0.0


def compare(a: Path, b: Path, tolerance: float) -> int:
    first, second = np.load(a), np.load(b)
    broken = 0
    for key in sorted(k for k in first.files if k.endswith("/rgba")):
        case = key.removesuffix("/rgba")
        colour = _largest_difference(first[key], second[key])
        depth = _largest_difference(first[f"{case}/depth"], second[f"{case}/depth"])
        failed = int((first[f"{case}/failed"] != second[f"{case}/failed"]).sum())
        cells = int((first[f"{case}/cells"] != second[f"{case}/cells"]).sum())
        counted = [k for k in (f"{case}/samples", f"{case}/failed_samples") if k in first.files]
        recounted = sum(int((first[k] != second[k]).sum()) for k in counted)
        bad = colour > tolerance or failed > 0 or recounted > 0
        broken += bad
        print(
            f"{'BROKEN ' if bad else ''}{case}: colour {colour:.2e}, depth {depth:.2e}, "
            f"{failed} pixels failed differently, {cells} pixels with another cell"
            + (f", {recounted} pixels with other sample counts" if counted else "")
        )
    for key in sorted(k for k in second.files if "/eme/" in k and k.endswith("/rgba")):
        me = key.replace("/eme/", "/me/")
        if not np.array_equal(second[key], second[me]):
            print(f"BROKEN {key.removesuffix('/rgba')}: ME and EME differ in {b}")
            broken += 1
    print(f"compare_cores: {broken} broken (tolerance {tolerance:.0e})")
    return 1 if broken else 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    images = sub.add_parser("render")
    images.add_argument("out", type=Path)
    images.add_argument("--datasets", nargs="+", choices=list(DATASETS), default=[*PAPER_DATASETS, *REAL_DATASETS])
    images.add_argument("--size", type=int, default=128)
    images.add_argument("--samples", type=int, default=1, help="also render N samples per pixel, adaptive and uniform")
    check = sub.add_parser("compare")
    check.add_argument("a", type=Path)
    check.add_argument("b", type=Path)
    check.add_argument("--tolerance", type=float, default=1e-6)
    args = parser.parse_args(argv)
    if args.command == "render":
        render(args.out, args.datasets, args.size, args.samples)
        return 0
    return compare(args.a, args.b, args.tolerance)


if __name__ == "__main__":
    sys.exit(main())
