"""Smoke test of the benchmark: quick mode (python -m bench.run_all --quick, what
`tools/bench.sh --quick` runs after its set-up) runs end to end into a temporary folder and
writes a well-formed report, readable charts and complete results. It checks that they
are produced and well formed, not how fast anything is. About two minutes on 2 cores.
"""

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
NEEDS = "tools/test.sh installs it (pip install -r tools/requirements-bench.txt into .venv)"

pytest.importorskip("vtk", reason=f"the benchmark's VTK peers need the vtk package: {NEEDS}")
pytest.importorskip("matplotlib", reason="the benchmark's charts need matplotlib (tools/requirements-dev.txt)")
from bench import vtk_peer  # noqa: E402  (after the skips: it needs the benchmark's packages)
from bench.datasets import PAPER_DATASETS  # noqa: E402
from bench.renderers import ALL_METHODS  # noqa: E402
from fixtures.data import data_file  # noqa: E402

SECTIONS = [
    "# Benchmarks",
    "## How to run it",
    "## What is measured",
    "## Targets, and where we stand",
    "## The core's speed and memory: the targets of issues #27 and #14",
    "## Render time against density, logarithmic range and camera (issue #32)",
    "## Anti-aliasing: cost against error (issue #31)",
    "## Where our numbers differ from the paper's, and why",
    "## The run reported here",
    "## Charts",
    "## The paper's Tables 3–7: ME and EME against the baselines",
    "## The paper's Table 2: pixels Bunyk failed to render",
    "## EME against VTK's mappers",
    "## Time and memory per case",
    "## Bytes per structure",
    "## Time against cell count",
    "## Speed against accuracy",
    "## Degenerate views",
    "## Stress cases: wrong pixels and max error",
]
CASE_FIELDS = {
    "dataset",
    "method",
    "size",
    "threads",
    "build_s",
    "render_s",
    "cell_steps_per_s",
    "bytes",
    "bytes_total",
    "peak_rss_mb",
    "render_rss_mb",
    "failed_pixels",
}
METHODS = set(ALL_METHODS)


def needs_blunt_fin():
    """Skips the calling test, saying where it looked, without the Blunt Fin's files: the
    quick run measures its density, side-by-side and anti-aliasing parts on it (without
    them it runs the other parts on generated stand-ins, and says so in the report)."""
    for relative in PAPER_DATASETS["bluntfin"].files:
        data_file(relative)


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    if vtk_peer.offscreen_window() is None:
        pytest.skip("VTK cannot render off-screen here (EGL or OSMesa): tools/bench.sh installs libosmesa6 as root")
    out = tmp_path_factory.mktemp("bench")
    done = subprocess.run(
        [sys.executable, "-m", "bench.run_all", "--quick", "--out-dir", str(out)],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=1200,
    )
    assert done.returncode == 0, done.stdout[-4000:] + done.stderr[-4000:]
    return out


def test_results_hold_machine_command_and_every_part(quick_run):
    results = json.loads((quick_run / "results.json").read_text())
    assert {"cpu", "cores", "git_commit", "threads_requested", "vtk"} <= set(results["machine"])
    assert results["command"] and results["mode"] == "quick"
    cases = [c for c in results["cases"] if "error" not in c]
    assert {c["method"] for c in cases} >= METHODS - {"vtk-zsweep"}
    for case in cases + results["scaling"]:
        assert CASE_FIELDS <= set(case), case["method"]
        assert set(case["render_s"]) == {"median", "min", "max"}
        assert case["render_s"]["min"] <= case["render_s"]["median"] <= case["render_s"]["max"]
    assert {c["method"] for c in results["scaling"]} == METHODS
    assert all(row["error"]["max_abs"] >= 0 for row in results["accuracy"]["rows"])
    assert results["accuracy"]["core_default"] and "picked" in results["accuracy"]["rule"]
    assert {s["method"] for s in results["degenerate"]["summary"]} == METHODS
    assert set(results["stress"]["methods"]) == METHODS and results["stress"]["table"]
    assert results["beer_lambert"]["rows"]
    needs_blunt_fin()
    density = results["density"]["current"]["rows"]
    assert {r["part"] for r in density} == {"density", "log", "camera"} and all(r["seconds"] > 0 for r in density)
    aa = results["antialiasing"]["rows"]
    assert {(r["sampling"], r["samples"]) for r in aa} == {
        ("one ray", 1),
        ("uniform", 4),
        ("adaptive", 4),
        ("adaptive", 8),
        ("adaptive", 16),
        ("uniform", 16),
    }
    # Uniform sampling casts its samples at every pixel, adaptive only where it refines.
    assert all(r["rays_per_pixel"] == r["samples"] for r in aa if r["sampling"] != "adaptive")
    assert all(1 < r["rays_per_pixel"] < r["samples"] and r["cpu_s"] > 0 for r in aa if r["sampling"] == "adaptive")


def _tables(markdown: str):
    """Each Markdown table as its list of rows (lists of cells)."""
    table = []
    for line in markdown.splitlines() + [""]:
        if line.startswith("|"):
            table.append([cell.strip() for cell in line.strip("|").split("|")])
        elif table:
            yield table
            table = []


def test_report_has_every_section_and_well_formed_tables(quick_run):
    report = (quick_run / "BENCHMARKS.md").read_text()
    headings = [line for line in report.splitlines() if line.startswith("#")]
    for section in SECTIONS:
        assert section in headings, section
    assert "quick run" in report
    assert "docs/BENCHMARKS.template.md" in report.split("## How to run it")[0], "say near the top what to edit"
    tables = list(_tables(report))
    assert len(tables) >= 10
    for table in tables:
        assert len(table) >= 3, table  # header, rule, at least one row
        assert all(set(cell) <= set("-:") for cell in table[1]), table[1]
        assert {len(row) for row in table} == {len(table[0])}, table[0]
    assert "{" not in re.sub(r"`[^`]*`", "", report), "an unfilled template"


def test_core_targets_are_measured_side_by_side_and_tabulated(quick_run):
    """Issues #27's and #14's table: every renderer timed in the same rounds, bytes and build
    time per tetrahedron, the new transfer function's time; each row in the report with its
    target (the quick run leaves out only the 10^8-tetrahedron meshes and the profile)."""
    from bench.core_targets_report import ROWS

    needs_blunt_fin()
    targets = json.loads((quick_run / "results.json").read_text())["core_targets"]
    (case,) = targets["side_by_side"]
    assert set(case["render_s"]) == {"eme", "me", "bunyk", "vtk-raycast"} and min(case["render_s"].values()) > 0
    assert case["eme_steps_per_s_per_thread"] > 0
    (grid,) = targets["builds"]
    assert grid["build_s"] > 0 and grid["bytes_total"] > 16 * grid["cells"]  # four vertex indices a tet, at least
    assert all(seconds > 0 for seconds in targets["transfer_function"]["seconds"].values())
    assert targets["thread_speedup"][0]["speedup"] > 0
    section = (quick_run / "BENCHMARKS.md").read_text().split("## The core's speed and memory")[1].split("\n## ")[0]
    (table, *_) = _tables(section)
    assert [row[0] for row in table[2:]] == [row.label for row in ROWS]
    unmeasured = {row[0] for row in table[2:] if row[2] == "not measured"}
    at_1e8 = {row.label for row in ROWS if "10^8" in row.label and "10^6" not in row.label}
    assert unmeasured == at_1e8 | {"EME instructions a cell step (the profile's render)"}, unmeasured
    assert "No profile in this run" in section


def test_charts_are_linked_and_readable(quick_run):
    from matplotlib import image

    needs_blunt_fin()  # the anti-aliasing chart's
    report = (quick_run / "BENCHMARKS.md").read_text()
    linked = re.findall(r"!\[[^\]]*\]\(([^)]+\.png)\)", report)
    assert len(linked) == 6
    for name in linked:
        pixels = image.imread(quick_run / name)
        assert pixels.ndim == 3 and pixels.shape[0] > 200 and pixels.shape[1] > 400, name
        assert pixels.std() > 0.01, f"{name} is blank"


def test_one_part_is_measured_again_and_the_report_says_so(quick_run, tmp_path):
    """`--only PART` re-measures that part into the results and keeps every other part as it
    was; the report's machine table names the part with the commit and command that
    re-measured it."""
    (tmp_path / "results.json").write_bytes((quick_run / "results.json").read_bytes())
    before = json.loads((tmp_path / "results.json").read_text())
    done = subprocess.run(
        [sys.executable, "-m", "bench.run_all", "--quick", "--out-dir", str(tmp_path), "--only", "beer_lambert"],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stdout[-4000:] + done.stderr[-4000:]
    after = json.loads((tmp_path / "results.json").read_text())
    assert [r["sections"] for r in after["reruns"]] == [["beer_lambert"]]
    assert after["reruns"][0]["machine"]["date"] and after["beer_lambert"]["rows"]
    for key in ("cases", "scaling", "degenerate", "accuracy", "stress", "machine", "command"):
        assert after[key] == before[key], key
    machine_rows = (tmp_path / "BENCHMARKS.md").read_text().split("## The run reported here")[1].split("## Charts")[0]
    assert "re-measured: beer_lambert" in machine_rows and "--only beer_lambert" in machine_rows


def test_committed_report_is_what_the_generator_writes(tmp_path):
    """docs/BENCHMARKS.md is regenerated by every benchmark run: text typed into it instead of
    docs/BENCHMARKS.template.md is lost at the next run (an anti-aliasing section was, once).
    The report made again from the committed results must be the committed page."""
    docs = Path(__file__).resolve().parent.parent / "docs"
    done = subprocess.run(
        [sys.executable, "-m", "bench.run_all", "--report-only", "--docs-dir", str(tmp_path)],
        cwd=docs.parent,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stdout[-4000:] + done.stderr[-4000:]
    regenerated = (tmp_path / "BENCHMARKS.md").read_text()
    assert regenerated == (docs / "BENCHMARKS.md").read_text(), (
        "docs/BENCHMARKS.md differs from the report made from bench/results.json: edit "
        "docs/BENCHMARKS.template.md (text) or bench/report_tables.py (tables), then run "
        "`.venv/bin/python -m bench.run_all --report-only`"
    )
