"""The failure table of the stability issue: wrong pixels and max alpha error per stress
case (fixtures/stress_cases.py's cases and views, which tests/test_stress.py checks) for
the core's ray casters and VTK's two mappers.

Every case is a constant medium with an analytic answer (fixtures.stress_cases). A pixel is judged
where that answer is not ambiguous and is flat around it (degenerate_bench.judge: off the
silhouette's rim, where VTK's half-pixel shift and resampling change the answer); it is
wrong when it misses by more than 1/255 (VTK, 8-bit: 2/255) or its traversal failed.
VTK's answer is taken where its rays go, as its display shows them
(vtk_peer.expected_as_displayed). Bunyk (ours and VTK's ray caster) takes tetrahedra
only: ours is not run on other cells, VTK's gets them split by vtkDataSetTriangleFilter.

    .venv/bin/python -m bench.stress_bench [--quick] [--methods M ...] [--cases CASE ...]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from bench.degenerate_bench import judge
from bench.measure import run_isolated
from bench.renderers import ALL_METHODS, Renderer
from bench.report_tables import stress_table
from bench.vtk_peer import MAPPERS, expected_as_displayed
from fixtures.constant_medium import constant_tf_args
from fixtures.methods import tetrahedra_only
from fixtures.stress_cases import CASES, KNOWN

QUICK_CASES = ("tets 5/hex", "delaunay slivers", "wedges+pyramids")


def takes(method: str, case) -> bool:
    return case.tetrahedral or method in MAPPERS or not tetrahedra_only(method)


def zoomed_in(view, points) -> bool:
    """A view whose pixels are under 1e-4 of the mesh across (the aimed 3x3 views, 1e-7
    wide). VTK's ZSweep scan-converts every projected face across its extent, which such a
    view blows up to ~1e8 pixels: one render takes minutes, so ZSweep is not run on them."""
    cam_to_world, projection, width, _, (left, right, _, _) = view
    extent = float(np.ptp(points, axis=0).max())
    pixel = (right - left) / width
    if projection == "perspective":
        pixel *= float(np.linalg.norm(np.asarray(cam_to_world)[:3, 3] - points.mean(axis=0)))
    return pixel < 1e-4 * extent


SKIPPED_VIEWS = {"vtk-zsweep": zoomed_in}


def measure(methods: list[str], names: list[str]) -> dict:
    """{case: {method: totals over its views}} for `methods`, all ours or all VTK's (they
    share where their rays go); runs in a child process."""
    table = {}
    for name in names:
        case = CASES[name]
        points, cells, *types_and_offsets = case.mesh_arrays
        row = {}
        for method in (m for m in methods if takes(m, case)):
            try:
                renderer = Renderer(
                    method,
                    points,
                    cells,
                    np.full(len(points), 0.5),
                    constant_tf_args(case.tau),
                    *types_and_offsets,
                    **({} if method in MAPPERS else case.mesh_options),
                )
            except ValueError as exc:
                row[method] = dict(error=str(exc))
                continue
            row[method] = dict(views=0, skipped_views=0, judged=0, wrong=0, failed=0, max_error=0.0)
            skip = SKIPPED_VIEWS.get(method, lambda view, points: False)
            for index, view in enumerate(case.views):
                if skip(view, points):
                    row[method]["skipped_views"] += 1
                    continue
                if method in MAPPERS:
                    expected, ambiguous = expected_as_displayed(case.answer, view)
                else:
                    expected, ambiguous = case.answers[index]
                rgba, failed, quantum = renderer.render(view)
                counts = judge(rgba[..., 3].astype(np.float64), expected, ambiguous, failed, quantum)
                totals = row[method]
                totals["views"] += 1
                for key in ("judged", "wrong", "failed"):
                    totals[key] += counts[key]
                totals["max_error"] = max(totals["max_error"], counts["max_error"])
        table[name] = row
    return dict(table=table)


def run(methods=ALL_METHODS, names=None) -> dict:
    """Ours in one child process, each VTK mapper in its own; a mapper that crashes is
    rerun case by case, so that the crash is pinned on its case."""
    names = list(names or CASES)
    table = {name: {} for name in names}
    groups = [[m for m in methods if m not in MAPPERS]] + [[m] for m in methods if m in MAPPERS]
    for group in filter(None, groups):
        done = run_isolated(measure, methods=group, names=names)
        if "error" in done:
            print(f"stress: {group} crashed ({done['error']}); rerunning case by case", file=sys.stderr)
            for name in names:
                one = run_isolated(measure, methods=group, names=[name])
                table[name].update(
                    {m: dict(error=one["error"]) for m in group} if "error" in one else one["table"][name]
                )
        else:
            for name, row in done["table"].items():
                table[name].update(row)
        print(f"stress: {', '.join(group)} done", flush=True)
    return dict(methods=list(methods), tolerance="1/255 (VTK 2/255)", table=table, known=known_bugs(names))


def known_bugs(names) -> dict:
    """The stress suite's open core bugs (fixtures.stress_cases.KNOWN), by case: {case: {method: reason}}."""
    known = {}
    for (name, method), reason in KNOWN.items():
        if name in names:
            known.setdefault(name, {})[method] = reason
    return known


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help=f"only {', '.join(QUICK_CASES)}")
    parser.add_argument("--methods", nargs="+", choices=ALL_METHODS, default=list(ALL_METHODS))
    parser.add_argument(
        "--cases", nargs="+", choices=list(CASES), metavar="CASE", help="only these cases (default: all)"
    )
    parser.add_argument("--out", type=Path, default=Path("/tmp/stress_bench.json"))
    args = parser.parse_args(argv)
    stress = run(args.methods, QUICK_CASES if args.quick else args.cases)
    args.out.write_text(json.dumps(stress, indent=1))
    print(stress_table(stress))
    return 0


if __name__ == "__main__":
    sys.exit(main())
