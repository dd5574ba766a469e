"""docs/BENCHMARKS.md, written whole from run_all.py's results: the prose lives here as
templates filled with the measured numbers, the tables in report_tables.py, the targets in
targets.py, the charts in charts.py. Nothing in the report is written by hand.

    .venv/bin/python bench/run_all.py --report-only    # the report again from bench/results.json
"""

from __future__ import annotations

import functools
import textwrap

from bench import report_tables as tables
from bench.charts import caption, threads_text
from bench.paper_reference import PAPER_BAD_PIXELS, PAPER_RATIOS
from bench.report_tables import LABELS, by_dataset, keyed
from bench.targets import paper_cases, verdicts

MIB = 2**20


def paragraph(text: str) -> str:
    return textwrap.dedent(text).strip()


def _span(values, fmt="{:.0f}") -> str:
    values = list(values)
    if not values:
        return "-"
    low, high = fmt.format(min(values)), fmt.format(max(values))
    return low if low == high else f"{low}–{high}"


# --- the opening ---


def header(results: dict) -> str:
    text = paragraph("""
        # Benchmarks

        What cellcast measures about itself, with the machine and the command behind every number.
        The paper (`../shared/reference/me-eme-raycast-paper.md`, section 4.3, Tables 2–7) compares
        ME-Raycast and EME-Raycast with Bunyk et al. and ZSweep on five tetrahedral datasets; all
        four methods live in the same core here (`method="me" | "eme" | "bunyk" | "zsweep"`), on
        the same inputs, cameras, transfer function and outputs, so the ratios below are like for
        like. VTK's two unstructured-grid volume mappers, its Bunyk ray caster and its ZSweep, are
        measured in the same run on the same grids, views, transfer function and image sizes.
        This page, its charts and `bench/results.json` are written by `tools/bench.sh` alone.
        """)
    if results["mode"] == "quick":
        text += "\n\n" + paragraph(f"""
            > **This is the output of a quick run** (`{results['command']}`): two datasets, small
            > images, one run per case, a few stress cases. It shows that the pipeline works and what
            > the report looks like, not the full measurements; `tools/bench.sh` runs the full benchmark.
            """)  # fmt: skip
    return text


def how_to_run() -> str:
    return paragraph("""
        ## How to run it

        ```sh
        tools/bench.sh            # everything: about half an hour on 2 cores
        tools/bench.sh --quick    # a few minutes: two datasets at 128² and 256², fewer cases
        tools/bench.sh --quick --out-dir /tmp/bench   # results, report and charts elsewhere
        ```

        `tools/bench.sh` sets everything up on a fresh machine (`tools/setup.sh` for the core,
        then `tools/requirements-bench.txt`, VTK and matplotlib, into `.venv`, and an off-screen
        OpenGL for VTK: EGL, else OSMesa, installing `libosmesa6` where it can), runs
        `bench/run_all.py` and regenerates this page and its charts. The parts run alone too,
        each with `--help`: `bench/paper_bench.py` (time and memory per case, ours and VTK's),
        `bench/accuracy_bench.py` (speed against accuracy), `bench/degenerate_bench.py`,
        `bench/stress_bench.py`, `bench/beer_lambert.py`; `bench/run_all.py --report-only`
        writes the page again from `bench/results.json`. Data come from `$CELLCAST_DATA`, else
        `../shared/data`; a dataset whose files are missing is skipped with a message, and
        where none is there, generated grids stand in.
        """)


def repeats(count: int) -> str:
    return "Times are of one run per case" if count == 1 else f"Times are medians of {count} runs with the range"


def what_is_measured(results: dict) -> str:
    plan = results["plan"]
    caps = "; ".join(
        [f"{LABELS[m]} up to {s}² in the timing run" if s else f"{LABELS[m]} not in the timing run"
         for m, s in plan["size_caps"].items()]
        + [f"{LABELS[m]} on meshes of up to {c:,} cells" for m, c in plan["cell_caps"].items()]
        + [f"{LABELS[m]} {r} render(s) per case" for m, r in plan["repeat_caps"].items()])  # fmt: skip
    return paragraph(f"""
        ## What is measured

        * **Datasets**, built by `ops/readers` exactly as Table 1 counts them (checked by
          `tests/test_readers.py` and by the core's `Mesh.info()`): Blunt Fin, Combustion Chamber
          and Oxygen Post are the PLOT3D grids split into 5 tetrahedra per hexahedron, alternating
          by (i+j+k) parity; SPX is `spx.vtk` refined 1:8 twice; the Delta Wing grid is not
          available, so `delta_wing_standin()` generates a curvilinear grid of its dimensions
          (56×54×70), with Table 1's counts but not the real geometry. Fields: density (Blunt Fin,
          Combustion), velocity magnitude (Oxygen Post, whose density is constant), `scalars` (SPX),
          `vorticity` (Delta). Blunt Fin's grid collapses a row of points into 77 flat tetrahedra,
          part of Table 1's 187,395 cells: the meshes are built with `flat_cells="keep"`. The real
          hexahedral result is the room fire of `../shared/data/real/fire_ug.vtu` (10,462
          hexahedra, temperature `t`). For time against cell count, the Delta Wing stand-in's grid
          and field are generated at n×n×n points ({', '.join(plan['scaling'])}).
        * **View** (`bench/scene.py`): perspective, 30° field of view, looking at the bounding-box
          centre from the direction (1, 0.6, 0.8), at the distance where the bounding sphere fits.
          **Transfer function**: a 64-entry blue-to-red ramp, alpha 0.05 → 1, density such that a
          typical ray has optical depth 2 (semi-transparent; the 0.99 cut-off seldom ends a ray).
        * **Protocol**: each dataset × method × size runs in its own child process. Ours builds a
          `Mesh` once and renders it repeatedly, except ME, which gets a fresh `Mesh` for every
          render: its Faces_VEC lives with the mesh and keeps the faces earlier rays met. `render s`
          is the core's render time (face projection, traversal, compositing), `structures MiB` the
          core's exact count of the bytes of every structure the method keeps (the output image
          excluded), the memory the paper's tables count: for ME and EME the paper's structures
          (Points_VEC, Cells_VEC, the field, Use_Set, face neighbours, external faces, entry lists,
          and ME's Triangular_Faces and Faces_VEC); for Bunyk its face array with cells,
          single-precision face parameters, the faces of each cell and referredBy; for ZSweep the
          sweep (vertex order, faces in sweep order) and the peak pixel lists. `peak RSS` is the
          process's peak resident memory while building and rendering; in brackets, that peak above
          the memory held once the data were loaded (the peak is reset after loading, so the
          reader's temporaries do not count), which is what compares with VTK, whose structures the
          core cannot count. {repeats(plan['repeat'])}, on a shared machine: read them as ratios
          measured side by side in one run.
        * **VTK's mappers** (`bench/vtk_peer.py`, VTK {results['machine'].get('vtk')} from PyPI,
          off-screen through `{results.get('vtk_window')}`) get our grid as a `vtkUnstructuredGrid`,
          our camera (position = eye, focal point = eye − backward, view up = up, view angle =
          2 atan(frame half-height), window centre for an off-centre frame) and our transfer function:
          the colour function takes the table's RGB, the scalar opacity alpha / max(alpha) and
          `ScalarOpacityUnitDistance` = 1 / (max(alpha) · density), so that VTK's extinction
          (opacity / unit distance, emitting the colour, as its integrators compute it) is ours,
          alpha · density. VTK's default integrators are used (pre-integration for point scalars).
          Its mappers are built once and rendered once cold (VTK builds its structures inside the
          first render: `build s` is cold minus warm) and then warm. The ray caster takes tetrahedra
          only: other grids are split by `vtkDataSetTriangleFilter` first, outside the timing. The
          ZSweep mapper is serial and slow (seconds to minutes per image at 128²).
        * **Caps** keep the slow methods within the run's time (beyond them an image takes minutes
          or the structures gigabytes): {caps or 'none'}. Bunyk takes tetrahedra only.
        * **VTK's pixels**: both mappers cast ray j at image coordinate j, the corner of our pixel j
          (half a pixel left and below its centre), composite into an 8-bit image that truncates, and
          display it stretched from texel centre 0 to texel centre W−1 with linear filtering. Where
          its images are compared with an answer, the answer is computed at VTK's rays and resampled
          the same way, and VTK gets 1/255 more tolerance for its 8-bit image.
        """) + "\n\n" + beer_lambert_section(results["beer_lambert"])  # fmt: skip


def beer_lambert_section(check: dict) -> str:
    rows = [r for r in check["rows"] if "error" not in r]

    def median_of(method):
        return _span((r["median"] for r in rows if r["method"] == method), "{:.1e}")

    def p99_of(method):
        return _span((r["p99"] for r in rows if r["method"] == method), "{:.1e}")

    depths = ", ".join(f"{d:g}" for d in check["depths"])

    return paragraph(f"""
        The mapping checked against Beer–Lambert (`bench/beer_lambert.py`): a constant-density
        cube of {check['side']}³ cells, 5 tetrahedra each, seen obliquely in perspective and
        orthographic at {check['size']}², optical depth {depths} across the cube; alpha must be
        1 − exp(−τL) with L the exact chord, colour alpha times the emitted RGB. Inside the cube's image (two pixels
        off its silhouette), EME's alpha error has a median of {median_of('eme')}; VTK's ray caster
        {median_of('vtk-raycast')} (99th percentile {p99_of('vtk-raycast')}), which is its 8-bit
        truncation: the mapping is right to VTK's precision, its few larger errors are its own; VTK's
        ZSweep {median_of('vtk-zsweep')} (99th percentile {p99_of('vtk-zsweep')}): it snaps projected
        vertices to whole pixels, which moves every face by up to half a pixel, so its chords are off
        in proportion to how fast depth changes across the image.
        """) + "\n\n" + tables.beer_lambert_table(check)  # fmt: skip


# --- targets and differences ---


def targets_section(results: dict) -> str:
    grouped = paper_cases(results)
    lines = [v.markdown() for v in verdicts(results)]
    growth = [(title, tables.growth(cases, "eme")) for title, cases in grouped.items()]
    growth = [(title, 100 * (hi - lo) / lo) for title, pair in growth if pair for lo, hi in [pair]]
    if growth:
        lines.append(f"* EME's memory flat with image size (the paper's argument for it): "
                     f"{_span((g for _, g in growth), '{:+.1f}')}% from the smallest to the largest image on "
                     f"{len(growth)} paper datasets.")  # fmt: skip
    failed = sum(c["failed_pixels"] for cases in grouped.values() for c in cases if c["method"] in ("me", "eme", "zsweep"))
    bunyk = [c["failed_pixels"] for cases in grouped.values() for c in cases if c["method"] == "bunyk"]
    if bunyk:
        lines.append(f"* Failed pixels on the paper datasets: {failed} for ME, EME and ZSweep together; Bunyk "
                     f"{_span(bunyk, '{:,}')} per image.")  # fmt: skip
    return "## Targets, and where we stand\n\n" + "\n".join(lines)


def _ours_and_papers(mine: dict, theirs: dict, method: str, index: int) -> str:
    """The span of ratio `index` of `method` over the sizes, ours then the paper's."""
    return f"{_span(r[index] for r in mine[method])}% (paper {_span(t[index] for t in theirs[method])}%)"


def differences_section(results: dict) -> str:
    grouped = paper_cases(results)
    if not grouped:
        return "## Where our numbers differ from the paper's, and why\n\nNo paper dataset was run."
    parts = ["## Where our numbers differ from the paper's, and why", ""]
    for title, cases in grouped.items():
        sizes = sorted({c["size"] for c in cases if tables.ratios(cases, c["size"], "eme")})
        if not sizes:
            continue
        paper = PAPER_RATIOS[title]
        mine = {m: [tables.ratios(cases, s, m) for s in sizes] for m in ("me", "eme")}
        theirs = {m: [paper[s][i] for s in sizes if s in paper] for i, m in enumerate(("me", "eme"))}
        pair = functools.partial(_ours_and_papers, mine, theirs)
        parts.append(f"* **{title}** ({', '.join(f'{s}²' for s in sizes)}): time against Bunyk's ME {pair('me', 0)}, "
                     f"EME {pair('eme', 0)}; against ZSweep's ME {pair('me', 1)}, EME {pair('eme', 1)}; memory against "
                     f"Bunyk's ME {pair('me', 2)}, EME {pair('eme', 2)}.")  # fmt: skip
    parts += ["", "What the measurements say about the differences:", ""]
    notes = (bunyk_failures(grouped), eme_against_me(grouped), me_memory(grouped), zsweep_note(grouped))
    parts += [text for text in notes if text]
    return "\n".join(parts)


def bunyk_failures(grouped) -> str | None:
    worse = [(title, size, keyed(cases)[("bunyk", size)]["failed_pixels"], PAPER_BAD_PIXELS[title].get(size) or 0)
             for title, cases in grouped.items() for size in sorted({c["size"] for c in cases})
             if ("bunyk", size) in keyed(cases)]  # fmt: skip
    worse = [w for w in worse if w[2] > w[3]]
    if not worse:
        return None
    title, size, ours, theirs = max(worse, key=lambda w: w[2] - w[3])
    return paragraph(f"""
        * **Bunyk fails more pixels than the paper's Table 2** ({title} {ours} against {theirs} at
          {size}²). Ours keeps everything the paper attributes to it — single-precision face
          parameters computed per face, so two faces round a shared edge differently, and no
          degenerate handling at all — and the datasets' boundary layers are thin: a ray that passes
          within single-precision rounding of an edge finds no next face. The original evidently
          handled some of these rays (its `referredBy` search around an edge, section 3.3, which we
          do not reproduce). Every pixel Bunyk does render matches EME within 1e-4
          (`tests/test_core_baselines.py`).
        """)


def eme_against_me(grouped) -> str | None:
    rows = [(size, by_key[("eme", size)], by_key[("me", size)]) for by_key in map(keyed, grouped.values())
            for size in sorted({s for _, s in by_key}) if ("eme", size) in by_key and ("me", size) in by_key]  # fmt: skip
    if not rows:
        return None
    ratio = [100 * e["render_s"]["median"] / m["render_s"]["median"] for _, e, m in rows]
    smallest = min(size for size, _, _ in rows)
    small = [100 * e["render_s"]["median"] / m["render_s"]["median"] for size, e, m in rows if size == smallest]
    return paragraph(f"""
        * **EME against ME**: EME's time is {_span(ratio)}% of ME's (the paper: 150–250%;
          {_span(small)}% at {smallest}², where most faces are met once and ME pays for creating its
          records). The paper's EME recomputes what ME stores; on today's CPUs recomputing a face's
          three edge values (three cross products from vertices that stay in cache) costs about what
          fetching ME's stored record costs, so the trade the paper measured has mostly gone. Bunyk's
          faces are all precomputed per view, as in the paper.
        """)


def me_memory(grouped) -> str | None:
    me = [c for cases in grouped.values() for c in cases if c["method"] == "me" and c.get("faces_created")]
    bunyk = [c for cases in grouped.values() for c in cases if c["method"] == "bunyk" and c.get("faces")]
    if not (me and bunyk):
        return None
    record = me[0]["bytes"]["faces_vec"] / me[0]["faces_created"]
    face = (bunyk[0]["bytes"]["faces"] + bunyk[0]["bytes"]["face_params"]) / bunyk[0]["faces"]
    share = [100 * m["bytes_total"] / b["bytes_total"] for m in me for b in bunyk
             if (m["title"], m["size"]) == (b["title"], b["size"])]  # fmt: skip
    return paragraph(f"""
        * **ME's memory is {_span(share)}% of Bunyk's** (the paper: 38–76%): our Faces_VEC record is
          {record:.0f} bytes (double-precision edge parameters, which the exact edge signs of the robust
          traversal start from, and the face's vertices to recompute them when the view changes),
          where Bunyk's face with its single-precision parameters is {face:.0f} bytes.
        """)


def zsweep_note(grouped) -> str | None:
    rows = [(c["size"], c) for cases in grouped.values() for c in cases if c["method"] == "zsweep"]
    if len({size for size, _ in rows}) < 2:
        return None
    first = next(iter(grouped.values()))
    mine = sorted((c for c in first if c["method"] == "zsweep"), key=lambda c: c["size"])
    lists = [c["bytes"].get("pixel_lists", 0) / MIB for c in mine]
    return paragraph(f"""
        * **ZSweep** (ours) sweeps the image in bands in parallel and composites early, so at small
          images it is relatively quicker and smaller than the paper's. Its pixel lists (counted at
          their peak, with a 32-byte list header per pixel) make its memory grow with the image as
          the paper says: {lists[0]:.1f} MiB at {mine[0]['size']}² to {lists[-1]:.1f} MiB at
          {mine[-1]['size']}² on {mine[0]['title']}.
        """)


# --- the rest ---


def charts_section(results: dict, figures: dict) -> str:
    text = {
        "time_vs_size": "Render time against image size, per method and peer (median, bars: min–max).",
        "memory_vs_size": "Memory against image size: the core's exact structure bytes (the paper's claim: EME flat, "
                          "ME and ZSweep growing) and every method's peak RSS above the loaded data, VTK's included.",
        "time_vs_cells": "Time against cell count on the generated grids.",
        "speed_vs_accuracy": "Speed against accuracy: render time against max error versus the reference, one point "
                             "per method and integration setting, with the Pareto front.",
        "failures": "Failed or wrong pixels per method and peer on the degenerate views and the stress cases.",
    }  # fmt: skip
    parts = ["## Charts", "", f"Every chart: {caption(results)}."]
    for name, file in figures.items():
        parts += ["", f"**{text[name]}**", "", f"![{name}]({file})"]
    return "\n".join(parts)


def scaling_section(results: dict) -> str:
    plan = results["plan"]
    return paragraph(f"""
        ## Time against cell count

        The generated grids ({', '.join(plan['scaling'])}) at {plan['scaling_size']}², {plan['scaling_repeat']}
        run per case (the mesh build of ours is counted with the conversion to the core's arrays),
        with the caps above.
        """) + "\n\n" + tables.scaling_table(results.get("scaling", []))  # fmt: skip


def accuracy_section(results: dict) -> str:
    accuracy = results["accuracy"]
    rule = accuracy["rule"]
    rows = accuracy["rows"]
    faces_cell = [r for r in rows if r["method"] == "eme" and r["title"].startswith("Room fire")]
    fire = ""
    if faces_cell:
        by = {(r["integration"], r["interpolation"]): r["error"]["max_abs"] for r in faces_cell}
        pairs = [(i, by[(i, "faces")], by[(i, "cell")]) for i, _ in by if (i, "cell") in by]
        fire = ("On the room fire's hexahedra, the paper's face interpolation against each cell's own (trilinear): "
                + "; ".join(f"{i} {f:.1e} → {c:.1e}" for i, f, c in dict.fromkeys(pairs)) + " (max error).")
    picked = rule["picked"]
    if picked:
        verdict = f"By that criterion, computed from the rows below, the integration is **{picked}**"
    elif rule["datasets"]:
        verdict = "No integration meets it on these datasets"
    else:
        verdict = "No paper dataset was run, so it picks nothing here"
    agree = "the same" if picked == accuracy["core_default"] else "not the same"
    return paragraph(f"""
        ## Speed against accuracy

        `bench/accuracy_bench.py` renders each dataset at {accuracy['size']}² (the view and
        transfer function above) with EME and every integration rule (on the hexahedra, with each
        interpolation too) and with the other core methods and the core's default rule (they share
        its integration code), and measures the error against the independent
        reference (`method="reference"`: point location, each cell's own interpolation, adaptive
        Runge–Kutta; checked against closed forms in `tests/test_core_integration.py`) on the
        central {accuracy['window']}×{accuracy['window']} window, which the slow reference renders.
        Render times are of the whole image ({repeats(accuracy['repeat']).lower().removeprefix('times are ')}).
        VTK's ray caster is compared with what it should display in the window: EME with exact
        integration (its own error is in the rows) at VTK's rays, resampled as VTK shows them; its
        image is 8-bit and truncated, so up to 1/255 of its error is quantisation.

        The criterion: *{rule['criterion']}* ({', '.join(rule['datasets']) or 'none run'}). {verdict};
        the core's default (`cellcast_core.DEFAULT_INTEGRATION`, read at run time) is
        **{accuracy['core_default']}**, {agree}. {fire}
        """) + "\n\n" + tables.rule_table(rule) + "\n\n" + tables.accuracy_table(rows)  # fmt: skip


def degenerate_section(results: dict) -> str:
    d = results["degenerate"]
    return paragraph(f"""
        ## Degenerate views

        `bench/degenerate_bench.py`: a constant-density block of {d['n']}³ unit cubes split into 5 and 6
        tetrahedra, seen exactly along each grid axis, orthographic and perspective from a lattice
        point, {d['pixels_per_cell']} pixels a cell; each view twice, with pixel centres (our rays) and
        pixel corners (VTK's) on the lattice. Orthographic, every pixel of the footprint has the same
        chord and must be one flat value. A pixel is judged where the answer is not ambiguous and is
        flat around it; it is wrong when it misses the analytic alpha by more than 1/255 (VTK 2/255)
        or its traversal failed.
        """) + "\n\n" + tables.degenerate_table(d)  # fmt: skip


def stress_section(results: dict) -> str:
    stress = results["stress"]
    overlap = next((f" The case “{name}” is judged against the chord of the two overlapping cubes' union: overlapping "
                    "cells have no single right answer." for name in stress["table"] if "union" in name), "")  # fmt: skip
    known = "".join(f"\n* {name}: " + "; ".join(f"{LABELS[m]}: {why}" for m, why in row.items())
                    for name, row in stress.get("known", {}).items())  # fmt: skip
    return paragraph(f"""
        ## Stress cases: wrong pixels and max error

        `bench/stress_bench.py` renders every case of the stability issue (`tests/test_stress.py`: rays
        aimed at vertices, along edges and in face planes, Delaunay slivers, offsets of 10⁶, graded
        and flat cells, holes, components, joins, inverted and overlapping cells) with each method
        and VTK mapper, against the analytic chord. Each cell: wrong pixels (in brackets, of them the
        ones whose traversal was lost) / max alpha error, over the pixels judged as on the degenerate
        views (tolerance {stress['tolerance']}). n/a: Bunyk takes tetrahedra only (VTK's ray caster
        gets other cells split by `vtkDataSetTriangleFilter`). VTK's ZSweep is not run on the aimed
        views (3×3 pixels 10⁻⁷ across): it scan-converts every projected face, which such a view
        blows up to about 10⁸ pixels, and one render took minutes.{overlap}
        """) + "\n\n" + tables.stress_table(stress) + (f"\n\nOpen core bugs the stress suite knows of:{known}"
                                                        if known else "")  # fmt: skip


def report(results: dict, figures: dict) -> str:
    grouped = by_dataset(results["cases"])
    threads = threads_text(results).removeprefix("render threads: ")
    return "\n\n".join([
        header(results),
        how_to_run(),
        what_is_measured(results),
        targets_section(results),
        differences_section(results),
        "## The run reported here\n\n" + tables.machine_table(results, threads),
        charts_section(results, figures),
        "### Cases refused or crashed\n\n" + tables.errors_table(results["cases"] + results.get("scaling", [])),
        "## The paper's Tables 3–7: ME and EME against the baselines\n\n" + tables.paper_ratio_tables(grouped),
        "## The paper's Table 2: pixels Bunyk failed to render\n\n" + tables.bad_pixels_table(grouped),
        "## EME against VTK's mappers\n\n" + tables.peer_table(grouped),
        "## Time and memory per case\n\n" + tables.time_tables(grouped),
        "## Bytes per structure\n\n" + tables.bytes_tables(grouped),
        "## EME relative to ME\n\n" + tables.eme_vs_me_table(grouped),
        "## Total bytes, smallest against largest image\n\n" + tables.growth_table(grouped),
        scaling_section(results),
        accuracy_section(results),
        degenerate_section(results),
        stress_section(results),
    ]) + "\n"  # fmt: skip
