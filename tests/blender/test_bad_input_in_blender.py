"""Bad input in Blender: every kind of bad file ends in a readable error, changes nothing.

Imports of corrupt, truncated, wrongly typed, missing files, of files with a bad field or
bad cells, fail with an ERROR report and leave every data-block as it was; renders of a
saved scene whose volume file went bad fail with the message (as a batch render, with a
non-zero exit); the .blend on disk is unchanged and reopens the same; Blender never
crashes. NaN scalars import and render, with warnings, transparent where they are NaN. A
mesh that folds over itself renders with warnings, its rays through the fold marked failed.

(Named apart from tests/test_bad_input.py, the readers' matrix: pytest cannot collect two
test modules of the same name from folders without __init__.py.)
"""

import math
import os
import re

import numpy as np

from exr_files import read_channels
from fixtures.volume_files import (
    write_bad_cells,
    folded_tets,
    write_cube,
    write_folded_tets,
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
    "short_field": r'"density".*59 values, expected 64',
    "bad_cells": "cell 1 refers to vertex 9",
    "no_field": "no cell field 'radius'",  # the cube's point field "density" is constant: not its default
}


def assert_reads_well(message, path, problem):
    """An ERROR report (not a Python traceback) naming the file and the problem."""
    assert message is not None, f"{path}: no error"
    assert message.startswith("Error: ") and "Traceback" not in message, message
    assert os.path.basename(path) in message, message
    assert re.search(problem, message), f"{problem!r} not in {message!r}"


# --- in Blender ---------------------------------------------------------------------------------


def _data_blocks():
    """{collection: sorted names} of every data-block collection in bpy.data, minus Blender's
    own Render Result image (a render makes it whether or not it succeeds)."""
    import bpy

    found = {}
    for name in dir(bpy.data):
        collection = getattr(bpy.data, name, None)
        if isinstance(collection, bpy.types.bpy_prop_collection):
            found[name] = sorted(
                item.name
                for item in collection
                if not (isinstance(item, bpy.types.Image) and item.type == "RENDER_RESULT")
            )
    return found


def _file_digest(path):
    import hashlib

    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


def _replace_file(path, content_path, mtime_ns):
    """`path` now holds `content_path`'s bytes (or is gone, for None), with a new mtime so
    that no cached mesh of the old content is taken for it."""
    if content_path is None:
        os.remove(path)
        return
    with open(content_path, "rb") as source, open(path, "wb") as target:
        target.write(source.read())
    os.utime(path, ns=(mtime_ns, mtime_ns))


def _seen_from_above(path):
    """(In Blender) (scene, object): a 32 x 32 scene whose orthographic camera at z = 10 looks
    down -z over [-2, 2]^2, and `path` imported into it with a constant transfer function."""
    from scene_helpers import add_camera, constant_transfer_function, empty_scene, import_volume

    scene = empty_scene(32, 32)
    add_camera(scene, location=(0.0, 0.0, 10.0), ortho_scale=4.0)
    obj = import_volume(path)
    constant_transfer_function(obj, 1.0, 0.5)
    return scene, obj


def bad_input(volume_path, imports, renders, nan_path, blend_path, exr_path):
    """(In Blender) Bad files in a saved scene that renders `volume_path` (a good file):
    - `imports` {case: path}: each import must fail with an ERROR report and no new data;
    - `renders` {case: path or None}: each is copied over `volume_path` (None deletes it)
      and the scene rendered: each render must fail with the message, changing nothing;
    - afterwards the .blend on disk is unchanged and reopens with the same data;
    - `nan_path` (a field with NaN values) imports and renders with warnings;
    - a legend's label format that formats no single number fails the render, saying so."""
    import bpy
    from scene_helpers import (
        add_camera,
        constant_transfer_function,
        empty_scene,
        printed_by,
        render_error,
        write_multilayer_exr,
    )

    scene, obj = _seen_from_above(volume_path)
    bpy.ops.wm.save_as_mainfile(filepath=blend_path)
    saved = {
        "digest": _file_digest(blend_path),
        "data": _data_blocks(),
        "settings": [obj.name, obj.cellcast.filepath, obj.cellcast.field],
    }
    found = {"good_render": render_error(scene), "imports": {}, "renders": {}}
    obj.cellcast.show_legend, obj.cellcast.legend_format = True, "%d %d"  # a label format of two numbers
    found["bad_format"] = render_error(scene)
    obj.cellcast.show_legend, obj.cellcast.legend_format = False, "%.4g"

    for case, path in imports.items():
        before = _data_blocks()
        error, printed = printed_by(lambda: bpy.ops.cellcast.import_volume(filepath=path))
        found["imports"][case] = {"error": error, "unchanged": _data_blocks() == before}

    good_content = volume_path + ".good"
    os.rename(volume_path, good_content)
    mtime_ns = os.stat(good_content).st_mtime_ns
    for case, path in renders.items():
        mtime_ns += 10**9
        _replace_file(volume_path, path, mtime_ns)
        before = _data_blocks()
        error, printed = printed_by(bpy.ops.render.render)
        found["renders"][case] = {"error": error, "unchanged": _data_blocks() == before}
    _replace_file(volume_path, good_content, mtime_ns + 10**9)

    found["blend_unchanged"] = _file_digest(blend_path) == saved["digest"]
    bpy.ops.wm.open_mainfile(filepath=blend_path)
    reopened = bpy.data.objects[saved["settings"][0]]
    found["reopened_same"] = (
        _data_blocks() == saved["data"]
        and [reopened.name, reopened.cellcast.filepath, reopened.cellcast.field] == saved["settings"]
    )

    scene = empty_scene(32, 32)
    add_camera(scene, location=(0.0, 0.0, 10.0), ortho_scale=4.0)
    error, printed = printed_by(lambda: bpy.ops.cellcast.import_volume(filepath=nan_path))
    found["nan_import"] = {"error": error, "printed": printed}
    obj = bpy.context.object
    constant_transfer_function(obj, 1.0, 0.5)
    error, printed = printed_by(lambda: write_multilayer_exr(scene, exr_path))
    found["nan_render"] = {"error": error, "printed": printed, "exr": exr_path + ".exr", "object": obj.name}
    return found


def test_bad_files_fail_cleanly_and_nan_renders_with_a_warning(blender, tmp_path):
    volume = write_cube(tmp_path / "volume.vtu", n=4)
    files = bad_files(tmp_path)
    renders = {case: path for case, path in files.items() if case != "missing"}
    renders["missing"] = None  # the volume's file deleted
    renders["no_field"] = write_tets(tmp_path / "other_fields.vtu")  # has no "radius"
    found = blender.run(
        bad_input,
        volume_path=volume,
        imports=files,
        renders=renders,
        nan_path=write_half_nan_cube(tmp_path / "half_nan.vtu"),
        blend_path=str(tmp_path / "scene.blend"),
        exr_path=str(tmp_path / "nan"),
    )
    assert found["good_render"] is None
    assert "Object 'volume': the legend's label format '%d %d' does not format one number" in found["bad_format"], (
        found["bad_format"]
    )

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
    assert (
        f"Warning: Object {nan_render['object']!r}: field 'density' has 32 NaN or infinite values; "
        f"they render transparent"
    ) in nan_render["printed"]
    # ... and transparent: the cube spans columns and rows 8..23 of 32, x < 0 is 8..15.
    alpha = read_channels(nan_render["exr"])["ViewLayer.Combined.A"]
    assert np.allclose(alpha[9:23, 9:15], 1.0 - math.exp(-0.5 * 2.0), atol=2e-3)
    assert np.all(alpha[:, 16:] == 0.0)


def folded_render(path, exr_path):
    """(In Blender) `path` imported and rendered to a multilayer EXR with the Failed pass, under
    an orthographic camera looking down -z over [-2, 2]^2 (32 x 32 pixels); what the
    render printed, what a ZSweep render printed, and what the Volume Data panel lists once
    the volume is loaded."""
    import bpy
    from scene_helpers import addon_module, printed_by, write_multilayer_exr

    scene, obj = _seen_from_above(path)
    scene.view_layers[0].cellcast.use_pass_failed = True
    error, printed = printed_by(lambda: write_multilayer_exr(scene, exr_path))
    scene.cellcast.method = "ZSWEEP"  # a method whose sweep does not mark them
    _, zsweep_printed = printed_by(lambda: write_multilayer_exr(scene, exr_path + "_zsweep"))
    bpy.ops.cellcast.load_volume()  # the panel's memory rows are the loaded mesh's
    summary = addon_module("ui.volume_summary").volume_summary(obj, scene.frame_current)
    return {
        "error": error,
        "printed": printed,
        "zsweep_printed": zsweep_printed,
        "exr": exr_path + ".exr",
        "object": obj.name,
        "summary": summary,
    }


def test_a_folded_mesh_renders_with_its_fold_marked_failed_and_said(blender, tmp_path):
    """A mesh deformed past validity (fixtures' write_folded_tets: the cells around one moved
    point turned over, overlapping the cells above) renders, says that its cells fold and that
    pixels are marked failed, and the Failed pass marks them: only over the folded cells
    (x in [0, 1], y in [-0.5, 0.5]: columns 16..23, rows 12..19 of the 32 x 32 view of
    [-2, 2]^2), and most of that square (every ray there crosses the folded layer, but a ray
    may pass between the cells that turned over)."""
    import cellcast_core as cc  # this process's core, not Blender's: read here, not in Blender

    path = write_folded_tets(tmp_path / "folded.vtu")
    points, tets = folded_tets()
    folded_cells = cc.Mesh(points, tets.astype(np.uint32)).info()["folded_cells"]
    assert folded_cells > 0
    found = blender.run(folded_render, path=path, exr_path=str(tmp_path / "folded"))
    assert found["error"] is None, found["error"]
    assert (
        f"Warning: Object {found['object']!r}: {folded_cells:,} cells of its mesh fold over their neighbours"
    ) in found["printed"], found["printed"]
    assert re.search(r"Warning: \d+ pixels could not be traced right and are marked failed", found["printed"])
    # ZSweep's sweep sees the overlap unmarked, and says so.
    marking = r"ZSWEEP does not mark the pixels whose rays cross them \(([A-Z]+(, )?)+ mark them failed\)"
    assert re.search(marking, found["zsweep_printed"]) and "EME" in found["zsweep_printed"], found["zsweep_printed"]
    failed = read_channels(found["exr"])["ViewLayer.Failed.X"]
    rows, cols = np.nonzero(failed)
    assert set(rows) <= set(range(12, 20)) and set(cols) <= set(range(16, 24)), (sorted(set(rows)), sorted(set(cols)))
    assert failed[12:20, 16:24].mean() > 0.5
    assert [f"{folded_cells:,} cells fold over their neighbours: rays through them are marked failed", "ERROR"] in [
        list(row[1:]) for row in found["summary"]
    ], found["summary"]


def batch_render_sequence(sequence_pattern, blend_path):
    """(In Blender) A render farm's job: the .blend of scene_helpers.save_animation, opened
    and rendered as `blender -b scene.blend -a` would, nothing caught: a failing frame ends
    the process with a non-zero exit (the runner exits 1 on the uncaught error)."""
    import bpy
    from scene_helpers import save_animation

    save_animation(sequence_pattern, blend_path, frames=[1, 2])
    bpy.ops.wm.open_mainfile(filepath=blend_path)
    bpy.ops.render.render(animation=True)
    return {"finished": True}


def test_batch_render_warns_on_nan_and_exits_non_zero_on_a_bad_frame(blender, tmp_path):
    """Frame 1 has NaN scalars (rendered, with a warning), frame 2 a truncated file: the
    batch stops there with exit status 1 and the message; frame 2 is not written."""
    write_half_nan_cube(tmp_path / "flow_0001.vtu")
    write_truncated(tmp_path / "flow_0002.vtu", write_cube(tmp_path / "complete.vtu", n=4), 0.6)
    # The finished process, as a render farm sees it (blender.run insists on success).
    done = blender.session(
        batch_render_sequence,
        sequence_pattern=str(tmp_path / "flow_####.vtu"),
        blend_path=str(tmp_path / "scene.blend"),
    )
    log = f"exit {done.returncode}\n{done.stdout[-4000:]}\n{done.stderr[-4000:]}"
    assert done.returncode == 1, log  # an error, not a crash (a signal would be negative)
    assert "RuntimeError: Error: Object 'flow_0001'" in done.stderr, log
    assert "flow_0002.vtu" in done.stderr and "truncated or corrupt" in done.stderr, log
    assert "field 'density' has 32 NaN or infinite values" in done.stdout, log
    # Frame 1 renders over the range of the frames that can be read, and says which it left out.
    assert "flow_0002.vtu" in done.stdout and "leaves this frame out" in done.stdout, log
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["frame_0001.png"]
