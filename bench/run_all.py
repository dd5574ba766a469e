"""The whole benchmark, one command: time and memory, scaling, degenerate views, the
VTK mapping check, speed against accuracy, the stress table and anti-aliasing's cost
against its error; then the report.

Writes the machine-readable results (one JSON) and regenerates docs/BENCHMARKS.md and its
charts from them. tools/bench.sh sets up the environment (the core, VTK, matplotlib) and
calls this; `--out-dir DIR` puts all three into DIR (the smoke test does that).

    tools/bench.sh            # full: about half an hour on 2 cores
    tools/bench.sh --quick    # a few minutes: two datasets, small images, fewer cases
    .venv/bin/python -m bench.run_all --quick --out-dir /tmp/bench
    .venv/bin/python -m bench.run_all --report-only     # the report again from the JSON
    .venv/bin/python -m bench.run_all --only accuracy stress   # re-measure two parts, keep the rest

(run from the repository root: bench/ is a package beside fixtures/ and volume_data/)
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time
from pathlib import Path

from bench import (
    accuracy_bench,
    antialiasing_bench,
    axis_view_bench,
    beer_lambert,
    charts,
    core_targets_bench,
    degenerate_bench,
    density_bench,
    report,
    stress_bench,
    vtk_peer,
)
from bench.datasets import CELLS, GENERATED_DATASETS, PAPER_DATASETS, TETRAHEDRAL, available
from bench.measure import REPO, machine_info
from bench.paper_bench import run_cases
from bench.renderers import ALL_METHODS
from fixtures.data import data_dir
from fixtures.methods import tetrahedra_only


@dataclasses.dataclass
class Plan:
    """What a mode measures. Caps keep the slow methods within the time: a method runs
    in the timing run only up to its image size cap, in both runs only on meshes up to
    its cell cap, and renders at most its repeat cap per case."""

    datasets: tuple[str, ...]
    fallback_datasets: tuple[str, ...]  # generated stand-ins where the data folder is absent
    sizes: tuple[int, ...]
    repeat: int
    scaling: tuple[str, ...]
    scaling_size: int
    scaling_repeat: int
    size_caps: dict  # method -> largest image side, in the timing run
    cell_caps: dict  # method -> most cells
    repeat_caps: dict  # method -> most renders per case (VTK: warm ones)
    degenerate_n: int
    axis_view_n: int  # the structured hexahedral grid of the axis-view timing (axis_view_bench)
    axis_view_sizes: tuple[int, ...]
    axis_view_repeat: int
    accuracy_datasets: tuple[str, ...]
    accuracy_size: int
    accuracy_window: int
    accuracy_repeat: int
    stress_cases: tuple[str, ...] | None  # None: all of them
    beer_lambert_depths: tuple[float, ...]
    core_targets: (
        dict  # keyword arguments of core_targets_bench.run (issues #27 and #14; {}: its defaults, the full run)
    )
    density_repeat: int  # renders per case of density_bench (issue #32's density, log range and camera)
    antialiasing: dict  # keyword arguments of antialiasing_bench.run (issue #31: cost against error of sampling)

    def methods(self, dataset: str, size: int | None = None) -> list[str]:
        """The methods that run on `dataset` at `size` (None: the scaling run's size)."""
        inf = float("inf")
        return [
            m
            for m in ALL_METHODS
            if CELLS[dataset] <= self.cell_caps.get(m, inf)
            and (size is None or size <= self.size_caps.get(m, inf))
            and (dataset in TETRAHEDRAL or m in vtk_peer.MAPPERS or not tetrahedra_only(m))
        ]


FULL = Plan(
    datasets=(*PAPER_DATASETS, "fire"),
    fallback_datasets=("grid-1e5", "grid-1e6"),
    sizes=(128, 256, 512, 1024),
    repeat=3,
    scaling=tuple(GENERATED_DATASETS),
    scaling_size=256,
    scaling_repeat=1,
    # VTK's ZSweep takes 13 s an image at 128² on Blunt Fin, 30 s on the Delta Wing and
    # 140 s on the Oxygen Post; at 10^7 cells the baselines' structures take gigabytes.
    size_caps={"vtk-zsweep": 128},
    repeat_caps={"vtk-zsweep": 1, "vtk-raycast": 2},
    cell_caps={"bunyk": 1_100_000, "zsweep": 1_100_000, "vtk-raycast": 1_100_000, "vtk-zsweep": 250_000},
    degenerate_n=8,
    axis_view_n=30,
    axis_view_sizes=(256, 512),
    axis_view_repeat=3,
    # The reference renders a 96² window of the Oxygen Post in minutes.
    accuracy_datasets=(*PAPER_DATASETS, "fire"),
    accuracy_size=512,
    accuracy_window=48,
    accuracy_repeat=1,
    stress_cases=None,
    beer_lambert_depths=beer_lambert.OPTICAL_DEPTHS,
    core_targets={},
    density_repeat=3,
    # The Delta Wing stand-in (generated, not the real wing) left out: the run stays near 15 minutes of CPU.
    antialiasing=dict(datasets=["bluntfin", "combustion", "oxygen", "spx"]),
)
QUICK = Plan(
    datasets=("bluntfin", "combustion"),
    fallback_datasets=("grid-1e4", "grid-1e5"),
    sizes=(128, 256),
    repeat=1,
    scaling=("grid-1e4", "grid-1e5"),
    scaling_size=128,
    scaling_repeat=1,
    size_caps={"vtk-zsweep": 0},
    repeat_caps={},  # ZSweep: in the scaling run only
    cell_caps={"vtk-zsweep": 20_000},
    degenerate_n=4,
    axis_view_n=14,
    axis_view_sizes=(128,),
    axis_view_repeat=1,
    accuracy_datasets=("bluntfin", "fire"),
    accuracy_size=128,
    accuracy_window=32,
    accuracy_repeat=1,
    stress_cases=stress_bench.QUICK_CASES,
    beer_lambert_depths=(1.0,),
    core_targets=core_targets_bench.QUICK,
    density_repeat=1,
    antialiasing=dict(datasets=["bluntfin"], width=320, height=180),
)


def with_fallback(names, fallback, data_dir: Path) -> tuple[list[str], dict]:
    """The names whose files are here; if none are, the generated stand-ins."""
    found, skipped = available(names, data_dir)
    return (found or list(fallback)), skipped


def scaling_plan(plan: Plan) -> list[tuple[str, str, int]]:
    return [(name, m, plan.scaling_size) for name in plan.scaling for m in plan.methods(name)]


def timed(durations: dict, name: str, work):
    start = time.perf_counter()
    print(f"== {name}", flush=True)
    result = work()
    durations[name] = round(time.perf_counter() - start, 1)
    return result


# The parts of the benchmark, in the order they run, and the key of each in the results.
SECTIONS = {
    "timing": "cases",
    "scaling": "scaling",
    "degenerate": "degenerate",
    "axis_views": "axis_views",
    "beer_lambert": "beer_lambert",
    "accuracy": "accuracy",
    "stress": "stress",
    "core_targets": "core_targets",
    "density": "density",
    "antialiasing": "antialiasing",
}


def run(plan: Plan, args, results_path: Path, only: list[str] | None = None) -> dict:
    """Runs every section of `plan`, or, with `only`, those sections again over the results
    already in `results_path`: the others keep what they measured, and the machine table
    names the commit, date and command of each re-measured part."""
    window = vtk_peer.offscreen_window()
    if window is None:
        raise SystemExit(
            "run_all: VTK cannot open an off-screen window (EGL or OSMesa); tools/bench.sh installs "
            "libosmesa6 where it can (apt-get, as root), or set VTK_DEFAULT_OPENGL_WINDOW"
        )
    datasets, skipped = with_fallback(plan.datasets, plan.fallback_datasets, args.data)
    accuracy_sets, accuracy_skipped = with_fallback(plan.accuracy_datasets, plan.fallback_datasets[:1], args.data)
    if only:
        results = json.loads(results_path.read_text())
        if results["mode"] != ("quick" if args.quick else "full"):
            raise SystemExit(
                f"run_all: {results_path} holds a {results['mode']} run: re-measure its parts in that mode"
            )
        results.setdefault("reruns", []).append(
            dict(sections=only, machine=machine_info(args.threads), command=args.command)
        )
    else:
        results = dict(
            machine=machine_info(args.threads),
            command=args.command,
            mode="quick" if args.quick else "full",
            vtk_window=window,
            plan=dataclasses.asdict(plan),
            skipped={**skipped, **accuracy_skipped},
            data_dir=str(args.data),
            durations_s={},
        )
    durations = results["durations_s"]

    def save(key):
        def saver(cases):
            results[key] = cases
            results_path.write_text(json.dumps(results, indent=1))  # partial results survive an interrupt

        return saver

    timing = [(d, m, s) for d in datasets for s in plan.sizes for m in plan.methods(d, s)]
    work = {
        "timing": lambda: run_cases(timing, plan.repeat, args.threads, args.data, save("cases"), plan.repeat_caps),
        "scaling": lambda: run_cases(
            scaling_plan(plan), plan.scaling_repeat, args.threads, args.data, save("scaling"), plan.repeat_caps
        ),
        "degenerate": lambda: degenerate_bench.run(n=plan.degenerate_n),
        # Ratios of one thread's CPU time: steadier than wall clocks on a shared machine.
        "axis_views": lambda: axis_view_bench.run(
            n=plan.axis_view_n, sizes=plan.axis_view_sizes, repeat=plan.axis_view_repeat, threads=1, clock="cpu"
        ),
        "beer_lambert": lambda: beer_lambert.run(depths=plan.beer_lambert_depths),
        "accuracy": lambda: accuracy_bench.run(
            accuracy_sets, plan.accuracy_size, plan.accuracy_window, plan.accuracy_repeat, args.data
        ),
        "stress": lambda: stress_bench.run(names=plan.stress_cases),
        "core_targets": lambda: core_targets_bench.run(
            **plan.core_targets, threads=args.threads, data=args.data, baseline_commit=args.baseline_commit
        ),
        "density": lambda: density_bench.run(
            data=args.data, repeat=plan.density_repeat, baseline_commit=args.baseline_commit
        ),
        "antialiasing": lambda: antialiasing_bench.run(**plan.antialiasing, data=args.data),
    }
    for name, key in SECTIONS.items():
        if not only or name in only:
            results[key] = timed(durations, name, work[name])
    end = results["reruns"][-1]["machine"] if only else results["machine"]
    end["load_average_end"] = os.getloadavg()
    ran = results["cases"] + results["scaling"]
    by_method = {
        m: sorted({c["threads"] for c in ran if c["method"] == m and "threads" in c})
        for m in dict.fromkeys(c["method"] for c in ran)
    }
    results["threads"] = dict(requested=args.threads, by_method=by_method)
    results_path.write_text(json.dumps(results, indent=1))
    return results


def write_report(results: dict, docs_dir: Path) -> None:
    docs_dir.mkdir(parents=True, exist_ok=True)
    figures = charts.draw_all(results, docs_dir)
    (docs_dir / "BENCHMARKS.md").write_text(report.report(results, figures))
    print(f"run_all: wrote {docs_dir / 'BENCHMARKS.md'} and {len(figures)} charts")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="two datasets, 128² and 256², fewer cases")
    parser.add_argument("--out-dir", type=Path, help="put the results JSON, the report and its charts here")
    parser.add_argument("--results", type=Path, default=REPO / "bench" / "results.json")
    parser.add_argument("--docs-dir", type=Path, default=REPO / "docs", help="where BENCHMARKS.md and the charts go")
    parser.add_argument("--threads", type=int, default=0, help="render threads, 0 = all cores")
    parser.add_argument("--data", type=Path, default=data_dir(), help="the shared data folder")
    parser.add_argument("--report-only", action="store_true", help="regenerate the report from --results")
    parser.add_argument(
        "--only",
        nargs="+",
        choices=list(SECTIONS),
        metavar="PART",
        help=f"re-measure only these parts ({', '.join(SECTIONS)}) into --results, keeping the others",
    )
    parser.add_argument(
        "--baseline-commit",
        metavar="REV",
        help="the core_targets and density parts also build and measure the core of REV beside this one",
    )
    parser.add_argument("--command", help="the command to quote in the report (tools/bench.sh passes its own)")
    args = parser.parse_args(argv)
    if args.out_dir:
        args.out_dir.mkdir(parents=True, exist_ok=True)
        args.results, args.docs_dir = args.out_dir / "results.json", args.out_dir
    args.command = args.command or "python -m bench.run_all " + " ".join(argv if argv is not None else sys.argv[1:])
    if args.report_only:
        results = json.loads(args.results.read_text())
    else:
        results = run(QUICK if args.quick else FULL, args, args.results, args.only)
        print(f"run_all: wrote {args.results}")
    write_report(results, args.docs_dir)
    return 0


if __name__ == "__main__":
    sys.exit(main())
