"""Speed against accuracy: methods, integration rules and interpolations against the
independent reference renderer, on the paper's datasets and a real hexahedral result.

Each dataset is rendered at `size`² (the benchmark's oblique view and transfer function,
bench/scene.py) by EME with each integration rule and, on grids with other cells than
tetrahedra, each interpolation, and by the other core methods with the default rule and
their own default interpolation (rows marked `default` are the core's defaults: for EME
on hexahedra the cell's own interpolation with pre-integration). The
reference (method="reference": point location, each cell's own interpolation, adaptive
quadrature) renders a central window of the same image, since it is slow, and errors are
measured on that window; render times are of the whole image (median of `repeat`).

VTK's ray-cast mapper is compared with what it should display in that window: EME with
exact integration rendered where VTK's rays go, resampled as VTK shows it
(vtk_peer.as_displayed), the window's outermost pixels left out. Its ZSweep mapper takes
over ten seconds per image at 512² and is left out.

The criterion for the default integration: the fastest rule (EME's render time summed
over the paper's datasets) whose max error stays under 1/255 on every paper dataset.

    .venv/bin/python -m bench.accuracy_bench --datasets bluntfin fire --size 256 --window 64
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import cellcast_core
import numpy as np

from bench import vtk_peer
from bench.datasets import DATASETS, PAPER_DATASETS, available
from bench.measure import run_isolated
from bench.renderers import RAY_CASTERS
from bench.scene import oblique_camera, semi_transparent_tf
from fixtures.data import data_dir
from fixtures.image_error import LEVEL, image_error
from fixtures.methods import tetrahedra_only

PEER = "vtk-raycast"
CRITERION = LEVEL  # 1/255


def core_default_integration() -> str:
    """The integration the core uses when none is asked for: its DEFAULT_INTEGRATION, or
    what a render without the argument reports."""
    default = getattr(cellcast_core, "DEFAULT_INTEGRATION", None)
    if default:
        return default
    mesh = cellcast_core.Mesh(np.eye(4, 3), [[0, 1, 2, 3]], point_scalars=np.zeros(4))
    camera = cellcast_core.Camera(np.eye(4), "perspective", 1, 1, (-1.0, 1.0, -1.0, 1.0))
    tf = cellcast_core.TransferFunction([[1.0, 1.0, 1.0, 1.0]], (0.0, 1.0))
    return cellcast_core.render(mesh, camera, tf).stats["integration"]


def core_default_interpolation(method: str) -> str:
    """The interpolation `method` uses when none is asked for (the core's
    Method::default_interpolation), as a render without the argument reports it."""
    mesh = cellcast_core.Mesh(np.eye(4, 3), [[0, 1, 2, 3]], point_scalars=np.zeros(4))  # every method takes tetrahedra
    camera = cellcast_core.Camera(np.eye(4), "perspective", 1, 1, (-1.0, 1.0, -1.0, 1.0))
    tf = cellcast_core.TransferFunction([[1.0, 1.0, 1.0, 1.0]], (0.0, 1.0))
    return cellcast_core.render(mesh, camera, tf, method=method).stats["interpolation"]


def window_region(size: int, window: int) -> tuple[int, int, int, int]:
    lo = (size - window) // 2
    return lo, lo, lo + window, lo + window


def settings(mesh) -> list[tuple[str, str, str | None]]:
    """(method, integration, interpolation) to measure on `mesh`: EME with every rule, the
    other methods with the core's default rule and their own default interpolation (None;
    they share its integration code, so their errors differ only where their traversal
    and interpolation do)."""
    default = core_default_integration()
    rows = [("eme", i, "faces") for i in cellcast_core.INTEGRATIONS] + [
        (m, default, None) for m in RAY_CASTERS if m != "eme"
    ]
    if set(mesh.info()["cells_by_type"]) != {"tetra"}:
        # Tetrahedra interpolate linearly either way; Bunyk takes only tetrahedra.
        rows = [r for r in rows if not tetrahedra_only(r[0])] + [("eme", i, "cell") for i in cellcast_core.INTEGRATIONS]
    return rows


def vtk_window(dataset: str, size: int, window: int, data_dir: str) -> dict:
    """VTK's ray-cast image of the dataset's view, cropped to the window, and its warm
    render time; runs in a child process."""
    spec = DATASETS[dataset]
    volume = spec.load(Path(data_dir))
    view = oblique_camera(volume.points, size)
    vtk = vtk_peer.import_vtk()
    peer = vtk_peer.Peer(PEER)
    peer.set_data(
        vtk_peer.unstructured_grid(vtk, **volume.core_mesh_args(spec.field)),
        vtk_peer.volume_property(vtk, **semi_transparent_tf(volume.points, volume.field(spec.field)[0])),
    )
    args = (view["cam_to_world"], view["projection"], size, size, view["frame"])
    peer.render(*args)  # cold: builds VTK's structures
    times, image = [], None
    for _ in range(2):
        image, seconds = peer.render(*args)
        times.append(seconds)
    x0, y0, x1, y1 = window_region(size, window)
    return dict(rgba=image[y0:y1, x0:x1].tolist(), render_s=statistics.median(times))


def vtk_reference(mesh, tf, view: dict, size: int, window: int):
    """What VTK should display in the window: EME with exact integration (whose own error
    against the reference is in the rows, 1e-7 to 1e-3) at VTK's ray positions, over a
    window one pixel larger each side for the display's blend, resampled as VTK shows it.
    A second run of the slow reference would double this benchmark's time."""
    left, right, bottom, top = view["frame"]
    half = (right - left) / size / 2, (top - bottom) / size / 2
    shifted = dict(view, frame=(left - half[0], right - half[0], bottom - half[1], top - half[1]))
    x0, y0, x1, y1 = window_region(size, window)
    region = (x0 - 1, y0 - 1, x1 + 1, y1 + 1)
    samples = cellcast_core.render(
        mesh, cellcast_core.Camera(**shifted, region=region), tf, integration="exact", opacity_threshold=1.0
    ).rgba
    full = np.zeros((size, size, 4))
    full[region[1] : region[3], region[0] : region[2]] = samples
    displayed = np.stack([vtk_peer.as_displayed(full[..., c]) for c in range(4)], axis=-1)
    return displayed[y0:y1, x0:x1]


def measure(dataset: str, size: int, window: int, repeat: int, data: Path, with_peer: bool) -> list[dict]:
    spec = DATASETS[dataset]
    volume = spec.load(data)
    mesh = cellcast_core.Mesh(**volume.core_mesh_args(spec.field), flat_cells="keep")
    tf = cellcast_core.TransferFunction(**semi_transparent_tf(volume.points, volume.field(spec.field)[0]))
    view = oblique_camera(volume.points, size)
    region = window_region(size, window)
    start = time.perf_counter()
    reference = cellcast_core.render(mesh, cellcast_core.Camera(**view, region=region), tf, method="reference")
    reference_s = time.perf_counter() - start
    rows = []

    only_tets = set(mesh.info()["cells_by_type"]) == {"tetra"}
    default_integration = core_default_integration()
    default_interpolation = {m: core_default_interpolation(m) for m in RAY_CASTERS}

    def add(method, integration, interpolation, render_s, error):
        # The core's default for this method: its default rule and interpolation (on
        # tetrahedra every interpolation is the same linear one).
        default = (
            method in default_interpolation
            and integration == default_integration
            and (only_tets or interpolation == default_interpolation[method])
        )
        rows.append(
            dict(
                dataset=dataset,
                title=spec.title,
                size=size,
                window=window,
                method=method,
                integration=integration,
                interpolation=interpolation,
                default=default,
                render_s=render_s,
                error=error,
                reference_s=reference_s,
            )
        )
        print(
            f"{dataset:10s} {method:11s} {integration:13s} {interpolation:5s}{' (default)' if default else ' ' * 10} "
            f"{render_s:7.3f} s  max {error['max_abs']:.2e}  rms {error['rms']:.2e}",
            flush=True,
        )

    for method, integration, interpolation in settings(mesh):
        options = dict(method=method, integration=integration, opacity_threshold=1.0)
        if interpolation is not None:
            options["interpolation"] = interpolation
        windowed = cellcast_core.render(mesh, cellcast_core.Camera(**view, region=region), tf, **options)
        times = [
            cellcast_core.render(mesh, cellcast_core.Camera(**view), tf, **options).stats["render_s"]
            for _ in range(repeat)
        ]
        # The interpolation the render used, as it reports it (the method's own default for None).
        add(
            method,
            integration,
            windowed.stats["interpolation"],
            statistics.median(times),
            image_error(windowed.rgba, reference.rgba),
        )
    if with_peer:
        peer = run_isolated(vtk_window, dataset=dataset, size=size, window=window, data_dir=str(data))
        if "error" in peer:
            print(f"{dataset:10s} {PEER}: {peer['error']}", file=sys.stderr)
        else:
            # The window's outermost pixels blend samples outside the reference's window.
            error = image_error(
                np.asarray(peer["rgba"])[1:-1, 1:-1], vtk_reference(mesh, tf, view, size, window)[1:-1, 1:-1]
            )
            add(PEER, "VTK default", "faces" if only_tets else "split to tets", peer["render_s"], error)
    return rows


def pick_rule(rows: list[dict]) -> dict:
    """The criterion's integration from EME's rows on the paper's datasets."""
    paper = {spec.title for spec in PAPER_DATASETS.values()}
    mine = [r for r in rows if r["method"] == "eme" and r["interpolation"] == "faces" and r["title"] in paper]
    rules = {}
    for r in mine:
        rule = rules.setdefault(
            r["integration"], dict(integration=r["integration"], render_s=0.0, max_error=0.0, datasets=0)
        )
        rule["render_s"] += r["render_s"]
        rule["max_error"] = max(rule["max_error"], r["error"]["max_abs"])
        rule["datasets"] += 1
    ranked = sorted(rules.values(), key=lambda rule: rule["render_s"])
    passing = [rule for rule in ranked if rule["max_error"] < CRITERION]
    return dict(
        criterion="the fastest integration whose max error stays under 1/255 on the paper datasets",
        datasets=sorted({r["title"] for r in mine}),
        rules=ranked,
        picked=passing[0]["integration"] if passing else None,
    )


def run(datasets, size: int, window: int, repeat: int, data: Path, with_peer: bool = True) -> dict:
    names, skipped = available(datasets, data)
    for name, why in skipped.items():
        print(f"accuracy: skipping {name}: {why}", file=sys.stderr)
    rows = [row for name in names for row in measure(name, size, window, repeat, data, with_peer)]
    return dict(
        size=size,
        window=window,
        repeat=repeat,
        rows=rows,
        skipped=skipped,
        rule=pick_rule(rows),
        core_default=core_default_integration(),
        core_default_interpolation={m: core_default_interpolation(m) for m in RAY_CASTERS},
    )


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--datasets", nargs="+", choices=list(DATASETS), default=[*PAPER_DATASETS, "fire"])
    parser.add_argument("--size", type=int, default=512)
    parser.add_argument("--window", type=int, default=96, help="side of the central window the reference renders")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--no-peer", action="store_true", help="leave VTK out")
    parser.add_argument("--data", type=Path, default=data_dir())
    parser.add_argument("--out", type=Path, default=Path("/tmp/accuracy_bench.json"))
    args = parser.parse_args(argv)
    result = run(args.datasets, args.size, args.window, args.repeat, args.data, not args.no_peer)
    args.out.write_text(json.dumps(result, indent=1))
    print(f"accuracy: criterion picks {result['rule']['picked']}; the core's default is {result['core_default']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
