"""Render farms: a scene's volume files travel with the job, packed by Blender Asset Tracer
(BAT, Flamenco's packer, run as `bat pack` from the test environment) or by Cellcast's own
Pack for Render Farm; the packed job renders, in a fresh Blender session with factory
settings, the same pixels as the scene before packing, with the original folder gone."""

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from exr_files import read_channels
from fixtures.paraview_files import write_multiblock, write_pvd, write_time_series, write_vtk_cube
from fixtures.volume_files import write_cube, write_gradient_cube

BAT = [sys.executable, "-m", "blender_asset_tracer"]
FRAMES = (1, 2)


def save_rendering_exr_frames(scene, blend_path):
    """(In Blender) Save the scene as `blend_path`, rendering each frame to //out/frame_####.exr."""
    import bpy

    if bpy.app.version >= (5, 0, 0):
        scene.render.image_settings.media_type = "IMAGE"
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.filepath = "//out/frame_####"
    bpy.ops.wm.save_as_mainfile(filepath=blend_path)


def save_two_volumes(folder, blend_path):
    """(In Blender) A .blend in `folder` rendering frames 1-2 of two volumes: a frame sequence
    (flow_####.vtu, stored relative to the .blend) and a single file (single.vtu, stored
    absolute, so a packer has to rewrite it), each frame to //out/frame_####.exr."""
    import bpy
    from scene_helpers import add_camera, empty_scene, import_volume

    scene = empty_scene(24, 16)
    bpy.ops.wm.save_as_mainfile(filepath=blend_path)
    add_camera(scene, location=(0.0, 0.0, 10.0), ortho_scale=7.0)
    sequence = import_volume(os.path.join(folder, "flow_0001.vtu"))
    single = import_volume(os.path.join(folder, "single.vtu"), relative_path=False)
    sequence.location.x, single.location.x = -1.6, 1.6
    for obj in (sequence, single):
        obj.cellcast.use_auto_range = False
        obj.cellcast.range_min, obj.cellcast.range_max = 0.0, 1.0
    scene.frame_start, scene.frame_end = FRAMES
    save_rendering_exr_frames(scene, blend_path)
    return {
        name: {"filepath": obj.cellcast.filepath, "holder": obj.cellcast.file_holder.filepath}
        for name, obj in (("sequence", sequence), ("single", single))
    }


def render_job(blend_path):
    """(In Blender) `blender -b job.blend -a` on a worker: the paths the volumes read (the
    last frame's file, and every file a read of it opens), and the error if any."""
    import bpy
    from scene_helpers import addon_module

    bpy.ops.wm.open_mainfile(filepath=blend_path)
    meshes = addon_module("volume_object.frame_reads")
    volumes = [obj for obj in bpy.data.objects if obj.cellcast.is_volume]
    files = {obj.name: meshes.source_file(obj, FRAMES[-1]) for obj in volumes}
    read = {
        obj.name: sorted(
            meshes.frame_read(obj, FRAMES[-1]).volume_files()
            + [meshes.solution_file(obj)] * bool(obj.cellcast.q_filepath)
        )
        for obj in volumes
    }
    try:
        bpy.ops.render.render(animation=True)
        error = None
    except RuntimeError as failure:
        error = str(failure)
    # The holders are Volume data-blocks: Blender must never try to read a .vtu as OpenVDB.
    loaded = [volume.name for volume in bpy.data.volumes if volume.grids.is_loaded]
    return {"error": error, "files": files, "read": read, "holders_loaded": loaded}


def pack_with_operator(blend_path, directory):
    """(In Blender) File > External Data > Pack for Render Farm, as a script calls it; the
    open file's paths and name before and after, and the error if any."""
    import bpy

    bpy.ops.wm.open_mainfile(filepath=blend_path)

    def state():
        return {
            "blend": bpy.data.filepath,
            "paths": sorted(
                (o.name, o.cellcast.filepath, o.cellcast.q_filepath) for o in bpy.data.objects if o.cellcast.is_volume
            ),
        }

    before = state()
    try:
        bpy.ops.cellcast.pack_render_farm(directory=directory)
        error = None
    except RuntimeError as failure:
        error = str(failure)
    return {"before": before, "after": state(), "error": error}


def _images(out_folder):
    return {frame: read_channels(Path(out_folder) / f"frame_{frame:04d}.exr") for frame in FRAMES}


def _assert_same_images(expected, got):
    for frame in FRAMES:
        assert expected[frame].keys() == got[frame].keys()
        for channel, pixels in expected[frame].items():
            assert np.array_equal(pixels, got[frame][channel]), (frame, channel)


def _project(tmp_path):
    project = tmp_path / "project"
    project.mkdir()
    # The field grows from frame to frame, so a wrong frame file shows; file 3 lies outside
    # the frame range (BAT packs it too, the operator does not).
    for number in (1, 2, 3):
        write_cube(project / f"flow_{number:04d}.vtu", value=0.25 * number)
    write_gradient_cube(project / "single.vtu", 1.0)
    return project


def _bat_pack(blend, target):
    done = subprocess.run([*BAT, "pack", str(blend), str(target)], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "missing" not in (done.stdout + done.stderr).lower(), done.stdout + done.stderr
    return done


def _needs_bat(blender):
    pytest.importorskip(
        "blender_asset_tracer", reason="no BAT in the test environment: pip install -r tools/requirements-dev.txt"
    )
    # Blender 5.0 and newer save .blend files zstd-compressed (4.x does not by default); BAT
    # reads those only with the zstandard module (an extra of its package, bundled with
    # Blender's own Python, where Flamenco's add-on runs BAT).
    if int(blender.line.split(".")[0]) >= 5:
        pytest.importorskip(
            "zstandard",
            reason=f"Blender {blender.line} writes zstd-compressed .blend files: "
            f"BAT reads them only with the zstandard module",
        )


def _packs_and_renders_the_same(blender, tmp_path):
    _needs_bat(blender)
    project = _project(tmp_path)
    blend = project / "scene.blend"
    saved = blender.run(save_two_volumes, folder=str(project), blend_path=str(blend))
    assert saved["sequence"]["filepath"] == "//flow_####.vtu"
    assert saved["sequence"]["holder"] == "//flow_0001.vtu", "BAT expands a sequence from a frame file"
    assert saved["single"]["filepath"] == str(project / "single.vtu")
    before = blender.run(render_job, blend_path=str(blend))
    assert before["error"] is None and before["holders_loaded"] == [], before
    expected = _images(project / "out")
    assert not np.array_equal(expected[1]["A"], expected[2]["A"]), "the two frames differ"

    bat_job = tmp_path / "bat_job"
    _bat_pack(blend, bat_job)
    packed = sorted(str(p.relative_to(bat_job)) for p in bat_job.rglob("*.vtu"))
    assert packed == [
        "_outside_project" + str(project / "single.vtu"),
        "flow_0001.vtu",
        "flow_0002.vtu",
        "flow_0003.vtu",
    ]

    op_job = tmp_path / "op_job"
    packing = blender.run(pack_with_operator, blend_path=str(blend), directory=str(op_job))
    assert packing["error"] is None, packing
    assert packing["after"] == packing["before"], "packing leaves the open file's paths and name as they were"
    assert sorted(str(p.relative_to(op_job)) for p in op_job.rglob("*") if p.is_file()) == [
        "flow_0001.vtu",
        "flow_0002.vtu",
        "scene.blend",
        "single.vtu",
    ], "the frame range's files, in place"

    moved = tmp_path / "moved_away"
    project.rename(moved)
    for job, single in (
        (bat_job, bat_job / "_outside_project" / str(project / "single.vtu")[1:]),
        (op_job, op_job / "single.vtu"),
    ):
        done = blender.run(render_job, blend_path=str(job / "scene.blend"))
        assert done["error"] is None and done["holders_loaded"] == [], (job.name, done)
        assert done["files"] == {"flow_0001": str(job / "flow_0002.vtu"), "single": str(single)}, job.name
        _assert_same_images(expected, _images(job / "out"))


@pytest.mark.smoke
def test_bat_and_the_pack_operator_pack_jobs_that_render_the_same(blender, tmp_path):
    _packs_and_renders_the_same(blender, tmp_path)


def test_a_missing_volume_file_at_pack_time_is_an_error(blender, tmp_path):
    project = _project(tmp_path)
    blend = project / "scene.blend"
    blender.run(save_two_volumes, folder=str(project), blend_path=str(blend))
    (project / "flow_0002.vtu").unlink()
    packing, into_itself, unsaved = blender.run(
        pack_errors, blend_path=str(blend), job=str(tmp_path / "job"), project=str(project)
    )
    assert packing["error"] == (
        f"Error: Object 'flow_0001': volume file {project / 'flow_0002.vtu'} (frame 2) not found\n"
    )
    assert not (tmp_path / "job").exists(), "nothing is written"
    assert "another folder than the .blend's own" in into_itself["error"]
    assert unsaved == "Error: Save the .blend first: Pack for Render Farm copies a saved .blend\n"


def pack_errors(blend_path, job, project):
    """(In Blender) The three refusals of Pack for Render Farm in one session (each opens its file
    afresh): the saved .blend into `job`, into its own folder, and a never saved file."""
    return [pack_with_operator(blend_path, job), pack_with_operator(blend_path, project), pack_unsaved(job)]


def pack_unsaved(directory):
    """(In Blender) Pack for Render Farm in a new, never saved file: the error."""
    import bpy

    bpy.ops.wm.read_homefile(use_empty=True)
    try:
        bpy.ops.cellcast.pack_render_farm(directory=directory)
    except RuntimeError as error:
        return str(error)
    return None


def save_legacy_volume(cube_path, blend_path):
    """(In Blender) A .blend whose volume keeps its path only in the object's string
    property, as Cellcast saved it before the file holders; it renders, read as it is."""
    import bpy
    from scene_helpers import add_camera, empty_scene, import_volume, render_error

    scene = empty_scene(16, 16)
    bpy.ops.wm.save_as_mainfile(filepath=blend_path)
    add_camera(scene, location=(0.0, 0.0, 10.0), ortho_scale=4.0)
    obj = import_volume(cube_path)
    holder = obj.cellcast.file_holder
    obj.cellcast.file_holder = None
    bpy.data.volumes.remove(holder)
    obj.cellcast["filepath"] = "//cube.vtu"  # what the old StringProperty stored
    found = {"filepath": obj.cellcast.filepath, "error": render_error(scene)}
    bpy.ops.wm.save_as_mainfile(filepath=blend_path)
    return found


def open_and_save(blend_path):
    """(In Blender) Open the .blend (the add-on moves an old path into a holder) and save it."""
    import bpy

    bpy.ops.wm.open_mainfile(filepath=blend_path)
    obj = next(o for o in bpy.data.objects if o.cellcast.is_volume)
    found = {
        "filepath": obj.cellcast.filepath,
        "holder": obj.cellcast.file_holder.filepath,
        "legacy": "filepath" in obj.cellcast,
    }
    bpy.ops.wm.save_mainfile()
    return found


def test_a_volume_path_of_an_older_blend_still_renders_and_packs(blender, tmp_path):
    _needs_bat(blender)
    project = tmp_path / "project"
    project.mkdir()
    cube = write_cube(project / "cube.vtu")
    blend = project / "old.blend"
    legacy = blender.run(save_legacy_volume, cube_path=cube, blend_path=str(blend))
    assert legacy == {"filepath": "//cube.vtu", "error": None}
    listed = subprocess.run([*BAT, "list", str(blend)], capture_output=True, text=True, check=False)
    assert "cube.vtu" not in listed.stdout, "BAT does not see a path kept in the old property"
    migrated = blender.run(open_and_save, blend_path=str(blend))
    assert migrated == {"filepath": "//cube.vtu", "holder": "//cube.vtu", "legacy": False}
    listed = subprocess.run([*BAT, "list", str(blend)], capture_output=True, text=True, check=False)
    assert str(project / "cube.vtu") in listed.stdout, listed.stdout + listed.stderr


def _write_plot3d_pair(folder):
    """A PLOT3D grid (3^3 points over [-1, 1]^3, big-endian) and its solution beside it."""
    dims = (3, 3, 3)
    axis = np.linspace(-1.0, 1.0, 3)
    z, y, x = np.meshgrid(axis, axis, axis, indexing="ij")  # i fastest, as PLOT3D orders points
    points = np.stack([x.ravel(), y.ravel(), z.ravel()])
    header = np.array(dims, dtype=">i4").tobytes()
    density = 0.5 + 0.25 * points[0]
    q = np.vstack([density, np.zeros((3, 27)), np.full(27, 2.5)])
    folder.mkdir()
    (folder / "wingxyz.bin").write_bytes(header + points.astype(">f4").tobytes())
    (folder / "wingq.bin").write_bytes(
        header + np.array([0.8, 0.0, 1e6, 0.0], dtype=">f4").tobytes() + q.astype(">f4").tobytes()
    )
    return folder / "wingxyz.bin", folder / "wingq.bin"


def save_plot3d_scene(grid_path, blend_path):
    """(In Blender) A .blend rendering frames 1-2 of a PLOT3D grid imported alone (its
    solution file found beside it; both stored relative to the .blend, from another folder)
    to //out/frame_####.exr; the paths and holders stored, and what the import said."""
    import bpy
    from scene_helpers import add_camera, empty_scene, import_volume

    scene = empty_scene(16, 16)
    bpy.ops.wm.save_as_mainfile(filepath=blend_path)
    add_camera(scene, location=(0.0, 0.0, 10.0), ortho_scale=4.0)
    obj = import_volume(grid_path)
    obj.cellcast.field = "density"
    scene.frame_start, scene.frame_end = FRAMES
    save_rendering_exr_frames(scene, blend_path)
    settings = obj.cellcast
    return {
        "filepath": settings.filepath,
        "q_filepath": settings.q_filepath,
        "holders": [settings.file_holder.filepath, settings.q_file_holder.filepath],
        "holder_names": [settings.file_holder.name, settings.q_file_holder.name],
    }


def import_chosen_file(path):
    """(In Blender) Import `path` alone in an empty scene: the object's name and its files."""
    from scene_helpers import empty_scene, import_volume

    empty_scene(16, 16)
    obj = import_volume(path)
    return {"name": obj.name, "filepath": obj.cellcast.filepath, "q_filepath": obj.cellcast.q_filepath}


def test_a_chosen_plot3d_solution_names_the_object_and_finds_its_grid(blender, tmp_path):
    """Choosing the Q file itself: its grid becomes the File, the Q file the Q File, and the
    object keeps the name of the file the user chose."""
    grid, q = _write_plot3d_pair(tmp_path / "data")
    assert blender.run(import_chosen_file, path=str(q)) == {
        "name": "wingq",
        "filepath": str(grid),
        "q_filepath": str(q),
    }


def test_a_found_plot3d_solution_travels_with_its_grid(blender, tmp_path):
    """The import finds the grid's Q file beside it (wingxyz.bin -> wingq.bin) and records it
    as if chosen, in a holder of its own: BAT and Pack for Render Farm pack it, and the job
    renders the density field it holds with the original folder gone."""
    _needs_bat(blender)
    project = tmp_path / "project"
    project.mkdir()
    grid, q = _write_plot3d_pair(tmp_path / "data")
    blend = project / "wing.blend"
    saved = blender.run(save_plot3d_scene, grid_path=str(grid), blend_path=str(blend))
    assert saved == {
        "filepath": "//../data/wingxyz.bin",
        "q_filepath": "//../data/wingq.bin",
        "holders": ["//../data/wingxyz.bin", "//../data/wingq.bin"],
        "holder_names": ["wingxyz.bin (Cellcast)", "wingq.bin (Cellcast)"],
    }
    before = blender.run(render_job, blend_path=str(blend))
    assert before["error"] is None, before
    expected = _images(project / "out")

    bat_job, op_job = tmp_path / "bat_job", tmp_path / "op_job"
    _bat_pack(blend, bat_job)
    packing = blender.run(pack_with_operator, blend_path=str(blend), directory=str(op_job))
    assert packing["error"] is None, packing
    assert sorted(str(p.relative_to(op_job)) for p in op_job.rglob("*") if p.is_file()) == [
        "volumes/data/wingq.bin",
        "volumes/data/wingxyz.bin",
        "wing.blend",
    ], "files outside the .blend's folder"

    (tmp_path / "data").rename(tmp_path / "data_moved_away")
    for job, folder in (
        (bat_job, bat_job / "_outside_project" / str(tmp_path / "data")[1:]),
        (op_job, op_job / "volumes" / "data"),
    ):
        done = blender.run(render_job, blend_path=str(job / "wing.blend"))
        assert done["error"] is None, (job.name, done)
        assert done["files"] == {"wingxyz": str(folder / "wingxyz.bin")}, job.name
        assert done["read"] == {"wingxyz": [str(folder / "wingq.bin"), str(folder / "wingxyz.bin")]}, job.name
        _assert_same_images(expected, _images(job / "out"))
    assert expected[1]["A"].max() > 0.1, "the density field shows"


needs_vtk = pytest.mark.skipif(importlib.util.find_spec("vtkmodules") is None, reason="VTK's writers write the files")


def _piece_holders():
    """(In Blender) Each volume's piece holders: [folder as named, holder's name, path, sequence]."""
    import bpy

    return {
        obj.name: [
            [item.folder, item.holder.name, item.holder.filepath, item.holder.is_sequence]
            for item in obj.cellcast.piece_holders
        ]
        for obj in bpy.data.objects
        if obj.cellcast.is_volume
    }


def save_collections_scene(files, blend_path):
    """(In Blender) A .blend rendering frames 1-2 of the volumes [(file, field)] side by side
    (a .vtm's blocks merged) to //out/frame_####.exr; their piece holders."""
    import bpy
    from scene_helpers import add_camera, empty_scene, import_volume

    scene = empty_scene(48, 16)
    bpy.ops.wm.save_as_mainfile(filepath=blend_path)
    add_camera(scene, location=(0.0, 0.0, 10.0), ortho_scale=10.0)
    for x, (path, field) in zip((-3.2, 0.0, 3.2), files):
        obj = import_volume(path, vtm_blocks="MERGED")
        obj.location.x = x
        obj.cellcast.field = field
    scene.frame_start, scene.frame_end = FRAMES
    save_rendering_exr_frames(scene, blend_path)
    return _piece_holders()


def _packed_files(job, data):
    """The files under `job` below the folder `data` was packed to, relative to that folder."""
    return sorted(str(p.relative_to(job / data)) for p in (job / data).rglob("*") if p.is_file())


@needs_vtk
def test_the_pieces_of_collections_and_parallel_files_travel(blender, tmp_path):
    """A .pvd of two time steps with its pieces in a sub-folder, a .vtm (its pieces in the
    writer's sub-folder) and a .pvtu (its piece beside it), outside the .blend's folder: each
    folder of pieces has a holder BAT follows (a glob of several pieces, or the one piece);
    BAT and Pack for Render Farm pack every piece, and with the original folder gone both
    jobs render the same pixels, reading every file from the pack."""
    _needs_bat(blender)
    data = tmp_path / "data"
    files = [
        [write_time_series(data, times=[0.0, 1.0], parts=2, n=2, name="fire"), "f"],
        [write_multiblock(data / "assembly.vtm", n=2), "f"],
        [write_vtk_cube(data / "cube.pvtu"), "density"],
    ]
    project = tmp_path / "project"
    project.mkdir()
    blend = project / "scene.blend"
    holders = blender.run(save_collections_scene, files=files, blend_path=str(blend))
    assert holders == {
        "fire": [["fire", "fire.pvd: fire/fire_*.vtu (Cellcast)", "//../data/fire/fire_*.vtu", True]],
        "assembly": [
            ["assembly", "assembly.vtm: assembly/assembly_*.vtu (Cellcast)", "//../data/assembly/assembly_*.vtu", True]
        ],
        "cube": [[".", "cube.pvtu: cube_0.vtu (Cellcast)", "//../data/cube_0.vtu", False]],
    }, holders
    before = blender.run(render_job, blend_path=str(blend))
    assert before["error"] is None and before["holders_loaded"] == [], before
    expected = _images(project / "out")
    assert not np.array_equal(expected[1]["R"], expected[2]["R"]), "the .pvd's two time steps differ"
    for third in np.array_split(expected[1]["A"], 3, axis=1):
        assert third.max() > 0.1, "each volume shows"

    bat_job, op_job = tmp_path / "bat_job", tmp_path / "op_job"
    _bat_pack(blend, bat_job)
    pieces = sorted(
        [
            "assembly.vtm",
            *(f"assembly/assembly_{i}.vtu" for i in (0, 1, 4, 5)),
            "cube.pvtu",
            "cube_0.vtu",
            "fire.pvd",
            *(f"fire/fire_{t}_{p}.vtu" for t in (0, 1) for p in (0, 1)),
        ]
    )
    bat_data = Path("_outside_project", *data.parts[1:])
    assert _packed_files(bat_job, bat_data) == pieces
    packing = blender.run(pack_with_operator, blend_path=str(blend), directory=str(op_job))
    assert packing["error"] is None, packing
    assert _packed_files(op_job, "volumes/data") == pieces

    data.rename(tmp_path / "data_moved_away")
    for job, folder in ((bat_job, bat_job / bat_data), (op_job, op_job / "volumes" / "data")):
        done = blender.run(render_job, blend_path=str(job / "scene.blend"))
        assert done["error"] is None and done["holders_loaded"] == [], (job.name, done)
        assert sorted(f for read in done["read"].values() for f in read) == sorted(
            str(folder / file) for file in pieces if not file.startswith("fire/fire_0")
        ), job.name
        _assert_same_images(expected, _images(job / "out"))


def resave_listing_pieces(blend_path):
    """(In Blender) Open the .blend and save it again: the piece holders after the save."""
    import bpy

    bpy.ops.wm.open_mainfile(filepath=blend_path)
    bpy.ops.wm.save_mainfile()
    return _piece_holders()


@needs_vtk
def test_pieces_bat_moves_away_from_their_collection_render_where_it_put_them(blender, tmp_path):
    """A .pvd in the project naming pieces outside it (../sim/fire/...): BAT keeps the .pvd in
    place and puts the pieces under _outside_project/, where the .pvd does not name them; the
    job reads them where their holder points. The holder follows the .pvd when it changes
    (a time step added, seen by the next save), so BAT packs the new pieces too."""
    _needs_bat(blender)
    sim = tmp_path / "sim"
    write_time_series(sim, times=[0.0, 1.0], parts=2, n=2, name="fire")
    project = tmp_path / "project"
    project.mkdir()
    pvd = project / "fire.pvd"

    def entries(times):
        return [(t, part, f"../sim/fire/fire_{t:g}_{part}.vtu") for t in times for part in (0, 1)]

    write_pvd(pvd, entries([0.0]))
    blend = project / "scene.blend"
    first = blender.run(save_collections_scene, files=[[str(pvd), "f"]], blend_path=str(blend))
    assert first == {
        "fire": [["../sim/fire", "fire.pvd: ../sim/fire/fire_0_*.vtu (Cellcast)", "//../sim/fire/fire_0_*.vtu", True]]
    }
    write_pvd(pvd, entries([0.0, 1.0]))
    resaved = blender.run(resave_listing_pieces, blend_path=str(blend))
    assert resaved == {
        "fire": [["../sim/fire", "fire.pvd: ../sim/fire/fire_*.vtu (Cellcast)", "//../sim/fire/fire_*.vtu", True]]
    }, "the holder follows the pieces"
    before = blender.run(render_job, blend_path=str(blend))
    assert before["error"] is None, before
    expected = _images(project / "out")
    assert not np.array_equal(expected[1]["R"], expected[2]["R"]), "the two time steps differ"

    job = tmp_path / "job"
    _bat_pack(blend, job)
    moved = Path("_outside_project", *sim.parts[1:], "fire")
    assert _packed_files(job, ".") == sorted(
        [
            "fire.pvd",
            *(str(moved / f"fire_{t}_{p}.vtu") for t in (0, 1) for p in (0, 1)),
            "pack-info.txt",
            "scene.blend",
        ]
    )
    sim.rename(tmp_path / "sim_moved_away")
    done = blender.run(render_job, blend_path=str(job / "scene.blend"))
    assert done["error"] is None, done
    assert done["read"] == {
        "fire": sorted([str(job / "fire.pvd"), str(job / moved / "fire_1_0.vtu"), str(job / moved / "fire_1_1.vtu")])
    }
    _assert_same_images(expected, _images(job / "out"))


def paths_typed_duplicated_and_saved_elsewhere(folder, blend_path, copy_path):
    """(In Blender) A pattern typed into the File field whose number is not last (run_####_a.vtu),
    a duplicate given another file, and Save As into a subfolder: what each path reads."""
    import bpy
    from scene_helpers import add_camera, empty_scene, import_volume

    scene = empty_scene(16, 16)
    bpy.ops.wm.save_as_mainfile(filepath=blend_path)
    add_camera(scene, location=(0.0, 0.0, 10.0), ortho_scale=4.0)
    obj = import_volume(os.path.join(folder, "flow_0001.vtu"))
    obj.cellcast.filepath = "//run_####_a.vtu"
    obj.cellcast.frame_offset = 0
    twin = obj.copy()
    scene.collection.objects.link(twin)
    shared = twin.cellcast.file_holder == obj.cellcast.file_holder
    twin.cellcast.filepath = "//single.vtu"
    scene.frame_start, scene.frame_end = FRAMES
    bpy.ops.wm.save_as_mainfile(filepath=blend_path)
    found = {
        "shared_before": shared,
        "pattern": obj.cellcast.filepath,
        "holder": obj.cellcast.file_holder.filepath,
        "twin": twin.cellcast.filepath,
    }
    bpy.ops.wm.save_as_mainfile(filepath=copy_path)
    found["after_save_as"] = [obj.cellcast.filepath, twin.cellcast.filepath]
    return found


def test_paths_follow_save_as_and_a_glob_sequence_packs(blender, tmp_path):
    _needs_bat(blender)
    project = _project(tmp_path)
    for number in (1, 2):
        write_cube(project / f"run_{number:04d}_a.vtu", value=0.25 * number)
    blend = project / "scene.blend"
    (project / "sub").mkdir()
    found = blender.run(
        paths_typed_duplicated_and_saved_elsewhere,
        folder=str(project),
        blend_path=str(blend),
        copy_path=str(project / "sub" / "copy.blend"),
    )
    assert found == {
        "shared_before": True,
        "pattern": "//run_####_a.vtu",
        "holder": "//run_*_a.vtu",
        "twin": "//single.vtu",
        "after_save_as": ["//../run_####_a.vtu", "//../single.vtu"],
    }, found
    job = tmp_path / "job"
    _bat_pack(blend, job)
    assert sorted(p.name for p in job.glob("*.vtu")) == ["run_0001_a.vtu", "run_0002_a.vtu", "single.vtu"]
    project.rename(tmp_path / "moved_away")
    done = blender.run(render_job, blend_path=str(job / "scene.blend"))
    assert done["error"] is None, done
    assert sorted(done["files"].values()) == [str(job / "run_0002_a.vtu"), str(job / "single.vtu")]


def resave(blend_path):
    """(In Blender) Open the .blend and save it again: what each volume's holder names."""
    import bpy

    bpy.ops.wm.open_mainfile(filepath=blend_path)
    bpy.ops.wm.save_mainfile()
    return {obj.name: obj.cellcast.file_holder.filepath for obj in bpy.data.objects if obj.cellcast.is_volume}


def test_a_sequence_trimmed_at_its_start_still_packs_once_saved(blender, tmp_path):
    _needs_bat(blender)
    project = _project(tmp_path)
    blend = project / "scene.blend"
    blender.run(save_two_volumes, folder=str(project), blend_path=str(blend))
    (project / "flow_0001.vtu").unlink()
    assert blender.run(resave, blend_path=str(blend))["flow_0001"] == "//flow_0002.vtu"
    job = tmp_path / "job"
    _bat_pack(blend, job)
    assert sorted(p.name for p in job.glob("*.vtu")) == ["flow_0002.vtu", "flow_0003.vtu"]
