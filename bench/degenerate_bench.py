"""Wrong pixels on degenerate views: a constant-density block of structured tetrahedra seen
exactly along its grid axes, by our four methods and VTK's two mappers.

Seen along an axis, every face that contains the axis is edge-on, and rays run inside face
planes and along edges: in orthographic views every pixel of the footprint has the same
chord, so the image must be one flat value; in perspective views from a lattice point the
centre row and column of rays lie in face planes. Each axis view is rendered twice, with
pixel centres on the lattice (where our rays go) and with pixel corners on it (where
VTK's go, see vtk_peer.py). A pixel is judged where the answer is not ambiguous (a ray
grazing the outside, fixtures.stress_cases.grazing_rays) and the answer around it is
flat (off the footprint's rim, where a half-pixel shift changes everything); it is wrong
when it misses the answer by more than 1/255 (VTK: 2/255, its images are 8-bit and
truncated) or, for ours, when the traversal failed.

    .venv/bin/python -m bench.degenerate_bench [--quick]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from bench import vtk_peer
from bench.measure import run_isolated
from bench.renderers import ALL_METHODS, Renderer
from bench.vtk_peer import MAPPERS
from fixtures import meshgen
from fixtures.cameras import axis_view, pixel_rays
from fixtures.constant_medium import TAU, constant_tf_args
from fixtures.stress_cases import chord_answer

SPLITS = ("five", "six")
PIXELS_PER_CELL = 8
TOLERANCE = 1.0 / 255.0
FLAT = 0.02  # the answer varies less than this around a judged pixel


def views(n: int) -> list[tuple[str, tuple]]:
    """(name, (cam_to_world, projection, width, height, frame)) of the axis views of the
    n^3 block [0, n]^3, each with pixel centres and with pixel corners on the lattice."""
    pixel = 1.0 / PIXELS_PER_CELL
    found = []
    for axis in range(3):
        # Orthographic: camera X and Y are world axes through the origin, so frame
        # coordinates are world coordinates; centres at -1 + k/8 hit every lattice plane.
        count = (n + 2) * PIXELS_PER_CELL + 1
        cam = axis_view(axis, 1.0, n + 5.0, np.zeros(3))
        for where, shift in (("centres", -pixel / 2), ("corners", 0.0)):
            lo = -1.0 + shift
            found.append(
                (
                    f"axis {axis} orthographic, pixel {where} on the lattice",
                    (cam, "orthographic", count, count, (lo, lo + count * pixel, lo, lo + count * pixel)),
                )
            )
        # Perspective from a lattice point on the block's axis: pixel directions on
        # multiples of 1/64, the centre row and column in face planes.
        centre = np.full(3, n / 2.0)
        centre[axis] = 0.0
        # The near face is 5 away: the frame covers it with a cell to spare.
        step, count = 1.0 / 64.0, 2 * int(np.ceil((n / 2 + 1) / 5 * 64)) + 1
        cam = axis_view(axis, 1.0, n + 5.0, centre)
        for where, shift in (("centres", -step / 2), ("corners", 0.0)):
            lo = -(count // 2) * step + shift
            found.append(
                (
                    f"axis {axis} perspective, pixel {where} on the lattice",
                    (cam, "perspective", count, count, (lo, lo + count * step, lo, lo + count * step)),
                )
            )
    return found


def flat_around(expected: np.ndarray) -> np.ndarray:
    """Pixels whose 3x3 neighbourhood of answers spans less than FLAT."""
    padded = np.pad(expected, 1, mode="edge")
    shifted = np.stack(
        [
            padded[1 + dy : padded.shape[0] - 1 + dy, 1 + dx : padded.shape[1] - 1 + dx]
            for dy in (-1, 0, 1)
            for dx in (-1, 0, 1)
        ]
    )
    return shifted.max(axis=0) - shifted.min(axis=0) < FLAT


def judge(alpha, expected, ambiguous, failed, quantum) -> dict:
    judged = ~ambiguous & flat_around(expected)
    error = np.abs(alpha - expected)
    wrong = (judged & (error > TOLERANCE + quantum)) | failed
    footprint = judged & (expected > 0)
    return dict(
        judged=int(judged.sum()),
        wrong=int(wrong.sum()),
        failed=int(failed.sum()),
        max_error=float(error[judged].max(initial=0.0)),
        levels=int(np.unique(np.round(alpha[footprint] * 255)).size),
    )


def measure(methods: list[str], n: int) -> list[dict]:
    """Every view of both splits with each of `methods`, all ours or all VTK's (they share
    where their rays go, so the answers are computed once); runs in a child process."""
    rows = {method: [] for method in methods}
    for split in SPLITS:
        points, cells, _ = meshgen.tetrahedra(n, split)
        # The block is one box of side n: its chord is one slab test, not n^3 of them.
        answer = chord_answer(lambda o, d: meshgen.box_chord(o, d, [(0, 0, 0)], scale=float(n)), TAU, n)
        scalars = np.full(len(points), 0.5)
        renderers = [Renderer(method, points, cells, scalars, constant_tf_args(TAU)) for method in methods]
        for name, view in views(n):
            if methods[0] in MAPPERS:
                expected, ambiguous = vtk_peer.expected_as_displayed(answer, view)
            else:
                expected, ambiguous = answer(*pixel_rays(*view), view[1])
            for renderer in renderers:
                rgba, failed, quantum = renderer.render(view)
                rows[renderer.method].append(
                    dict(
                        split=split,
                        view=name,
                        projection=view[1],
                        **judge(rgba[..., 3], expected, ambiguous, failed, quantum),
                    )
                )
    return dict(results=[dict(method=method, n=n, rows=rows[method]) for method in methods])


def summary(result: dict) -> dict:
    """Totals of one method over its views; orthographic levels: the most distinct 8-bit
    values in one footprint that should be flat."""
    rows = result.get("rows", [])
    return dict(
        method=result["method"],
        error=result.get("error"),
        views=len(rows),
        judged=sum(r["judged"] for r in rows),
        wrong=sum(r["wrong"] for r in rows),
        failed=sum(r["failed"] for r in rows),
        max_error=max((r["max_error"] for r in rows), default=None),
        levels=max((r["levels"] for r in rows if r["projection"] == "orthographic"), default=None),
    )


def run(methods=ALL_METHODS, n: int = 8) -> dict:
    """Ours in one child process, each VTK mapper in its own (a crash loses one column)."""
    groups = [[m for m in methods if m not in MAPPERS]] + [[m] for m in methods if m in MAPPERS]
    results = []
    for group in filter(None, groups):
        done = run_isolated(measure, methods=group, n=n)
        results += [dict(method=m, error=done["error"]) for m in group] if "error" in done else done["results"]
    for s in map(summary, results):
        print(
            f"degenerate {s['method']:11s} "
            + (
                f"ERROR {s['error']}"
                if s["error"]
                else f"wrong {s['wrong']:6d} of {s['judged']:7d} judged, failed {s['failed']}, max error {s['max_error']:.2e}, "
                f"flat footprint levels {s['levels']}"
            ),
            flush=True,
        )
    return dict(
        n=n,
        splits=list(SPLITS),
        pixels_per_cell=PIXELS_PER_CELL,
        tau=TAU,
        results=results,
        summary=[summary(r) for r in results],
    )


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="a 4^3 block instead of 8^3")
    parser.add_argument("--methods", nargs="+", choices=ALL_METHODS, default=list(ALL_METHODS))
    parser.add_argument("--out", type=Path, default=Path("/tmp/degenerate_bench.json"))
    args = parser.parse_args(argv)
    args.out.write_text(json.dumps(run(args.methods, 4 if args.quick else 8), indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
