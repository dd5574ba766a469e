"""Bit-for-bit comparison of two builds of cellcast_core on the benchmark's datasets.

Images (rgba, depth, cell indices, failed pixels) must match exactly between builds that
change only how the mesh is built; statistics and mesh.info() differences are listed.

    PYTHONPATH=<site of build A> python tools/compare_core_images.py dump /tmp/a bluntfin,fire
    PYTHONPATH=<site of build B> python tools/compare_core_images.py dump /tmp/b bluntfin,fire
    python tools/compare_core_images.py compare /tmp/a /tmp/b    # exit status 1 on any image difference

ME's faces_created varies from run to run with the thread timing, so it is not compared.
"""

import pickle
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

IMAGES = ("rgba", "depth", "cells", "failed")
TIMES = ("build_s", "render_s")


def dump(out: Path, names: list[str], size: int = 96) -> None:
    import cellcast_core as cc

    from bench.datasets import DATASETS
    from bench.scene import oblique_camera, semi_transparent_tf
    from fixtures.data import data_dir

    out.mkdir(parents=True, exist_ok=True)
    for name in names:
        spec = DATASETS[name]
        volume = spec.load(data_dir())
        mesh = cc.Mesh(**volume.core_mesh_args(spec.field), flat_cells="keep")
        camera = cc.Camera(**oblique_camera(volume.points, size))
        tf = cc.TransferFunction(
            **semi_transparent_tf(volume.points, volume.field(spec.field)[0])
        )
        cases = {"info_before": mesh.info()}
        tets_only = set(mesh.info()["cells_by_type"]) == {"tetra"}
        for method in ("eme", "me", "bunyk", "zsweep") if tets_only else ("eme", "me"):
            result = cc.render(mesh, camera, tf, method=method, threads=2)
            cases[method] = {k: np.asarray(getattr(result, k)) for k in IMAGES}
            cases[method]["stats"] = result.stats
        cases["info_after"] = mesh.info()
        with open(out / f"{name}.pkl", "wb") as f:
            pickle.dump(cases, f)
        print(name, mesh.info()["cells"], "cells", flush=True)


def without_times(d):
    if isinstance(d, dict):
        return {
            k: without_times(v)
            for k, v in d.items()
            if k not in TIMES and k != "faces_created"
        }
    if isinstance(d, list):
        return [without_times(v) for v in d]
    return d


def compare(a: Path, b: Path) -> int:
    bad = 0
    for fa in sorted(a.glob("*.pkl")):
        fb = b / fa.name
        if not fb.exists():
            print(f"{fa.stem}: not in {b}")
            continue
        x, y = (pickle.loads(f.read_bytes()) for f in (fa, fb))
        for case in x:
            if case.startswith("info"):
                first, second = without_times(x[case]), without_times(y[case])
            else:
                for k in IMAGES:
                    if x[case][k].dtype != y[case][k].dtype or not np.array_equal(
                        x[case][k], y[case][k], equal_nan=True
                    ):
                        print(f"IMAGE DIFFERS: {fa.stem} {case} {k}")
                        bad += 1
                first, second = (
                    without_times(x[case]["stats"]),
                    without_times(y[case]["stats"]),
                )
            for k in first:
                if first[k] != second.get(k):
                    print(f"{fa.stem} {case} {k}: {first[k]} -> {second.get(k)}")
    print("image differences:", bad)
    return 1 if bad else 0


if __name__ == "__main__":
    if sys.argv[1] == "dump":
        dump(Path(sys.argv[2]), sys.argv[3].split(","), *map(int, sys.argv[4:5]))
    else:
        sys.exit(compare(Path(sys.argv[2]), Path(sys.argv[3])))
