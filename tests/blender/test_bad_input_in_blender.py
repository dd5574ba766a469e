"""Bad input in Blender: every kind of bad file ends in a readable error, changes nothing.

Imports of corrupt, truncated, wrongly typed, missing files, of files with a bad field or
bad cells, fail with an ERROR report and leave every data-block as it was; renders of a
saved scene whose volume file went bad fail with the message (as a batch render, with a
non-zero exit); the .blend on disk is unchanged and reopens the same; Blender never
crashes. NaN scalars import and render, with warnings, transparent where they are NaN.

(Named apart from tests/test_bad_input.py, the readers' matrix: pytest cannot collect two
test modules of the same name from folders without __init__.py.)
"""

import json
import math
import os
import re
import subprocess

import numpy as np

from conftest import SESSION_SCRIPT, SESSION_TIMEOUT_S
from exr_files import read_channels
from fixtures.volume_files import (
    write_bad_cells,
    write_cube,
    write_garbage,
    write_half_nan_cube,
    write_png,
    write_short_field,
    write_surface_only,
    write_tets,
    write_truncated,
)


def bad_files(tmp_path):
    """{defect: path} of one file per kind of bad input."""
    complete = write_cube(tmp_path / "complete.vtu", n=4)
    empty = tmp_path / "empty.vtu"
    empty.write_bytes(b"")
    return {
        "missing": str(tmp_path / "missing.vtu"),
        "truncated": write_truncated(tmp_path / "truncated.vtu", complete, 0.6),
        "corrupt": write_garbage(tmp_path / "garbage.msh"),
        "png": write_png(tmp_path / "picture.vtk"),
        "empty": str(empty),
        "surface_only": write_surface_only(tmp_path / "triangles.vtu"),
        "short_field": write_short_field(tmp_path / "short_field.vtu"),
        "bad_cells": write_bad_cells(tmp_path / "bad_cells.vtu"),
    }


# What each message must say besides the file's name.
PROBLEMS = {
    "missing": "no such file|not found",
    "truncated": "truncated or corrupt",
    "corrupt": "truncated or corrupt",
    "png": "truncated or corrupt",
    "empty": "truncated or corrupt",
    "surface_only": "no volume cells",
    "short_field": r'len\(points\) = 64, but len\(point_data\["density"\]\) = 59',
    "bad_cells": "cell 1 refers to vertex 9",
    "no_field": "no point field 'density'",
}


def assert_reads_well(message, path, problem):
    """An ERROR report (not a Python traceback) naming the file and the problem."""
    assert message is not None, f"{path}: no error"
    assert message.startswith("Error: ") and "Traceback" not in message, message
    assert os.path.basename(path) in message, message
    assert re.search(problem, message), f"{problem!r} not in {message!r}"


def test_bad_files_fail_cleanly_and_nan_renders_with_a_warning(blender, tmp_path):
    volume = write_cube(tmp_path / "volume.vtu", n=4)
    files = bad_files(tmp_path)
    renders = {case: path for case, path in files.items() if case != "missing"}
    renders["missing"] = None  # the volume's file deleted
    renders["no_field"] = write_tets(tmp_path / "other_fields.vtu")  # has no "density"
    found = blender.run("bad_input", volume_path=volume, imports=files, renders=renders,
                        nan_path=write_half_nan_cube(tmp_path / "half_nan.vtu"),
                        blend_path=str(tmp_path / "scene.blend"), exr_path=str(tmp_path / "nan"))
    assert found["good_render"] is None

    for case, path in files.items():
        imported = found["imports"][case]
        assert_reads_well(imported["error"], path, PROBLEMS[case])
        assert imported["unchanged"], f"a failed import of {case} changed the data"
    for case in renders:
        rendered = found["renders"][case]
        # The message names the object and its file, whatever the file now holds.
        assert_reads_well(rendered["error"], volume, PROBLEMS[case])
        assert "Object 'volume'" in rendered["error"], rendered["error"]
        assert rendered["unchanged"], f"a failed render of {case} changed the data"
    assert found["blend_unchanged"] and found["reopened_same"]

    # NaN where x > 0: 32 of the 64 cells. Warned about on import and on render ...
    nan_import, nan_render = found["nan_import"], found["nan_render"]
    assert nan_import["error"] is None and nan_render["error"] is None
    assert "Warning: half_nan.vtu: cell field 'density' has 32 NaN or infinite values of 64" in nan_import["printed"]
    assert (f"Warning: Object {nan_render['object']!r}: field 'density' has 32 NaN or infinite values; "
            f"they render transparent") in nan_render["printed"]
    # ... and transparent: the cube spans columns and rows 8..23 of 32, x < 0 is 8..15.
    alpha = read_channels(nan_render["exr"])["ViewLayer.Combined.A"]
    assert np.allclose(alpha[9:23, 9:15], 1.0 - math.exp(-0.5 * 2.0), atol=2e-3)
    assert np.all(alpha[:, 16:] == 0.0)


def run_uncaught(blender, scenario, **args):
    """A session whose errors are not caught by the scenario: the finished process, as a
    render farm sees it (BlenderLine.run insists on success)."""
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(blender.user_resources), PYTHONNOUSERSITE="1")
    return subprocess.run([str(blender.python), str(SESSION_SCRIPT), scenario, json.dumps(args)],
                          env=env, capture_output=True, text=True, timeout=SESSION_TIMEOUT_S)


def test_batch_render_warns_on_nan_and_exits_non_zero_on_a_bad_frame(blender, tmp_path):
    """Frame 1 has NaN scalars (rendered, with a warning), frame 2 a truncated file: the
    batch stops there with exit status 1 and the message; frame 2 is not written."""
    write_half_nan_cube(tmp_path / "flow_0001.vtu")
    write_truncated(tmp_path / "flow_0002.vtu", write_cube(tmp_path / "complete.vtu", n=4), 0.6)
    done = run_uncaught(blender, "batch_render_sequence", sequence_pattern=str(tmp_path / "flow_####.vtu"),
                        blend_path=str(tmp_path / "scene.blend"))
    log = f"exit {done.returncode}\n{done.stdout[-4000:]}\n{done.stderr[-4000:]}"
    assert done.returncode == 1, log  # an error, not a crash (a signal would be negative)
    assert "RuntimeError: Error: Object 'flow_0001'" in done.stderr, log
    assert "flow_0002.vtu" in done.stderr and "truncated or corrupt" in done.stderr, log
    assert "field 'density' has 32 NaN or infinite values" in done.stdout, log
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["frame_0001.png"]
