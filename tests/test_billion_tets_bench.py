"""The billion-tetrahedra benchmark's two halves on a grid small enough to check (issue 28):
the file it writes a layer at a time is the Delta Wing stand-in the fixtures build whole,
and its frame rendered as bands, each band's process reading only the cells its rays can
reach, is the frame rendered whole from the same file, bit for bit."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

import cellcast_core
from fixtures.grids import delta_wing_standin

ROOT = Path(__file__).resolve().parent.parent


def test_written_grid_is_the_stand_in(tmp_path, monkeypatch):
    import bench.billion_tets_bench as bench

    # Blocks of 4 KiB: the connectivity (5 * 8^3 tets * 16 B = 40,960 B) is ten full blocks,
    # the points (9^3 * 12 B = 8,748 B) two and a partial one.
    monkeypatch.setattr(bench, "BLOCK", 4096)
    path = tmp_path / "grid.vtu"
    written = bench.write_grid(path, 9)
    data = cellcast_core.read_vtk(str(path))
    whole = delta_wing_standin((9, 9, 9))
    assert written["cells"] == len(whole.cells) == 5 * 8**3
    assert np.array_equal(data["connectivity"].reshape(-1, 4), whole.cells)
    assert np.array_equal(data["types"], np.full(len(whole.cells), 10))
    # float32 in the file: the stand-in's float64 points and field rounded once.
    assert np.array_equal(data["points"], whole.points.astype(np.float32))
    field = whole.point_fields["vorticity"]
    assert np.array_equal(data["point_data"]["vorticity"], field.astype(np.float32))
    assert written["range"] == [float(field.astype(np.float32).min()), float(field.astype(np.float32).max())]


def test_bands_in_their_own_processes_make_the_whole_frame(tmp_path):
    done = subprocess.run(
        [sys.executable, "-m", "bench.billion_tets_bench", "--side", "12", "--tiles", "3", "--size", "96", "54"]
        + ["--file", str(tmp_path / "grid.vtu"), "--check", "--threads", "1"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    report = json.loads(done.stdout[done.stdout.index("{") :])
    assert report["identical"], "the bands assembled differ from the frame rendered whole"
    kept = [tile["kept_cells"] for tile in report["tiles"]]
    assert max(kept) < report["whole"]["kept_cells"] == 5 * 11**3, f"a band kept every cell: {kept}"
    assert all(tile["failed"] == 0 for tile in report["tiles"])
    assert not (tmp_path / "grid.vtu").exists(), "the file is removed unless --keep-file"
