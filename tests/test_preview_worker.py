"""The viewport preview's worker (engine/preview_worker.py) without Blender: what it renders,
at which resolutions, and when it stops, with the real core.

The worker is handed plain data (a scene snapshot and a View); the tests wrap the core's
render function (PreviewWorker(render_scene=...)) to hold a render in flight while the main
thread does something. What needs Blender (depsgraph updates, the view of a region_3d, the
status text, the redraw timer, the engine being freed) is in tests/blender/test_preview.py.
"""

import dataclasses
import threading

import cellcast_core
import numpy as np
import pytest

from engine.pipeline import render_snapshot
from engine.preview_worker import PreviewWorker, preview_threads, resolution_steps
from export.surfaces import NO_SURFACES
from export.views import View
from fixtures.cameras import look_at
from fixtures.constant_medium import constant_mesh, constant_tf

WAIT_S = 60
OPTIONS = {"threads": 1}
# A view whose full-resolution render (about a second on one thread) the core is still
# busy with at its first progress call: answering False there cancels it. (A small render
# is done before the core first asks.)
LARGE = (640, 480)


@dataclasses.dataclass(frozen=True, eq=False)
class Volume:
    """What the worker reads of export.snapshot.VolumeSnapshot (that module reads bpy)."""

    mesh: object
    object_to_world: np.ndarray
    transfer_function: object
    holdout_mask: object = None  # no holdout volume
    clip_planes: object = None  # no clip Empty
    shade_cut_face: bool = False


@dataclasses.dataclass(frozen=True, eq=False)
class Snapshot:
    """What the worker reads of export.snapshot.SceneSnapshot: equal keys show the same."""

    volumes: tuple
    options: dict
    background: tuple = None
    surfaces: object = NO_SURFACES
    colour_inverse: object = None  # Exact Colour Maps off

    @property
    def key(self):
        volumes = tuple((v.mesh, tuple(v.object_to_world.ravel()), v.transfer_function) for v in self.volumes)
        return volumes, self.surfaces.key, tuple(sorted(self.options.items())), self.background


@pytest.fixture(scope="module")
def volume():
    # 4^3 unit cubes over [0, 4]^3; one transfer function, so its table is built once.
    mesh, _ = constant_mesh("hexahedra", n=4)
    return Volume(mesh, np.eye(4), constant_tf())


def snapshot(volume, shift=0.0):
    """A scene of `volume` moved `shift` along x (a new object each call, of an equal key)."""
    object_to_world = np.eye(4)
    object_to_world[0, 3] = shift
    return Snapshot((dataclasses.replace(volume, object_to_world=object_to_world),), dict(OPTIONS))


def view(width=96, height=72, eye_x=2.0):
    """A perspective view of the cube from -y (a new object each call, of an equal key)."""
    return View(look_at((eye_x, -6.0, 3.0), (2.0, 2.0, 2.0)), "perspective", width, height, (-0.5, 0.5, -0.375, 0.375))


class HeldRender:
    """The core's render for PreviewWorker(render_scene=...): once `armed`, the first render of
    `size` (w, h) sets `in_flight` at its first progress call and waits there for `release`;
    what the worker's own progress callback then answers decides whether the core goes on."""

    def __init__(self, size, armed=True):
        self.size = size
        self.armed = armed
        self.in_flight = threading.Event()
        self.release = threading.Event()

    def __call__(self, volumes, camera, progress=None, **options):
        if not self.armed or camera.size != self.size or self.in_flight.is_set():
            return cellcast_core.render_scene(volumes, camera, progress=progress, **options)

        def held(fraction):
            if not self.in_flight.is_set():
                self.in_flight.set()
                assert self.release.wait(WAIT_S), "never released"
            return progress(fraction)

        return cellcast_core.render_scene(volumes, camera, progress=held, **options)


def finished(worker, request=None):
    return [(e.width, e.height) for e in worker.events() if e.kind == "finished" and request in (None, e.request)]


@pytest.fixture
def workers():
    """Make workers; each is closed (and its thread joined) after the test."""
    made = []

    def make(**kwargs):
        made.append(PreviewWorker(**kwargs))
        return made[-1]

    yield make
    for worker in made:
        worker.close()
    assert not preview_threads()


def test_steps_run_coarse_to_fine_and_the_last_is_the_pipelines_image(volume, workers):
    shown_at_full_step = []

    def render_scene(volumes, camera, **kwargs):
        if camera.size == (96, 72):
            image = worker.image()
            shown_at_full_step.append(image and (image.width, image.height, image.step))
        return cellcast_core.render_scene(volumes, camera, **kwargs)

    worker = workers(render_scene=render_scene)
    assert worker.set_snapshot(snapshot(volume)) is False, "no view yet: nothing to render"
    assert worker.image() is None and not worker.busy
    assert worker.set_view(view()) is True
    assert worker.wait_idle(WAIT_S)
    assert finished(worker) == [(12, 9), (24, 18), (48, 36), (96, 72)]
    assert all(e.kind == "finished" and e.request == 1 for e in worker.events())
    # While the full step renders, the viewport already has the 1/2 step to draw.
    assert shown_at_full_step == [(48, 36, 2)]
    image = worker.image()
    assert (image.width, image.height, image.step, image.steps, image.request) == (96, 72, 3, 4, 1)
    assert image.final and worker.error is None
    expected = render_snapshot(snapshot(volume), view()).passes["Combined"]
    assert expected[..., 3].max() > 0.5
    assert np.allclose(image.rgba, expected, atol=1e-6), "the full step is the pipeline's image"
    assert worker.seconds_per_pixel is not None and worker.renders == 4


def test_a_measured_speed_picks_the_first_step(volume, workers):
    worker = workers()
    worker.seconds_per_pixel = 1.0  # so slow that the first step would be 1/32 ...
    worker.first_step_budget_s = 1e9  # ... but with this budget full resolution fits at once
    worker.set_snapshot(snapshot(volume))
    worker.set_view(view())
    assert worker.wait_idle(WAIT_S)
    assert finished(worker) == [(96, 72)]


def test_nothing_to_render_is_one_empty_image(workers):
    worker = workers()
    worker.set_snapshot(Snapshot((), dict(OPTIONS)))
    worker.set_view(view())
    assert worker.wait_idle(WAIT_S)
    image = worker.image()
    assert finished(worker) == [(96, 72)] and image.final and worker.renders == 0
    assert not image.rgba.any()


def test_nothing_changed_starts_nothing_and_redraws_once(volume, workers):
    worker = workers()
    worker.set_snapshot(snapshot(volume))
    worker.set_view(view())
    assert worker.wait_idle(WAIT_S)
    assert [worker.poll_redraw(), worker.poll_redraw()] == [True, False], "one redraw per new image"
    counts, shown = (worker.requests, worker.renders), worker.image()
    # Equal data in new objects: what Blender's next view_update / view_draw hand over.
    assert [worker.set_snapshot(snapshot(volume)), worker.set_view(view())] == [False, False]
    assert (worker.requests, worker.renders) == counts == (1, 4), "no request and no core render"
    assert worker.poll_redraw() is False and worker.image() is shown and not worker.busy
    # A moved volume and a moved view: a request each, the second superseding the first.
    assert [worker.set_snapshot(snapshot(volume, shift=0.3)), worker.set_view(view(eye_x=2.3))] == [True, True]
    assert worker.wait_idle(WAIT_S)
    assert worker.requests == 3 and worker.image().request == 3 and worker.image().final


def test_a_newer_request_cancels_the_render_in_flight_and_restarts(volume, workers):
    held = HeldRender(LARGE)
    worker = workers(render_scene=held)
    worker.set_snapshot(snapshot(volume))
    worker.set_view(view(*LARGE))
    assert held.in_flight.wait(WAIT_S), "the full step's render started"
    assert worker.busy and worker.image().step == 2
    assert worker.set_view(view(*LARGE, eye_x=2.2)) is True
    held.release.set()
    assert worker.wait_idle(WAIT_S) and worker.error is None
    first = [e for e in worker.events() if e.request == 1]
    assert finished(worker, 1) == [(80, 60), (160, 120), (320, 240)]
    cancelled = [e for e in first if e.kind == "cancelled"]
    assert len(cancelled) == 1 and (cancelled[0].step, cancelled[0].width, cancelled[0].height) == (3, *LARGE)
    assert cancelled[0].stats["cancelled"] is True, "the core itself stopped (stats['cancelled'])"
    assert finished(worker, 2)[-1] == LARGE
    assert all(e.kind == "finished" for e in worker.events() if e.request == 2)
    assert worker.requests == 2 and (worker.image().request, worker.image().final) == (2, True)


def finished_then_held(volume, workers):
    """(worker, held): the worker has finished the LARGE view; its next request is one step
    at full resolution, which `held` holds in flight."""
    held = HeldRender(LARGE, armed=False)
    worker = workers(render_scene=held)
    worker.set_snapshot(snapshot(volume))
    worker.set_view(view(*LARGE))
    assert worker.wait_idle(WAIT_S) and worker.image().final
    held.armed = True
    worker.seconds_per_pixel, worker.first_step_budget_s = 1.0, 1e9  # one step, at full resolution
    return worker, held


def test_back_to_the_finished_image_keeps_it(volume, workers):
    worker, held = finished_then_held(volume, workers)
    shown = worker.image()
    assert worker.set_view(view(*LARGE, eye_x=2.5)) is True  # an orbit ...
    assert held.in_flight.wait(WAIT_S)
    assert worker.set_view(view(*LARGE)) is False  # ... and back (an undo) before its step finished
    held.release.set()
    assert worker.wait_idle(WAIT_S)
    assert worker.image() is shown and worker.requests == 2
    assert [e.kind for e in worker.events() if e.request == 2] == ["cancelled"], "stopped, nothing shown"
    assert worker.set_view(view(*LARGE)) is False, "still nothing new to render"


def test_fail_takes_the_image_down_until_the_scene_renders_again(volume, workers):
    worker, held = finished_then_held(volume, workers)
    worker.poll_redraw()
    worker.set_view(view(*LARGE, eye_x=2.2))
    assert held.in_flight.wait(WAIT_S)
    worker.fail("Object 'volume': volume file volume.vtu not found")  # while a render runs
    held.release.set()
    assert worker.wait_idle(WAIT_S)
    assert worker.image() is None and worker.error == "Object 'volume': volume file volume.vtu not found"
    assert worker.poll_redraw() is True, "a redraw takes the image down"
    kinds = [e.kind for e in worker.events()]
    assert "error" in kinds and kinds[-1] == "cancelled", "the render in flight stopped, published nothing"
    assert worker.image() is None, "a render stopped by the error never brings its image back"
    # The scene renders again (the file is back): the same scene and view start a request.
    assert worker.set_snapshot(snapshot(volume)) is True
    assert worker.wait_idle(WAIT_S)
    assert worker.error is None and worker.image().final and worker.image().request == 3


def test_close_cancels_and_joins_the_thread(volume, workers):
    held = HeldRender(LARGE)
    worker = workers(render_scene=held)
    worker.set_snapshot(snapshot(volume))
    worker.set_view(view(*LARGE))
    assert held.in_flight.wait(WAIT_S)
    thread = worker.thread
    assert thread in preview_threads()
    releaser = threading.Timer(0.2, held.release.set)  # the core goes on until its next progress call
    releaser.start()
    assert worker.close() is True
    releaser.join()
    assert worker.closed and not thread.is_alive() and thread not in preview_threads()
    assert worker.image() is None
    assert worker.set_view(view(*LARGE, eye_x=2.2)) is False, "a closed worker starts nothing"
    assert worker.close() is True, "closing twice is harmless"


def test_resolution_steps():
    # 1e-7 s per pixel and a 0.1 s budget: 1920 x 1080 fits at 1/2 (518400 px), not in full.
    assert resolution_steps(1920, 1080) == [(240, 135), (480, 270), (960, 540), (1920, 1080)]
    assert resolution_steps(1920, 1080, 1e-7, 0.1) == [(960, 540), (1920, 1080)]
    assert resolution_steps(100, 60) == [(13, 8), (25, 15), (50, 30), (100, 60)]
    assert resolution_steps(100, 60, 1e-7, 0.1) == [(100, 60)]
    assert resolution_steps(5, 3) == [(1, 1), (2, 1), (3, 2), (5, 3)]
    assert resolution_steps(1, 1) == [(1, 1)]
    assert resolution_steps(1, 1, 1e-7, 0.1) == [(1, 1)]
