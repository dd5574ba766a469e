"""Markdown tables for docs/BENCHMARKS.md from the JSON that paper_bench.py writes.

    .venv/bin/python bench/report.py bench/results.json > /tmp/tables.md

Tables: time and memory per dataset, method and image size; when the baselines were run,
the paper's Tables 3-7 (ME and EME as a percentage of BUNYK and of ZSweep, ours beside the
paper's) and Table 2 (Bunyk's failed pixels); bytes per data structure; EME relative to
ME; and how the total bytes grow from 128^2 to 1024^2, which is the paper's main argument
for EME (section 3.2: no Faces_VEC, whose size depends on how many faces the rays hit).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

MIB = 2**20
METHOD_ORDER = ["me", "eme", "bunyk", "zsweep"]


def _table(header: list[str], rows: list[list]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(str(cell) for cell in row) + " |" for row in rows]
    return "\n".join(lines)


def _mib(n: float) -> str:
    return f"{n / MIB:.2f}"


def _by_dataset(cases: list[dict]) -> dict[str, list[dict]]:
    grouped: dict[str, list[dict]] = {}
    for case in cases:
        grouped.setdefault(case["title"], []).append(case)
    for group in grouped.values():
        group.sort(key=lambda c: (c["size"], METHOD_ORDER.index(c["method"])))
    return grouped


def _loads(loads) -> str:
    return ", ".join(f"{x:.2f}" for x in loads) if loads else "not recorded"


def _builds(results: dict) -> str:
    builds = sorted({c["core_build"] for c in results["cases"] if "core_build" in c})
    if len(builds) > 1:
        return f"MIXED, the core was rebuilt during the run: {', '.join(builds)}"
    return builds[0] if builds else "not recorded"


def machine_section(results: dict) -> str:
    m = results["machine"]
    threads = sorted({c["threads"] for c in results["cases"] if "threads" in c})
    commit = (m["git_commit"] or "no commit yet") + (" (uncommitted changes)" if m["git_dirty"] else "")
    rows = [
        ["CPU", f"{m['cpu']}, {m['cores']} cores ({m['cores_available']} available), {m['memory_gb']} GiB RAM"],
        ["render threads", ", ".join(map(str, threads))],
        ["software", f"{m['os']}, Python {m['python']}, numpy {m['numpy']}, cellcast_core {m['cellcast_core']}"],
        ["commit", commit],
        ["core build (hash of the extension module)", _builds(results)],
        ["date", m["date"]],
        ["load average (1, 5, 15 min) at start / end",
         f"{_loads(m.get('load_average_start'))} / {_loads(m.get('load_average_end'))}"],
        ["command", f"`{results['command']}`"],
    ]
    skipped = "".join(f"\n\nSkipped: {name}: {why}" for name, why in results.get("skipped", {}).items())
    return _table(["", ""], rows) + skipped


def time_tables(grouped: dict[str, list[dict]]) -> str:
    header = ["size", "method", "build s", "render s median (min-max)", "cell steps", "M steps/s",
              "total MiB", "failed px", "degenerate", "peak RSS MiB", "load avg"]  # fmt: skip
    parts = []
    for dataset, cases in grouped.items():
        first = cases[0]
        rows = [
            [f"{c['size']}²", c["method"].upper(), f"{c['build_s']:.3f}",
             f"{c['render_s']['median']:.3f} ({c['render_s']['min']:.3f}-{c['render_s']['max']:.3f})",
             f"{c['cell_steps']:,}", f"{c['cell_steps_per_s'] / 1e6:.1f}", _mib(c["bytes_total"]),
             c["failed_pixels"], c["degenerate_events"], f"{c['peak_rss_mb']:.0f}",
             f"{c['load_average_1min']:.1f}"]  # fmt: skip
            for c in cases
        ]
        title = (f"### {dataset}: {first['vertices']:,} vertices, {first['cells']:,} cells "
                 f"({first['flat_cells']:,} flat), {first['repeat']} run(s) per case")  # fmt: skip
        parts.append(title + "\n\n" + _table(header, rows))
    return "\n\n".join(parts)


def bytes_tables(grouped: dict[str, list[dict]]) -> str:
    parts = []
    for dataset, cases in grouped.items():
        structures = list(dict.fromkeys(name for c in cases for name in c["bytes"]))
        rows = [[f"{c['size']}²", c["method"].upper()] + [_mib(c["bytes"][s]) if s in c["bytes"] else "-" for s in structures]
                + [f"{c['faces_created']:,}" if c.get("faces_created") is not None else "-"]
                for c in cases]  # fmt: skip
        header = ["size", "method"] + structures + ["faces created (ME)"]
        parts.append(f"### {dataset} (MiB; image is not in the totals)\n\n" + _table(header, rows))
    return "\n\n".join(parts)


# The paper's Tables 3-7: (time % of BUNYK, time % of ZSweep, memory % of BUNYK, memory %
# of ZSweep) for ME-Ray and EME-Ray at each image size.
PAPER_RATIOS = {
    "Blunt Fin": {128: ((145, 32, 52, 229), (225, 50, 24, 106)), 256: ((133, 30, 61, 184), (281, 64, 25, 75)),
                  512: ((138, 32, 69, 96), (335, 78, 28, 39)), 1024: ((126, 29, 75, 40), (304, 70, 39, 20))},
    "Combustion Chamber": {128: ((184, 57, 73, 351), (166, 51, 24, 115)), 256: ((141, 43, 74, 287), (215, 65, 25, 96)),
                           512: ((153, 57, 75, 169), (232, 87, 28, 63)), 1024: ((106, 38, 76, 76), (224, 80, 37, 37))},
    "Oxygen Post": {128: ((162, 24, 44, 216), (200, 29, 24, 118)), 256: ((137, 39, 50, 205), (268, 76, 24, 100)),
                    512: ((142, 41, 57, 142), (276, 79, 26, 64)), 1024: ((136, 38, 66, 70), (289, 82, 30, 32))},
    "Delta Wing (stand-in)": {128: ((141, 15, 38, 200), (150, 16, 23, 124)), 256: ((162, 26, 44, 216), (203, 32, 24, 118)),
                              512: ((139, 32, 51, 209), (244, 56, 24, 100)), 1024: ((148, 33, 61, 152), (271, 61, 27, 68))},
    "SPX (refined twice)": {128: ((120, 20, 51, 273), (197, 33, 23, 125)), 256: ((154, 41, 68, 349), (178, 48, 24, 121)),
                            512: ((136, 46, 72, 320), (192, 66, 24, 109)), 1024: ((116, 41, 74, 222), (222, 79, 27, 83))},
}  # fmt: skip
# The paper's Table 2: pixels BUNYK failed to render (None where it printed "-").
PAPER_BAD_PIXELS = {
    "Blunt Fin": {128: 2, 256: 3, 512: 10, 1024: 31}, "Combustion Chamber": {128: None, 256: 1, 512: None, 1024: 2},
    "Oxygen Post": {128: None, 256: 4, 512: 11, 1024: 38}, "Delta Wing (stand-in)": {128: 1, 256: 2, 512: 7, 1024: 17},
    "SPX (refined twice)": {128: None, 256: 3, 512: 5, 1024: 18},
}  # fmt: skip


def paper_ratio_tables(grouped: dict[str, list[dict]]) -> str:
    """Tables 3-7: ME and EME time and memory as % of BUNYK and ZSweep, ours / the paper's."""
    parts = []
    for dataset, cases in grouped.items():
        by_key = {(c["method"], c["size"]): c for c in cases}
        paper = PAPER_RATIOS.get(dataset, {})
        rows = []
        for size in sorted({c["size"] for c in cases}):
            bunyk, zsweep = by_key.get(("bunyk", size)), by_key.get(("zsweep", size))
            for index, method in enumerate(("me", "eme")):
                ours = by_key.get((method, size))
                if not (ours and bunyk and zsweep):
                    continue
                mine = [100 * ours["render_s"]["median"] / bunyk["render_s"]["median"],
                        100 * ours["render_s"]["median"] / zsweep["render_s"]["median"],
                        100 * ours["bytes_total"] / bunyk["bytes_total"],
                        100 * ours["bytes_total"] / zsweep["bytes_total"]]  # fmt: skip
                theirs = paper.get(size, (None, None))[index]
                rows.append([f"{size}²", method.upper()] + [
                    f"{m:.0f}% ({t}%)" if theirs else f"{m:.0f}%" for m, t in zip(mine, theirs or [None] * 4)])
        if rows:
            header = ["size", "method", "time % BUNYK", "time % ZSweep", "memory % BUNYK", "memory % ZSweep"]
            parts.append(f"### {dataset} (ours, the paper's in brackets)\n\n" + _table(header, rows))
    return "\n\n".join(parts) if parts else "Run the baselines (`--methods me eme bunyk zsweep`) for these tables."


def bad_pixels_table(grouped: dict[str, list[dict]]) -> str:
    """Table 2: pixels Bunyk failed to render, ours / the paper's; ME, EME and ZSweep fail none."""
    rows = []
    for dataset, cases in grouped.items():
        by_key = {(c["method"], c["size"]): c for c in cases}
        sizes = sorted({c["size"] for c in cases})
        if not any(("bunyk", size) in by_key for size in sizes):
            continue
        others = sum(by_key[(m, size)]["failed_pixels"] for m in ("me", "eme", "zsweep") for size in sizes if (m, size) in by_key)
        paper = PAPER_BAD_PIXELS.get(dataset, {})
        rows.append([dataset] + [
            f"{by_key[('bunyk', size)]['failed_pixels']} ({paper.get(size) if paper.get(size) is not None else '-'})"
            if ("bunyk", size) in by_key else "-" for size in sizes] + [others])  # fmt: skip
    if not rows:
        return "Run the baselines (`--methods me eme bunyk zsweep`) for this table."
    sizes = sorted({c["size"] for cases in grouped.values() for c in cases})
    return _table(["dataset"] + [f"BUNYK {size}²" for size in sizes] + ["ME + EME + ZSweep, all sizes"], rows)


def eme_vs_me_table(grouped: dict[str, list[dict]]) -> str:
    rows = []
    for dataset, cases in grouped.items():
        by_key = {(c["method"], c["size"]): c for c in cases}
        for size in sorted({c["size"] for c in cases}):
            me, eme = by_key.get(("me", size)), by_key.get(("eme", size))
            if me and eme:
                rows.append([dataset, f"{size}²",
                             f"{100 * eme['render_s']['median'] / me['render_s']['median']:.0f}%",
                             f"{100 * eme['bytes_total'] / me['bytes_total']:.0f}%"])  # fmt: skip
    return _table(["dataset", "size", "EME time / ME time", "EME bytes / ME bytes"], rows)


def growth_table(grouped: dict[str, list[dict]], small: int = 128, large: int = 1024) -> str:
    rows = []
    for dataset, cases in grouped.items():
        by_key = {(c["method"], c["size"]): c["bytes_total"] for c in cases}
        row = [dataset]
        for method in ("eme", "me"):
            lo, hi = by_key.get((method, small)), by_key.get((method, large))
            row += [_mib(lo), _mib(hi), f"{100 * (hi - lo) / lo:+.1f}%"] if lo and hi else ["-", "-", "-"]
        rows.append(row)
    header = ["dataset"] + [f"{m} {s}" for m in ("EME", "ME") for s in (f"{small}² MiB", f"{large}² MiB", "change")]
    return _table(header, rows)


def errors_section(cases: list[dict]) -> str:
    failed: dict[tuple[str, str], list[str]] = {}
    for c in cases:
        if "error" in c:
            failed.setdefault((c["title"], c["error"]), []).append(f"{c['method'].upper()} {c['size']}²")
    if not failed:
        return "No case failed."
    return _table(["dataset", "cases", "error"], [[title, ", ".join(which), error] for (title, error), which in failed.items()])


def report(results: dict) -> str:
    grouped = _by_dataset([c for c in results["cases"] if "error" not in c])
    return "\n\n".join([
        "## Machine and command\n\n" + machine_section(results),
        "## Cases the core refused\n\n" + errors_section(results["cases"]),
        "## The paper's Tables 3-7: ME and EME against the baselines\n\n" + paper_ratio_tables(grouped),
        "## The paper's Table 2: pixels Bunyk failed to render\n\n" + bad_pixels_table(grouped),
        "## Time and memory per case\n\n" + time_tables(grouped),
        "## Bytes per structure\n\n" + bytes_tables(grouped),
        "## EME relative to ME\n\n" + eme_vs_me_table(grouped),
        "## Total bytes, 128² vs 1024²\n\n" + growth_table(grouped),
    ]) + "\n"  # fmt: skip


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("results", type=Path, nargs="?", default=Path(__file__).with_name("results.json"))
    args = parser.parse_args(argv)
    if not args.results.is_file():
        print(f"report: {args.results} not found; run bench/paper_bench.py first", file=sys.stderr)
        return 1
    sys.stdout.write(report(json.loads(args.results.read_text())))
    return 0


if __name__ == "__main__":
    sys.exit(main())
