"""The viewport preview (engine/preview.py), headless with real bpy objects and the real core.

Drawing needs a GPU, which background mode lacks: these tests stop at the images the
viewport would draw and at the engine's decisions (what to render, when to ask for a
redraw, when to stop). README's "Viewport preview" check list covers the rest.
"""

import numpy as np
import pytest

from exr_files import read_channels
from fixtures.volume_files import write_cube

CAMERAS = {
    "perspective": dict(location=[0.5, -5.0, 1.0], rotation=[1.4, 0.0, 0.1], lens=30.0, shift=[0.1, 0.0]),
    "orthographic": dict(location=[0.5, -5.0, 1.0], rotation=[1.4, 0.0, 0.1], ortho_scale=4.0),
}


@pytest.fixture
def cube(tmp_path):
    return write_cube(tmp_path / "cube.vtu")


@pytest.fixture
def fine_cube(tmp_path):
    # 16^3 hexahedra: its full-resolution 640 x 480 render on one thread lasts long enough
    # (most of a second) to be caught in flight.
    return write_cube(tmp_path / "fine_cube.vtu", n=16)


def finished(events):
    return [(e[3], e[4]) for e in events if e[0] == "finished"]


@pytest.mark.parametrize("camera", sorted(CAMERAS))
def test_coarse_image_first_then_full_resolution(blender, cube, tmp_path, camera):
    found = blender.run("preview_progressive", cube_path=cube, out_path=str(tmp_path / "f12"), camera=CAMERAS[camera])
    assert found["scene_alone_submits"] is False, "no view yet: nothing to render"
    assert found["view_submits"] is True and found["idle"]
    assert finished(found["events"]) == [(12, 9), (24, 18), (48, 36), (96, 72)]
    assert all(e[0] == "finished" for e in found["events"])
    # While the full step renders, the viewport already has the 1/2 step to draw.
    assert found["shown_at_final_step"] == [[48, 36, 2]]
    final = found["final"]
    assert final["size"] == [96, 72] and final["step"] == 3 and final["steps"] == 4
    rendered = read_channels(found["exr"])["ViewLayer.Combined.A"]
    assert rendered.max() > 0.3
    assert np.allclose(np.array(final["alpha"]), rendered, atol=1e-4), "the full step is F12's image"


def test_nothing_changed_renders_and_redraws_nothing(blender, cube, tmp_path):
    found = blender.run("preview_progressive", cube_path=cube, out_path=str(tmp_path / "f12"),
                        camera=CAMERAS["perspective"])
    assert found["redraw_polls"] == [True, False], "one redraw per new image"
    assert found["unchanged_submits"] == [False, False, False]
    now, before = found["unchanged_counts"]
    assert now == before, "no request and no core render"
    assert found["unchanged_redraw"] is False and found["unchanged_image"] is True
    # view_update sees the ramp edit, view_draw the camera move: a request each, the second
    # superseding the first.
    assert found["moved_submits"] == [True, True]
    assert found["builds_after_view_and_ramp"] == found["builds_first"] == 1
    assert found["after_move_image"] == [3, True]
    assert found["closed"] is True and found["threads_left"] == 0


CHANGES = ["camera", "ramp", "density", "field"]


def test_a_change_cancels_the_render_in_flight_and_restarts(blender, fine_cube):
    found = blender.run("preview_cancel", cube_path=fine_cube, changes=CHANGES)
    for change in CHANGES:
        done = found[change]
        assert done["held"] and done["idle"], change
        assert done["error"] is None, (change, done["error"])
        # view_update sees the scene changes, view_draw the camera move.
        assert done["submitted"] == ([False, True] if change == "camera" else [True, False]), change
        assert done["requests"] == 2, change
        first, second = done["first"], done["second"]
        assert finished(first) == [(80, 60), (160, 120), (320, 240)], (change, first)
        cancelled = [e for e in first if e[0] == "cancelled"]
        assert len(cancelled) == 1 and cancelled[0][2:5] == [3, 640, 480], (change, first)
        assert cancelled[0][5] == {"cancelled": True}, "the core itself stopped (stats['cancelled'])"
        assert finished(second)[-1] == (640, 480) and all(e[0] == "finished" for e in second), (change, second)
        assert done["image"] == [2, True], change
        assert done["closed"], change
        before, after = done["builds"]
        assert after == before + (1 if change == "field" else 0), (change, done["builds"])
    assert found["threads_left"] == 0


def test_freeing_the_engine_stops_the_worker(blender, fine_cube):
    found = blender.run("preview_engine_lifecycle", cube_path=fine_cube)
    assert found["timer_registered"] and found["idle"]
    # The timer asks for one redraw for the finished image, then unregisters (returns None).
    assert found["ticks"] == [None, 1, None, 1]
    drawn = found["drawn"]
    # The first view_draw had nothing finished to draw; the next two draw the same image.
    assert len(drawn) == 2 and drawn[0] == drawn[1] and drawn[0][1:] == [640, 480]
    assert found["requests"] == 1, "redrawing and an unchanged scene start nothing"
    assert found["stats"][-1] == "Cellcast | 640 x 480"
    assert found["texture_reused"] == [True, 0]
    error, image_gone, status = found["error"]
    assert "no_such_field" in error and image_gone and status.startswith("Cellcast: ") and "no_such_field" in status
    assert found["recovered"] == [None, True]
    assert found["in_flight"] and found["engine_gone"]
    assert found["worker_alive"] is False, "freeing the engine joined its worker"
    assert found["timer_after_free"] is False and found["tick_after_free"] is None
    assert found["threads_left"] == 0
    assert found["orphan_in_flight"] and found["orphan_closed"] == [True, False]
    assert found["threads_after_disable"] == 0


def test_resolution_steps(blender):
    sizes = [[1920, 1080], [100, 60], [5, 3], [1, 1]]
    # 1e-7 s per pixel and a 0.1 s budget: 1920 x 1080 fits at 1/2 (518400 px), not in full.
    found = blender.run("preview_steps", sizes=sizes, seconds_per_pixel=1e-7, budget_s=0.1)
    default, measured = found[0]
    assert default == [[240, 135], [480, 270], [960, 540], [1920, 1080]]
    assert measured == [[960, 540], [1920, 1080]]
    assert found[1][0] == [[13, 8], [25, 15], [50, 30], [100, 60]]
    assert found[1][1] == [[100, 60]]
    assert found[2][0] == [[1, 1], [2, 1], [3, 2], [5, 3]]
    assert found[3] == [[[1, 1]], [[1, 1]]]


def test_orthographic_viewport_sees_behind_its_view_point(blender, cube):
    found = blender.run("preview_orthographic_viewport", cube_path=cube)
    # The 2-unit chord of the cube at density 0.6.
    assert found["behind"]["error"] is None
    assert found["behind"]["centre"] == pytest.approx(1 - np.exp(-0.6 * 2.0), abs=2e-3)
    assert found["beyond_near"]["max_alpha"] == 0.0
