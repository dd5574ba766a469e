"""The report's charts (matplotlib, Agg), drawn from run_all.py's results alone.

Every figure carries the machine, the render threads and the command that reproduces it.
draw_all returns {chart name: file name} for the report to link.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.ticker import FuncFormatter, NullLocator  # noqa: E402

from bench.report_tables import by_dataset  # noqa: E402

STYLE = {  # method -> (label, colour, line style)
    "eme": ("EME (ours)", "C0", "-"),
    "me": ("ME (ours)", "C1", "-"),
    "bunyk": ("Bunyk (ours)", "C2", "-"),
    "zsweep": ("ZSweep (ours)", "C3", "-"),
    "vtk-raycast": ("VTK ray cast (Bunyk)", "C4", "--"),
    "vtk-zsweep": ("VTK ZSweep", "C5", "--"),
}
MARKERS = {"average": "o", "preintegrated": "s", "exact": "^", "VTK default": "D"}
MIB = 2**20


def threads_text(results: dict) -> str:
    """Render threads per kind of method, from what the cases report."""
    cases = [c for c in results.get("cases", []) + results.get("scaling", []) if "threads" in c]
    ours = sorted({c["threads"] for c in cases if not c["method"].startswith("vtk")})
    parts = [f"ours {', '.join(map(str, ours))}"] if ours else []
    for method, label in (("vtk-raycast", "VTK ray cast"), ("vtk-zsweep", "VTK ZSweep")):
        counts = sorted({c["threads"] for c in cases if c["method"] == method})
        if counts:
            parts.append(f"{label} {', '.join(map(str, counts))}")
    return "render threads: " + "; ".join(parts)


def measured_by(results: dict, section: str, record: bool = False) -> dict:
    """The machine record of the run that last measured `section` (a rerun's, or the run's);
    with `record`, that run's whole record (its machine and command)."""
    reruns = [r for r in results.get("reruns", []) if section in r["sections"]]
    last = (reruns or [results])[-1]
    return last if record else last["machine"]


def caption(results: dict) -> str:
    m = results["machine"]
    return (
        f"{m['cpu']}, {m['cores']} cores, {m['memory_gb']} GiB; {threads_text(results)}; "
        f"{results['mode']} run, command: {results['command']}"
    )


def _finish(fig, results: dict, path: Path, right: float = 1.0, text: str | None = None) -> None:
    """Caption the figure with the machine, threads and command (or `text`), and save it."""
    fig.text(0.01, 0.005, text or caption(results), fontsize=6.5, ha="left", va="bottom", wrap=True)
    fig.tight_layout(rect=(0, 0.04, right, 1))
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _grid(count: int, width: float = 4.2, height: float = 3.4):
    cols = min(count, 3)
    rows = (count + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(width * cols, height * rows + 0.4), squeeze=False)
    for ax in axes.ravel()[count:]:
        ax.set_visible(False)
    return fig, axes.ravel()[:count]


PLAIN = FuncFormatter(lambda value, _: f"{value:g}")


def _size_axis(ax, cases: list[dict]) -> None:
    """Image sides on a log-2 axis, labelled by their values only."""
    sizes = sorted({c["size"] for c in cases})
    ax.set_xscale("log", base=2)
    ax.xaxis.set_minor_locator(NullLocator())
    ax.set_xticks(sizes, [str(s) for s in sizes])


def _plain_log_y(ax) -> None:
    ax.set_yscale("log")
    ax.yaxis.set_major_formatter(PLAIN)
    ax.yaxis.set_minor_formatter(PLAIN)
    ax.tick_params(axis="y", which="minor", labelsize=6)


def _lines(ax, cases: list[dict], x_key: str, y, error_bars: bool = False) -> None:
    """One line per method of y(case) against case[x_key], where y is not None."""
    for method, (label, colour, style) in STYLE.items():
        mine = sorted((c for c in cases if c["method"] == method and y(c) is not None), key=lambda c: c[x_key])
        if not mine:
            continue
        xs, ys = [c[x_key] for c in mine], [y(c) for c in mine]
        if error_bars:
            low = [v - c["render_s"]["min"] for v, c in zip(ys, mine)]
            high = [c["render_s"]["max"] - v for v, c in zip(ys, mine)]
            ax.errorbar(
                xs, ys, yerr=[low, high], color=colour, linestyle=style, marker="o", ms=3, label=label, capsize=2
            )
        else:
            ax.plot(xs, ys, color=colour, linestyle=style, marker="o", ms=3, label=label)


def time_vs_size(results: dict, path: Path) -> None:
    grouped = by_dataset(results["cases"])
    fig, axes = _grid(len(grouped))
    for ax, (title, cases) in zip(axes, grouped.items()):
        _lines(ax, cases, "size", lambda c: c["render_s"]["median"], error_bars=True)
        ax.set(title=title, xlabel="image side (pixels)", ylabel="render s (median, min-max)")
        _size_axis(ax, cases)
        _plain_log_y(ax)
    axes[0].legend(fontsize=7)
    fig.suptitle("Render time against image size", fontsize=11)
    _finish(fig, results, path)


def memory_vs_size(results: dict, path: Path) -> None:
    grouped = by_dataset(results["cases"])
    fig, axes = plt.subplots(2, len(grouped), figsize=(3.6 * len(grouped), 7.0), squeeze=False)
    for column, (title, cases) in enumerate(grouped.items()):
        top, bottom = axes[0, column], axes[1, column]
        _lines(top, cases, "size", lambda c: c["bytes_total"] / MIB if c.get("bytes_total") is not None else None)
        top.set(title=title, xlabel="image side", ylabel="structure bytes (MiB, exact)")
        _lines(bottom, cases, "size", lambda c: max(c.get("render_rss_mb") or 0.0, 0.1))
        bottom.set(xlabel="image side", ylabel="peak RSS above the loaded data (MiB)")
        for ax in (top, bottom):
            _size_axis(ax, cases)
            _plain_log_y(ax)
    axes[0, 0].legend(fontsize=7)
    axes[1, 0].legend(fontsize=7)
    fig.suptitle(
        "Memory against image size: the core's count of its structures (top), the process's peak (bottom)", fontsize=10
    )
    _finish(fig, results, path)


def time_vs_cells(results: dict, path: Path) -> None:
    cases = [c for c in results.get("scaling", []) if "error" not in c]
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.4))
    _lines(left, cases, "cells", lambda c: c["render_s"]["median"])
    left.set(xscale="log", xlabel="cells", ylabel="render s", title="Render")
    _plain_log_y(left)
    _lines(right, cases, "cells", lambda c: c["build_s"] + c["mesh_s"] if c.get("build_s") is not None else None)
    right.set(xscale="log", xlabel="cells", ylabel="s", title="Building the structures (VTK: conversion + cold - warm)")
    _plain_log_y(right)
    left.legend(fontsize=7)
    size = cases[0]["size"] if cases else "?"
    fig.suptitle(f"Time against cell count, generated grids at {size}²", fontsize=11)
    _finish(fig, results, path)


def pareto_front(points: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """The points no other point beats in both time and error, fastest first."""
    front, best = [], float("inf")
    for time_s, error in sorted(points):
        if error < best:
            front.append((time_s, error))
            best = error
    return front


def speed_vs_accuracy(results: dict, path: Path) -> None:
    rows = results["accuracy"]["rows"]
    grouped: dict[str, list[dict]] = {}
    for row in rows:
        grouped.setdefault(row["title"], []).append(row)
    fig, axes = _grid(len(grouped), 4.4, 3.6)
    fig.set_figwidth(fig.get_figwidth() + 2.0)  # room for the legend on the right
    for ax, (title, mine) in zip(axes, grouped.items()):
        for row in mine:
            _, colour, _ = STYLE[row["method"]]
            hollow = row["interpolation"] == "cell"
            ax.scatter(
                row["render_s"],
                max(row["error"]["max_abs"], 1e-9),
                marker=MARKERS[row["integration"]],
                color=colour,
                facecolors="none" if hollow else colour,
                s=30,
            )
            if row.get("default"):
                ax.scatter(
                    row["render_s"],
                    max(row["error"]["max_abs"], 1e-9),
                    marker="o",
                    s=140,
                    facecolors="none",
                    edgecolors="k",
                    linewidths=0.8,
                )
        front = pareto_front([(r["render_s"], max(r["error"]["max_abs"], 1e-9)) for r in mine])
        ax.step(*zip(*front), where="post", color="grey", alpha=0.6, linewidth=1)
        ax.axhline(1 / 255, color="grey", linestyle=":")
        ax.set(
            xscale="log",
            yscale="log",
            title=title,
            xlabel=f"render s at {mine[0]['size']}² (median)",
            ylabel="max error vs reference",
        )
        ax.xaxis.set_major_formatter(PLAIN)
        ax.xaxis.set_minor_formatter(PLAIN)
        ax.tick_params(axis="x", which="minor", labelsize=6)
    handles = [
        plt.Line2D([], [], color=STYLE[m][1], marker="o", linestyle="", label=STYLE[m][0])
        for m in dict.fromkeys(r["method"] for r in rows)
    ]
    handles += [
        plt.Line2D(
            [], [], color="k", marker=mk, linestyle="", fillstyle="none" if i == "VTK default" else "full", label=i
        )
        for i, mk in MARKERS.items()
        if any(r["integration"] == i for r in rows)
    ]
    handles += [
        plt.Line2D([], [], color="k", marker="o", fillstyle="none", linestyle="", label="hollow: cell interpolation"),
        plt.Line2D(
            [],
            [],
            color="k",
            marker="o",
            markersize=11,
            fillstyle="none",
            linestyle="",
            linewidth=0.8,
            label="ringed: the core's default",
        ),
        plt.Line2D([], [], color="grey", label="Pareto front"),
        plt.Line2D([], [], color="grey", linestyle=":", label="1/255"),
    ]
    fig.legend(handles=handles, fontsize=7, loc="center right")
    fig.suptitle("Speed against accuracy: one point per method and integration setting", fontsize=11)
    _finish(fig, results, path, right=0.82)


def failures(results: dict, path: Path) -> None:
    degenerate = [s for s in results["degenerate"]["summary"] if not s.get("error")]
    stress = results["stress"]
    totals = {
        m: sum(row[m]["wrong"] for row in stress["table"].values() if m in row and "error" not in row[m])
        for m in stress["methods"]
    }
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.4))
    for ax, counts, title in (
        (left, {s["method"]: s["wrong"] for s in degenerate}, "Degenerate axis-aligned views"),
        (right, totals, f"Stress cases ({len(stress['table'])}), all views"),
    ):
        names = list(counts)
        bars = ax.bar(
            [STYLE[n][0] for n in names], [max(counts[n], 0.5) for n in names], color=[STYLE[n][1] for n in names]
        )
        for bar, name in zip(bars, names):
            ax.annotate(
                f"{counts[name]:,}",
                (bar.get_x() + bar.get_width() / 2, bar.get_height()),
                ha="center",
                va="bottom",
                fontsize=7,
            )
        ax.set(yscale="log", title=title, ylabel="wrong or lost pixels")
        ax.tick_params(axis="x", labelrotation=30, labelsize=7)
    fig.suptitle("Failed or wrong pixels per method and peer (off by more than 1/255, VTK 2/255)", fontsize=11)
    _finish(fig, results, path)


SAMPLING_STYLE = {"adaptive": ("-", "o"), "uniform": ("--", "s")}  # line style, marker
AA_ERRORS = {"mean": "mean error, all pixels", "edge_mean": "mean error, edge pixels", "largest": "largest error"}


def antialiasing(results: dict, path: Path) -> None:
    """Error against cost of uniform and adaptive sampling: per volume (rows) and error
    (columns), one line per dataset and sampling, from one ray to the most samples, each
    point labelled with its samples per pixel (the reference, which has no error, left out)."""
    aa = results["antialiasing"]
    rows = [r for r in aa["rows"] if not r["reference"]]
    volumes = list(dict.fromkeys(r["volume"] for r in rows))
    datasets = list(dict.fromkeys(r["dataset"] for r in rows))
    fig, axes = plt.subplots(len(volumes), 3, figsize=(13.5, 3.6 * len(volumes) + 0.6), squeeze=False)
    for ax_row, volume in zip(axes, volumes):
        for ax, (key, name) in zip(ax_row, AA_ERRORS.items()):
            for d, dataset in enumerate(datasets):
                mine = [r for r in rows if r["volume"] == volume and r["dataset"] == dataset]
                one = [r for r in mine if r["sampling"] == "one ray"]
                for sampling, (line, marker) in SAMPLING_STYLE.items():
                    points = one + [r for r in mine if r["sampling"] == sampling]
                    xs, ys = [r["relative"] for r in points], [max(r[key], 1e-4) for r in points]
                    ax.plot(xs, ys, line, marker=marker, color=f"C{d}", markersize=4, linewidth=1)
                    for r, x, y in zip(points[1:], xs[1:], ys[1:]):
                        ax.annotate(str(r["samples"]), (x, y), fontsize=6, xytext=(2, 2), textcoords="offset points")
            ax.set(xscale="log", yscale="log", title=f"{volume}: {name}", xlabel="CPU time × one ray")
            ax.set_ylabel("|Δ| in 1/255 against the reference" if key == "mean" else "")
            ax.xaxis.set_major_formatter(PLAIN)
            ax.xaxis.set_minor_formatter(PLAIN)
            ax.tick_params(axis="x", which="minor", labelsize=6)
    handles = [plt.Line2D([], [], color=f"C{d}", label=dataset) for d, dataset in enumerate(datasets)]
    handles += [
        plt.Line2D([], [], color="k", linestyle=line, marker=marker, markersize=4, label=sampling)
        for sampling, (line, marker) in SAMPLING_STYLE.items()
    ]
    fig.legend(handles=handles, fontsize=7, loc="center right")
    fig.suptitle(
        f"Anti-aliasing at {aa['width']}×{aa['height']}: error against cost, samples per pixel beside each point "
        f"(reference: uniform {aa['reference']}; an error of 0 drawn at 0.0001)",
        fontsize=11,
    )
    run = measured_by(results, "antialiasing", record=True)
    m = run["machine"]
    text = (
        f"{m['cpu']}, {m['cores']} cores, {m['memory_gb']} GiB; EME, {aa['threads']} render thread(s), CPU time; "
        f"command: {run['command']}"
    )
    _finish(fig, results, path, right=0.86, text=text)


CHARTS = {
    "time_vs_size": time_vs_size,
    "memory_vs_size": memory_vs_size,
    "time_vs_cells": time_vs_cells,
    "speed_vs_accuracy": speed_vs_accuracy,
    "failures": failures,
    "antialiasing": antialiasing,
}
# Charts of parts a run may not have measured: results.json from before them, or a run
# without the paper datasets (`rows` empty: every dataset's file absent, named in `skipped`).
OPTIONAL = {"antialiasing"}


def draw_all(results: dict, out_dir: Path) -> dict[str, str]:
    files = {}
    for name, draw in CHARTS.items():
        if name in OPTIONAL and not results.get(name, {}).get("rows"):
            continue
        path = out_dir / f"bench_{name}.png"
        draw(results, path)
        files[name] = path.name
    return files
