"""The tables of the core's speed and memory targets (issues #27 and #14) in docs/BENCHMARKS.md:
each row of the issue's table with its value on the baseline core (the core before a
change, measured beside this one: run_all --baseline-commit REV) and on this one, the
profile's top entries and the speed-up from 1 to 2 threads.
"""

from __future__ import annotations

import dataclasses
from typing import Callable

MIB = 2**20


def _side(part: dict, value: Callable[[dict], float]) -> list[float]:
    return [value(case) for case in part.get("side_by_side", []) if "error" not in case]


def _per_tet(part: dict, value: Callable[[dict], float]) -> list[float]:
    """`value` of every generated grid and of the 10^8-tet mesh, where measured."""
    meshes = [*part.get("builds", []), part.get("large_mesh") or {}]
    return [value(mesh) for mesh in meshes if "cells" in mesh]


def _time_ratio(method: str, other: str):
    return lambda part: _side(part, lambda c: c["render_s"][method] / c["render_s"][other])


@dataclasses.dataclass(frozen=True)
class Row:
    label: str
    values: Callable[[dict], list[float]]
    target: float
    at_most: bool  # the target is an upper bound (else a lower one)
    unit: str  # a format of one value

    def text(self, values: list[float]) -> str:
        if not values:
            return "not measured"
        low, high = self.unit.format(min(values)), self.unit.format(max(values))
        return low if low == high else f"{low} – {high}"

    def worst(self, values: list[float]) -> float:
        return max(values) if self.at_most else min(values)

    def met(self, values: list[float]) -> bool | None:
        if not values:
            return None
        worst = self.worst(values)
        return worst <= self.target if self.at_most else worst >= self.target

    def verdict(self, values: list[float]) -> str:
        met = self.met(values)
        if met is None:
            return "not measured"
        if met:
            return "**met**"
        factor = self.worst(values) / self.target if self.at_most else self.target / self.worst(values)
        return f"**missed** ({factor:.1f}× off at the worst)"


def _large_mesh_ns_per_step(part: dict) -> list[float]:
    """The 10^8-tet render's nanoseconds a cell step on each thread."""
    mesh = part.get("large_mesh") or {}
    return [1e9 * mesh["render_s"] * mesh["threads"] / mesh["cell_steps"]] if "cell_steps" in mesh else []


def _addon_path_peak(part: dict) -> list[float]:
    """The add-on's path's peak (the read's or the build's, the higher) over the mesh's structures."""
    path = part.get("addon_path") or {}
    return [max(path["read_peak"], path["build_peak"]) / path["bytes"]] if "bytes" in path else []


def _instructions_per_step(part: dict) -> list[float]:
    profile = part.get("profile") or {}
    return [profile["instructions"] / profile["cell_steps"]] if profile.get("cell_steps") else []


# Issue #27's table first (its wording), then the rows of issue #14's that are not in it.
ROWS = (
    Row("EME time / VTK ray-cast mapper time", _time_ratio("eme", "vtk-raycast"), 0.30, True, "{:.2f}"),
    Row(
        "EME cell steps per second per core",
        lambda p: _side(p, lambda c: c["eme_steps_per_s_per_thread"] / 1e6),
        30,
        False,
        "{:.1f} M",
    ),
    Row("EME instructions a cell step (the profile's render)", _instructions_per_step, 550, True, "{:,.0f}"),
    Row(
        "EME from 1 to 2 threads (speed-up)",
        lambda p: [r["speedup"] for r in p.get("thread_speedup", []) if "speedup" in r],
        1.9,
        False,
        "{:.2f}",
    ),
    Row("10^8 tets, 256²: ns a cell step on each thread", _large_mesh_ns_per_step, 130, True, "{:.0f} ns"),
    Row(
        "peak memory of the add-on's own path (reader → VolumeData → Mesh) at 10^8 tets, over its structures",
        _addon_path_peak,
        1.3,
        True,
        "{:.2f}×",
    ),
    Row(
        "a new transfer function before the first pixel, 1 thread (the benchmark's and Viridis, linear and log)",
        lambda p: (
            [1e3 * s for s in p["transfer_function"]["seconds"].values()]
            if "seconds" in p.get("transfer_function", {})
            else []
        ),
        30,
        True,
        "{:.0f} ms",
    ),
    Row("EME time / our Bunyk time (#14)", _time_ratio("eme", "bunyk"), 1.0, True, "{:.2f}"),
    Row("ME time / our Bunyk time (#14)", _time_ratio("me", "bunyk"), 1.0, True, "{:.2f}"),
    Row(
        "EME structures per tetrahedron, all in (bytes_total / cells), 10^6–10^8 tets (#14)",
        lambda p: _per_tet(p, lambda m: m["bytes_total"] / m["cells"]),
        32,
        True,
        "{:.0f} B",
    ),
    Row(
        "ME structures / Bunyk structures (#14)",
        lambda p: _side(p, lambda c: c["bytes_total"]["me"] / c["bytes_total"]["bunyk"]),
        0.6,
        True,
        "{:.2f}",
    ),
    Row(
        "mesh build per tetrahedron (build_s / cells) (#14)",
        lambda p: _per_tet(p, lambda m: 1e9 * m["build_s"] / m["cells"]),
        100,
        True,
        "{:.0f} ns",
    ),
    Row(
        "peak memory of a process building and rendering 10^8 tets, over its structures (#14)",
        lambda p: (
            [p["large_mesh"]["peak_rss_mb"] * MIB / p["large_mesh"]["bytes_total"]]
            if "cells" in p.get("large_mesh", {})
            else []
        ),
        1.3,
        True,
        "{:.2f}×",
    ),
)


def targets_table(now: dict | None, commit: str | None) -> str:
    """The issue's rows: on the baseline core (if measured), on this run's, the target."""
    if not now:
        return "*The core_targets part did not run.*"
    then = now.get("baseline")
    before = f"before ({then['label']})" if then else "before (not measured in this run)"
    head = f"| | {before} | now ({(commit or 'this run')[:7]}) | target | |\n|---|---|---|---|---|\n"
    lines = []
    for row in ROWS:
        old, new = (row.values(then) if then else []), row.values(now)
        sign = "≤" if row.at_most else "≥"
        lines.append(
            f"| {row.label} | {row.text(old)} | {row.text(new)} | {sign} {row.unit.format(row.target)} | "
            f"{row.verdict(new)} |"
        )
    return head + "\n".join(lines)


def large_mesh_line(now: dict | None) -> str:
    mesh = (now or {}).get("large_mesh") or {}
    if "cells" not in mesh:
        return "*The 10^8-tetrahedron mesh was not measured in this run.*"
    return (
        f"{mesh['cells']:,} tetrahedra: build {mesh['build_s']:.1f} s, render (256², {mesh['threads']} threads) "
        f"{mesh['render_s']:.1f} s, structures {mesh['bytes_total'] / 2**30:.2f} GiB, the caller's arrays "
        f"{mesh['input_bytes'] / 2**30:.2f} GiB, peak RSS of the process {mesh['peak_rss_mb'] / 1024:.2f} GiB."
    )


def addon_path_line(now: dict | None) -> str:
    runs = [
        (name, part.get("addon_path") or {})
        for name, part in (("before", (now or {}).get("baseline") or {}), ("now", now or {}))
    ]
    runs = [(name, path) for name, path in runs if "bytes" in path]
    if not runs:
        return "*The add-on's path at 10^8 tetrahedra was not measured in this run.*"
    return (
        f"The add-on's path over {runs[-1][1]['cells']:,} tetrahedra (a zlib .vtu, Int32 cells, Float32 points and field): "
        + "; ".join(
            f"{name}, {' and '.join(path['dtypes'])} to the core, structures {path['bytes'] / MIB:,.0f} MiB, read peak "
            f"{path['read_peak'] / MIB:,.0f} MiB ({path['read_peak'] / path['bytes']:.2f}×), build peak "
            f"{path['build_peak'] / MIB:,.0f} MiB ({path['build_peak'] / path['bytes']:.2f}×)"
            for name, path in runs
        )
        + "."
    )


def profile_table(now: dict | None) -> str:
    profile = (now or {}).get("profile") or {}
    if "entries" not in profile:
        return f"*No profile in this run ({profile.get('error', 'not run')}).*"
    head = (
        f"EME on {profile['dataset']} at {profile['size']}², one thread, {profile['instructions'] / 1e9:.2f} billion "
        f"instructions in the render:\n\n| share of the render's instructions | function (with what is inlined into it) |\n|---|---|\n"
    )
    return head + "\n".join(f"| {100 * e['share']:.1f}% | `{e['where']}` |" for e in profile["entries"])


def speedup_line(now: dict | None) -> str:
    runs = [r for r in (now or {}).get("thread_speedup", []) if "speedup" in r]
    if not runs:
        return "*The thread speed-up was not measured in this run.*"
    return (
        "EME from 1 to 2 threads: "
        + ", ".join(
            f"{r['dataset']} {r['size']}² {r['speedup']:.2f}× ({r['render_s']['1']:.2f} s → {r['render_s']['2']:.2f} s)"
            for r in runs
        )
        + "."
    )
