"""The Markdown tables of docs/BENCHMARKS.md, each from one part of run_all.py's results.

Timing tables: per dataset, method and image size; the paper's Tables 3-7 (ME and EME as
a percentage of Bunyk and of ZSweep, ours beside the paper's) and Table 2 (Bunyk's failed
pixels); EME against VTK's mappers; bytes per data structure; EME relative to ME; how the
total bytes grow from 128^2 to 1024^2, which is the paper's main argument for EME
(section 3.2: no Faces_VEC, whose size depends on how many faces the rays hit). Then the
scaling, accuracy, degenerate-view, stress and Beer-Lambert tables.
"""

from __future__ import annotations

from bench.paper_reference import PAPER_BAD_PIXELS, PAPER_RATIOS
from fixtures.methods import ROBUST_METHODS

MIB = 2**20
# Every method's label, in the order of the tables' rows: the paper's (ME first), then VTK's.
LABELS = {
    "me": "ME",
    "eme": "EME",
    "bunyk": "BUNYK",
    "zsweep": "ZSWEEP",
    "vtk-raycast": "VTK ray cast",
    "vtk-zsweep": "VTK ZSweep",
}
METHOD_ORDER = list(LABELS)


def table(header: list[str], rows: list[list]) -> str:
    if not rows:
        return "Nothing of this was measured in this run."
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(str(cell) for cell in row) + " |" for row in rows]
    return "\n".join(lines)


def mib(n) -> str:
    return f"{n / MIB:.2f}" if n is not None else "-"


def by_dataset(cases: list[dict]) -> dict[str, list[dict]]:
    grouped: dict[str, list[dict]] = {}
    for case in cases:
        if "error" not in case:
            grouped.setdefault(case["title"], []).append(case)
    for group in grouped.values():
        group.sort(key=lambda c: (c["size"], METHOD_ORDER.index(c["method"])))
    return grouped


def keyed(cases: list[dict]) -> dict[tuple[str, int], dict]:
    return {(c["method"], c["size"]): c for c in cases}


def _loads(loads) -> str:
    return ", ".join(f"{x:.2f}" for x in loads) if loads else "not recorded"


def _builds(cases: list[dict]) -> str:
    builds = sorted({c["core_build"] for c in cases if "core_build" in c})
    if len(builds) > 1:
        return f"MIXED, the core was rebuilt during the run: {', '.join(builds)}"
    return builds[0] if builds else "not recorded"


def machine_table(results: dict, threads: str) -> str:
    m = results["machine"]
    commit = _commit(m)
    durations = ", ".join(f"{name} {seconds:.0f} s" for name, seconds in results.get("durations_s", {}).items())
    rows = [
        ["CPU", f"{m['cpu']}, {m['cores']} cores ({m['cores_available']} available), {m['memory_gb']} GiB RAM"],
        ["render threads", threads],
        [
            "software",
            f"{m['os']}, Python {m['python']}, numpy {m['numpy']}, cellcast_core {m['cellcast_core']}, "
            f"VTK {m.get('vtk')} ({results.get('vtk_window')} off-screen)",
        ],
        ["commit", commit],
        ["core build (hash of the extension module)", _builds(results.get("cases", []) + results.get("scaling", []))],
        ["date", m["date"]],
        [
            "load average (1, 5, 15 min) at start / end",
            f"{_loads(m.get('load_average_start'))} / {_loads(m.get('load_average_end'))}",
        ],
        ["time per part", durations or "not recorded"],
        ["command", f"`{results['command']}`"],
    ]
    for rerun in results.get("reruns", []):
        r = rerun["machine"]
        rows.append(
            [
                f"re-measured: {', '.join(rerun['sections'])}",
                f"commit {_commit(r)}, {r['date']}, load average {_loads(r.get('load_average_start'))} / "
                f"{_loads(r.get('load_average_end'))}, `{rerun['command']}`",
            ]
        )
    skipped = "".join(f"\n\nSkipped: {name}: {why}" for name, why in results.get("skipped", {}).items())
    return table(["", ""], rows) + skipped


def _commit(machine: dict) -> str:
    return (machine["git_commit"] or "no commit yet") + (" (uncommitted changes)" if machine["git_dirty"] else "")


def _dash(value, fmt: str) -> str:
    return format(value, fmt) if value is not None else "-"


def time_tables(grouped: dict[str, list[dict]]) -> str:
    header = [
        "size",
        "method",
        "threads",
        "build s",
        "render s median (min-max)",
        "cell steps",
        "M steps/s",
        "structures MiB",
        "peak RSS MiB (above loaded)",
        "failed px",
        "load avg",
    ]
    parts = []
    for dataset, cases in grouped.items():
        first = next((c for c in cases if c["flat_cells"] is not None), cases[0])
        rows = [
            [
                f"{c['size']}²",
                LABELS[c["method"]],
                c["threads"],
                f"{c['build_s']:.3f}",
                f"{c['render_s']['median']:.3f} ({c['render_s']['min']:.3f}-{c['render_s']['max']:.3f})",
                _dash(c["cell_steps"], ","),
                _dash(c["cell_steps_per_s"] and c["cell_steps_per_s"] / 1e6, ".1f"),
                mib(c["bytes_total"]),
                f"{c['peak_rss_mb']:.0f} ({c['render_rss_mb']:.0f})",
                _dash(c["failed_pixels"], "d"),
                f"{c['load_average_1min']:.1f}",
            ]
            for c in cases
        ]
        flat = f" ({first['flat_cells']:,} flat)" if first["flat_cells"] else ""
        title = (
            f"### {dataset}: {first['vertices']:,} vertices, {first['cells']:,} cells{flat}, "
            f"{first['repeat']} run(s) per case"
        )
        parts.append(title + "\n\n" + table(header, rows))
    return "\n\n".join(parts)


def bytes_tables(grouped: dict[str, list[dict]]) -> str:
    parts = []
    for dataset, cases in grouped.items():
        cases = [c for c in cases if c["bytes"] is not None]
        structures = list(dict.fromkeys(name for c in cases for name in c["bytes"]))
        rows = [
            [f"{c['size']}²", LABELS[c["method"]]]
            + [mib(c["bytes"].get(s)) for s in structures]
            + [f"{c['faces_created']:,}" if c.get("faces_created") is not None else "-"]
            for c in cases
        ]
        header = ["size", "method"] + structures + ["faces created (ME)"]
        parts.append(f"### {dataset} (MiB; image is not in the totals)\n\n" + table(header, rows))
    return "\n\n".join(parts)


def ratios(cases: list[dict], size: int, method: str) -> list[float] | None:
    """(time % Bunyk, time % ZSweep, memory % Bunyk, memory % ZSweep) of `method`, or None."""
    by_key = keyed(cases)
    ours, bunyk, zsweep = by_key.get((method, size)), by_key.get(("bunyk", size)), by_key.get(("zsweep", size))
    if not (ours and bunyk and zsweep):
        return None
    return [
        100 * ours["render_s"]["median"] / bunyk["render_s"]["median"],
        100 * ours["render_s"]["median"] / zsweep["render_s"]["median"],
        100 * ours["bytes_total"] / bunyk["bytes_total"],
        100 * ours["bytes_total"] / zsweep["bytes_total"],
    ]


def paper_ratio_tables(grouped: dict[str, list[dict]]) -> str:
    """Tables 3-7: ME and EME time and memory as % of BUNYK and ZSweep, ours (the paper's)."""
    parts = []
    for dataset, cases in grouped.items():
        paper = PAPER_RATIOS.get(dataset)
        if paper is None:
            continue
        rows = []
        for size in sorted({c["size"] for c in cases}):
            for index, method in enumerate(("me", "eme")):
                mine = ratios(cases, size, method)
                if mine is None:
                    continue
                theirs = paper.get(size, (None, None))[index]
                rows.append(
                    [f"{size}²", LABELS[method]]
                    + [f"{m:.0f}% ({t}%)" if theirs else f"{m:.0f}%" for m, t in zip(mine, theirs or [None] * 4)]
                )
        if rows:
            header = ["size", "method", "time % BUNYK", "time % ZSweep", "memory % BUNYK", "memory % ZSweep"]
            parts.append(f"### {dataset} (ours, the paper's in brackets)\n\n" + table(header, rows))
    return "\n\n".join(parts) if parts else "No paper dataset was run with the baselines."


def bad_pixels_table(grouped: dict[str, list[dict]]) -> str:
    """Table 2: pixels Bunyk failed to render, ours (the paper's); ME, EME and ZSweep's sum."""
    rows = []
    sizes = sorted({c["size"] for cases in grouped.values() for c in cases})
    for dataset, cases in grouped.items():
        by_key = keyed(cases)
        if not any(("bunyk", size) in by_key for size in sizes):
            continue
        others = sum(by_key[(m, s)]["failed_pixels"] for m in ROBUST_METHODS for s in sizes if (m, s) in by_key)
        paper = {size: "-" if count is None else count for size, count in PAPER_BAD_PIXELS.get(dataset, {}).items()}
        rows.append(
            [dataset]
            + [
                f"{by_key[('bunyk', s)]['failed_pixels']} ({paper.get(s, '-')})" if ("bunyk", s) in by_key else "-"
                for s in sizes
            ]
            + [others]
        )
    if not rows:
        return "Bunyk was not run."
    return table(["dataset"] + [f"BUNYK {size}²" for size in sizes] + ["ME + EME + ZSweep, all sizes"], rows)


def peer_table(grouped: dict[str, list[dict]]) -> str:
    """EME against each VTK mapper: time and peak RSS above the loaded data, as ratios."""
    rows = []
    for dataset, cases in grouped.items():
        by_key = keyed(cases)
        for size in sorted({c["size"] for c in cases}):
            eme = by_key.get(("eme", size))
            for peer in ("vtk-raycast", "vtk-zsweep"):
                other = by_key.get((peer, size))
                if not (eme and other):
                    continue
                rows.append(
                    [
                        dataset,
                        f"{size}²",
                        LABELS[peer],
                        f"{eme['render_s']['median']:.3f} / {other['render_s']['median']:.3f}",
                        f"{100 * eme['render_s']['median'] / other['render_s']['median']:.0f}%",
                        f"{eme['build_s']:.3f} / {other['build_s']:.3f}",
                        f"{eme['render_rss_mb']:.0f} / {other['render_rss_mb']:.0f}",
                        f"{100 * eme['render_rss_mb'] / max(other['render_rss_mb'], 1e-9):.0f}%",
                    ]
                )
    header = [
        "dataset",
        "size",
        "peer",
        "render s EME / peer",
        "EME time % peer",
        "build s EME / peer",
        "peak RSS above loaded MiB, EME / peer",
        "EME memory % peer",
    ]
    return table(header, rows)


def eme_vs_me_table(grouped: dict[str, list[dict]]) -> str:
    rows = []
    for dataset, cases in grouped.items():
        by_key = keyed(cases)
        for size in sorted({c["size"] for c in cases}):
            me, eme = by_key.get(("me", size)), by_key.get(("eme", size))
            if me and eme:
                rows.append(
                    [
                        dataset,
                        f"{size}²",
                        f"{100 * eme['render_s']['median'] / me['render_s']['median']:.0f}%",
                        f"{100 * eme['bytes_total'] / me['bytes_total']:.0f}%",
                    ]
                )
    return table(["dataset", "size", "EME time / ME time", "EME bytes / ME bytes"], rows)


def growth(cases: list[dict], method: str, without: tuple[str, ...] = ()) -> tuple[float, float] | None:
    """(bytes at the smallest size, at the largest) of `method`, less the structures
    `without`, or None."""
    mine = sorted((c for c in cases if c["method"] == method and c["bytes_total"] is not None), key=lambda c: c["size"])

    def total(case):
        return case["bytes_total"] - sum(case["bytes"].get(name, 0) for name in without)

    return (total(mine[0]), total(mine[-1])) if len(mine) > 1 else None


def growth_table(grouped: dict[str, list[dict]]) -> str:
    sizes = sorted({c["size"] for cases in grouped.values() for c in cases})
    small, large = sizes[0], sizes[-1]
    rows = []
    for dataset, cases in grouped.items():
        row = [dataset]
        for method in ("eme", "me", "zsweep"):
            pair = growth(cases, method)
            row += [mib(pair[0]), mib(pair[1]), f"{100 * (pair[1] - pair[0]) / pair[0]:+.1f}%"] if pair else ["-"] * 3
        rows.append(row)
    header = ["dataset"] + [
        f"{LABELS[m]} {s}" for m in ("eme", "me", "zsweep") for s in (f"{small}² MiB", f"{large}² MiB", "change")
    ]
    return table(header, rows)


def errors_table(cases: list[dict]) -> str:
    failed: dict[tuple[str, str], list[str]] = {}
    for c in cases:
        if "error" in c:
            failed.setdefault((c["title"], c["error"]), []).append(f"{LABELS[c['method']]} {c['size']}²")
    if not failed:
        return "No case was refused or crashed."
    return table(
        ["dataset", "cases", "error"], [[title, ", ".join(which), error] for (title, error), which in failed.items()]
    )


def scaling_table(cases: list[dict]) -> str:
    cases = sorted((c for c in cases if "error" not in c), key=lambda c: (c["cells"], METHOD_ORDER.index(c["method"])))
    rows = [
        [
            f"{c['cells']:,}",
            LABELS[c["method"]],
            c["threads"],
            f"{c['mesh_s'] + c['build_s']:.2f}",
            f"{c['render_s']['median']:.3f}",
            _dash(c["cell_steps_per_s"] and c["cell_steps_per_s"] / 1e6, ".1f"),
            mib(c["bytes_total"]),
            f"{c['peak_rss_mb']:.0f}",
        ]
        for c in cases
    ]
    header = [
        "cells",
        "method",
        "threads",
        "build s (VTK: conversion + cold - warm)",
        "render s",
        "M steps/s",
        "structures MiB",
        "peak RSS MiB",
    ]
    return table(header, rows)


def accuracy_table(rows: list[dict]) -> str:
    body = [
        [
            r["title"],
            LABELS[r["method"]],
            r["integration"],
            r["interpolation"] + (" (default)" if r.get("default") else ""),
            f"{r['render_s']:.3f}",
            f"{r['error']['max_abs']:.2e}",
            f"{r['error']['rms']:.2e}",
            f"{100 * r['error']['over_1_255']:.2f}%",
        ]
        for r in rows
    ]
    size = rows[0]["size"] if rows else "?"
    header = [
        "dataset",
        "method",
        "integration",
        "interpolation",
        f"render s at {size}²",
        "max error",
        "RMS error",
        "pixels off > 1/255",
    ]
    return table(header, body)


def rule_table(rule: dict) -> str:
    rows = [
        [r["integration"], f"{r['render_s']:.3f}", f"{r['max_error']:.2e}", "yes" if r["max_error"] < 1 / 255 else "no"]
        for r in rule["rules"]
    ]
    return table(
        ["integration (EME, faces)", "render s, sum over datasets", "max error, worst dataset", "under 1/255"], rows
    )


def degenerate_table(degenerate: dict) -> str:
    rows = []
    for s in degenerate["summary"]:
        if s.get("error"):
            rows.append([LABELS[s["method"]], "-", "-", "-", "-", s["error"]])
        else:
            rows.append(
                [
                    LABELS[s["method"]],
                    s["views"],
                    f"{s['judged']:,}",
                    f"{s['wrong']:,}",
                    f"{s['failed']:,}",
                    f"{s['max_error']:.2e}",
                    s["levels"],
                ]
            )
    header = [
        "method",
        "views",
        "pixels judged",
        "wrong or lost",
        "lost (traversal failed)",
        "max error",
        "most 8-bit values in one flat footprint",
    ]
    return table(header, rows)


def axis_view_table(axis_views: dict | None) -> str:
    """EME's and ZSweep's time on each axis view over the same method's on the oblique view
    of the same projection, grid and size (and per cell step); a run without the
    measurement says so."""
    if not axis_views or not axis_views.get("rows"):
        return table(["axis views"], [["not measured in this run"]])
    rows = [
        [
            r["grid"],
            f"{r['n']}³",
            f"{r['size']}²",
            LABELS[r["method"]],
            r["view"],
            f"{r['time_s']:.3f}",
            f"{r['vs_oblique']:.2f}",
            f"{r['vs_oblique_per_step']:.2f}",
            f"{r['cell_steps']:,}",
            f"{r['degenerate_events']:,}",
            f"{r['failed_pixels']:,}",
        ]
        for r in axis_views["rows"]
        if not r["view"].startswith("oblique")
    ]
    header = [
        "grid",
        "cells",
        "image",
        "method",
        "view",
        "s (median)",
        "× oblique",
        "× oblique per cell step",
        "cell steps",
        "degenerate events",
        "failed pixels",
    ]
    return table(header, rows)


def beer_lambert_table(check: dict) -> str:
    rows = [
        [
            LABELS[r["method"]],
            r["view"],
            f"{r['optical_depth']:g}",
            r["pixels"],
            f"{r['median']:.1e}",
            f"{r['p99']:.1e}",
            f"{r['max']:.1e}",
            f"{r['colour_max']:.1e}",
        ]
        for r in check["rows"]
        if "error" not in r
    ]
    header = [
        "method",
        "view",
        "optical depth across the cube",
        "pixels",
        "alpha error median",
        "99th percentile",
        "max",
        "max colour error",
    ]
    return table(header, rows)


def _stress_cell(result) -> str:
    if result is None:
        return "n/a"
    if "error" in result:
        return "crashed" if "crashed" in result["error"] else "refused"
    lost = f" ({result['failed']} lost)" if result["failed"] else ""
    partial = (
        f" ({result['views']} of {result['views'] + result['skipped_views']} views)" if result["skipped_views"] else ""
    )
    return f"{result['wrong']}{lost} / {result['max_error']:.1e}{partial}"


def stress_table(stress: dict) -> str:
    """Wrong pixels (lost ones in brackets) / max error per stress case and method."""
    methods = stress["methods"]
    rows = [[name] + [_stress_cell(row.get(m)) for m in methods] for name, row in stress["table"].items()]
    return table(["case"] + [LABELS[m] for m in methods], rows)


def _seconds(row) -> str:
    return "-" if row is None else f"{row['seconds']:.3f}"


def _density_rows(density: dict, part: str, key) -> list[tuple]:
    """(case, integration, this core's row, the baseline's row or None) of one part of
    bench/density_bench.py's results, in the order measured."""
    current = [r for r in density["current"].get("rows", []) if r["part"] == part]
    baseline = {(key(r), r["integration"]): r for r in density.get("baseline", {}).get("rows", []) if r["part"] == part}
    return [(key(r), r["integration"], r, baseline.get((key(r), r["integration"]))) for r in current]


def density_tables(density: dict | None) -> str:
    """Render time (first render, CPU seconds) against the density, the logarithmic range and
    the camera's place, per integration rule; the baseline's beside it when measured ("-":
    not measured, its sweep stopped after a slower case)."""
    if not density or "error" in density.get("current", {}):
        return table([], [])
    before = "baseline" in density
    columns = (lambda cur, base: [_seconds(base), _seconds(cur)]) if before else (lambda cur, base: [_seconds(cur)])
    times = ["before (s)", "after (s)"] if before else ["time (s)"]
    sweep = [
        [f"{case:.0e}", integration, *columns(cur, base)]
        for case, integration, cur, base in _density_rows(density, "density", lambda r: r["density"])
    ]
    logs = _density_rows(density, "log", lambda r: r["decades"])
    linear = {integration: cur["seconds"] for case, integration, cur, _ in logs if case == 0}
    log_rows = [
        [
            "linear" if case == 0 else f"log, {case} decade{'s' * (case > 1)}",
            integration,
            *columns(cur, base),
            f"{cur['seconds'] / linear[integration]:.2f}",
        ]
        for case, integration, cur, base in logs
    ]
    cams = _density_rows(density, "camera", lambda r: r["camera"])
    outside = {
        integration: cur["seconds"] / cur["cell_steps"] for case, integration, cur, _ in cams if case == "outside"
    }
    cam_rows = [
        [
            case,
            integration,
            *columns(cur, base),
            f"{cur['cell_steps']:,}",
            f"{1e9 * cur['seconds'] / cur['cell_steps']:.0f}",
            f"{cur['seconds'] / cur['cell_steps'] / outside[integration]:.2f}",
        ]
        for case, integration, cur, base in cams
    ]
    return "\n\n".join(
        [
            table(["relative density", "integration", *times], sweep),
            table(["scale", "integration", *times, "after / linear"], log_rows),
            table(
                ["camera", "integration", *times, "cell steps", "ns per step (after)", "per step / outside"], cam_rows
            ),
        ]
    )


def _aa_case(rows: list[dict], samples: int, sampling: str) -> dict | None:
    return next((r for r in rows if r["samples"] == samples and r["sampling"] == sampling), None)


def _aa_cases(antialiasing: dict) -> dict[tuple[str, str], list[dict]]:
    cases = {}
    for r in antialiasing["rows"]:
        cases.setdefault((r["dataset"], r["volume"]), []).append(r)
    return cases


def antialiasing_verdict(antialiasing: dict | None) -> str:
    """Per dataset and volume: the edges one ray leaves, and what adaptive sampling of the
    reference's samples and uniform 4 samples cost (CPU time relative to one ray) and leave there (mean and largest error)."""
    if not antialiasing:
        return table([], [])
    rows, most = [], antialiasing["reference"]
    for (dataset, volume), cases in _aa_cases(antialiasing).items():
        one, adaptive, uniform = (_aa_case(cases, *k) for k in ((1, "one ray"), (most, "adaptive"), (4, "uniform")))
        if not (one and adaptive and uniform):
            continue
        rows.append(
            [
                dataset,
                volume,
                f"{one['edge_pixels']:,}",
                f"{one['edge_mean']:.1f} / {one['largest']:.0f}",
                f"{adaptive['relative']:.2f}",
                f"{adaptive['rays_per_pixel']:.2f}",
                f"{adaptive['refined_cells']:.1f} / {adaptive['cells']:.1f}",
                f"{adaptive['edge_mean']:.2f} / {adaptive['largest']:.1f}",
                f"{uniform['relative']:.2f}",
                f"{uniform['edge_mean']:.2f} / {uniform['largest']:.1f}",
            ]
        )
    return table(
        [
            "dataset",
            "volume",
            "edge pixels",
            "one ray: edge mean / largest error",
            f"adaptive {most}: time × one ray",
            "rays per pixel",
            "cells per ray: refined / all",
            "edge mean / largest error",
            "uniform 4: time × one ray",
            "edge mean / largest error",
        ],
        rows,
    )


def antialiasing_table(antialiasing: dict | None) -> str:
    """Every sampling of every case: CPU time, relative to one ray, rays and errors."""
    if not antialiasing:
        return table([], [])
    rows = [
        [
            r["dataset"],
            r["volume"],
            r["samples"],
            r["sampling"] + (" (the reference)" if r["reference"] else ""),
            f"{r['cpu_s']:.2f}",
            f"{r['relative']:.2f}",
            f"{r['rays_per_pixel']:.2f}",
            *(["-"] * 3 if r["reference"] else [f"{r['mean']:.3f}", f"{r['edge_mean']:.2f}", f"{r['largest']:.1f}"]),
        ]
        for r in antialiasing["rows"]
    ]
    header = ["dataset", "volume", "samples", "sampling", "CPU (s)", "× one ray", "rays per pixel"]
    return table(header + ["mean error", "edge mean error", "largest error"], rows)


def antialiasing_tables(antialiasing: dict | None) -> str:
    return antialiasing_verdict(antialiasing) + "\n\n" + antialiasing_table(antialiasing)
