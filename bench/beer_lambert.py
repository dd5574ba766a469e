"""Does VTK see what we see? The camera and transfer-function mapping of vtk_peer.py,
checked on a constant-density cube against Beer-Lambert: alpha = 1 - exp(-tau L) with L
the exact chord, colour = alpha times the emitted RGB.

The cube (4^3 unit cells, 5 tetrahedra each) is seen from an oblique direction, so no ray
runs along a face (degenerate_bench.py does that), perspective and orthographic, at up to
three optical depths across the cube. VTK's answer is taken where its rays go and as its
display shows them (vtk_peer.expected_as_displayed); pixels within two of the silhouette
are left out (ZSweep snaps projected vertices to whole pixels, which moves the rim by up
to half a pixel). EME is measured the same way as a control.

    .venv/bin/python -m bench.beer_lambert
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from bench.measure import run_isolated
from bench.renderers import Renderer
from bench.vtk_peer import MAPPERS, expected_as_displayed
from fixtures import constant_medium, meshgen
from fixtures.cameras import look_at, pixel_rays
from fixtures.stress_cases import chord_answer

SIDE = 4
OPTICAL_DEPTHS = (0.25, 1.0, 4.0)  # tau * SIDE
EMISSION = tuple(constant_medium.EMISSION[:3])  # the constant transfer function's RGB
METHODS = ("eme",) + tuple(MAPPERS)  # EME as the control
SIZE = 96


def views():
    centre = np.full(3, SIDE / 2)
    eye = centre + 3.0 * SIDE * np.array([0.83, -0.47, 0.61])
    half = 0.9 * SIDE
    return [
        ("perspective", (look_at(eye, centre), "perspective", SIZE, SIZE, (-0.3, 0.3, -0.3, 0.3))),
        ("orthographic", (look_at(eye, centre), "orthographic", SIZE, SIZE, (-half, half, -half, half))),
    ]


def inside_by(mask: np.ndarray, margin: int) -> np.ndarray:
    """Pixels of `mask` at least `margin` pixels (chessboard distance) from its outside."""
    kept = mask.copy()
    for _ in range(margin):
        padded = np.pad(kept, 1)
        kept = np.logical_and.reduce(
            [
                padded[1 + dy : padded.shape[0] - 1 + dy, 1 + dx : padded.shape[1] - 1 + dx]
                for dy in (-1, 0, 1)
                for dx in (-1, 0, 1)
            ]
        )
    return kept


def measure(method: str, depths: list[float]) -> dict:
    """Alpha and colour errors over the cube's inside, per view and optical depth; runs in
    a child process."""
    points, cells, _ = meshgen.tetrahedra(SIDE, "five")
    rows = []
    for depth in depths:
        tau = depth / SIDE
        renderer = Renderer(method, points, cells, np.full(len(points), 0.5), constant_medium.constant_tf_args(tau))
        answer = chord_answer(lambda o, d: meshgen.box_chord(o, d, [(0, 0, 0)], scale=float(SIDE)), tau, SIDE)
        for name, view in views():
            if method in MAPPERS:
                expected, _ = expected_as_displayed(answer, view)
            else:
                expected, _ = answer(*pixel_rays(*view), view[1])
            rgba = renderer.render(view)[0].astype(np.float64)
            inside = inside_by(expected > 0, 2)
            alpha_error = np.abs(rgba[..., 3] - expected)[inside]
            colour_error = np.abs(rgba[..., :3] - expected[..., None] * np.array(EMISSION))[inside]
            rows.append(
                dict(
                    method=method,
                    view=name,
                    optical_depth=depth,
                    pixels=int(inside.sum()),
                    alpha_max=float(expected[inside].max()),
                    median=float(np.median(alpha_error)),
                    p99=float(np.percentile(alpha_error, 99)),
                    max=float(alpha_error.max()),
                    colour_max=float(colour_error.max()),
                )
            )
    return dict(rows=rows)


def run(methods=METHODS, depths=OPTICAL_DEPTHS) -> dict:
    rows = []
    for method in methods:
        done = run_isolated(measure, method=method, depths=list(depths))
        rows += [dict(method=method, error=done["error"])] if "error" in done else done["rows"]
    for r in rows:
        if "error" in r:
            print(f"beer-lambert {r['method']:11s} ERROR {r['error']}")
        else:
            print(
                f"beer-lambert {r['method']:11s} {r['view']:12s} depth {r['optical_depth']:4.2f}  alpha error median "
                f"{r['median']:.1e} p99 {r['p99']:.1e} max {r['max']:.1e}  colour max {r['colour_max']:.1e}",
                flush=True,
            )
    return dict(side=SIDE, emission=EMISSION, size=SIZE, depths=list(depths), rows=rows)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=Path("/tmp/beer_lambert.json"))
    args = parser.parse_args(argv)
    args.out.write_text(json.dumps(run(), indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
