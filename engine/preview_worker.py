"""The viewport preview's logic: what to render, at which resolutions, and when to stop.

Blender's Python API is not thread-safe, so the work is split:

* on the main thread (view_update, view_draw, a timer), `gather_scene` and `viewport_view`
  read everything from bpy into plain data: the core meshes from the mesh cache, the core
  transfer functions, numpy matrices, the view's frame and clip range, and a key of each
  that says whether anything that shows changed;
* a worker thread (`ViewportPreview`) renders the newest request with `cellcast_core.render`,
  coarse first (1/8 of the region's resolution, then 1/4, 1/2 and full), and publishes each
  finished step as a `PreviewImage`. Its progress callback returns False as soon as a newer
  request exists, which makes the core stop (stats["cancelled"]) and the worker start over;
* the main thread only reads the newest finished image (`ViewportPreview.image`); a timer
  (`RedrawTimer`) asks the viewport for a redraw when a new one is ready, and never otherwise.

Nothing here draws: `gpu` is only imported by viewport_draw.py.
"""

import collections
import dataclasses
import threading
import time
import traceback
import weakref

import bpy
import cellcast_core
import numpy as np
from mathutils import Matrix

from . import camera, compositing
from .errors import SceneError
from .mesh_cache import mesh_cache
from .render_options import render_options
from .volumes import cached_mesh, transfer_function, visible_volume_objects

# Resolution steps: the region's resolution divided by each, coarse first. Without a
# measured speed the first step is 1/8; once one is known, the first step is the finest
# whose estimated time fits FIRST_STEP_BUDGET_S (down to 1/MAX_DIVISOR).
DEFAULT_DIVISORS = (8, 4, 2, 1)
MAX_DIVISOR = 32
FIRST_STEP_BUDGET_S = 0.1
# How often the redraw timer looks for a finished step while the worker runs.
REDRAW_POLL_S = 0.03
# How long closing waits for the worker (a cancelled core render stops within ~50 ms).
CLOSE_TIMEOUT_S = 5.0
WORKER_NAME = "cellcast-preview"


# --- what the main thread hands over ----------------------------------------------------------

@dataclasses.dataclass(frozen=True, eq=False)
class VolumeInput:
    """One visible volume object, as plain data."""

    name: str
    world_to_object: np.ndarray  # (4, 4)
    mesh: object  # cellcast_core.Mesh (from the mesh cache)
    transfer_function: object  # cellcast_core.TransferFunction


@dataclasses.dataclass(frozen=True, eq=False)
class SceneInput:
    """What the preview renders, apart from the view. `key` compares equal exactly when
    nothing that shows changed (meshes are compared by identity: a rebuilt mesh is new)."""

    volumes: tuple  # (VolumeInput, ...)
    options: dict  # keyword arguments of cellcast_core.render besides mesh, camera, tf, progress
    key: tuple


@dataclasses.dataclass(frozen=True, eq=False)
class ViewInput:
    """The viewport's view: the region's size in pixels and the camera (camera to world)."""

    pose: np.ndarray  # (4, 4) camera to world, no scale
    projection: str
    frame: tuple  # (left, right, bottom, top), as camera.View.frame
    clip: tuple  # (start, end) camera-space depths seen
    width: int
    height: int
    key: tuple


def _matrix_key(matrix):
    return tuple(float(x) for row in matrix for x in row)


def gather_scene(depsgraph):
    """SceneInput of every visible volume of `depsgraph` (main thread: reads bpy).

    Meshes come from the mesh cache: only a changed file, field or frame builds one. Raises
    SceneError for what the user must fix (a missing file, an unknown field...).
    """
    scene = depsgraph.scene
    frame = scene.frame_current
    volumes, key = [], []
    mesh_cache.begin_render()
    try:
        for obj, matrix_world in visible_volume_objects(depsgraph):
            entry = cached_mesh(obj, frame)
            try:
                world_to_object = matrix_world.inverted()
            except ValueError:
                raise SceneError(f"Object {obj.name!r} has a zero scale; its volume cannot be rendered") from None
            # Equal ramps, ranges and densities give the same (cached) transfer function
            # object, so the object itself tells whether the colour map changed.
            tf = transfer_function(obj, entry.scalar_range)
            volumes.append(VolumeInput(obj.name, np.array(world_to_object, dtype=np.float64), entry.mesh, tf))
            key.append((obj.name, entry.mesh, _matrix_key(world_to_object), tf))
    finally:
        mesh_cache.end_render()
    options = render_options(scene.cellcast)
    return SceneInput(tuple(volumes), options, (tuple(key), tuple(sorted(options.items()))))


def clip_from_projection(matrix, perspective):
    """(near, far) camera-space depths of an OpenGL-style projection matrix (the viewport's
    window matrix): where clip-space z = -1 and +1 land. An orthographic viewport's near
    depth is negative (it sees behind its view point)."""
    m22, m23 = matrix[2][2], matrix[2][3]
    if perspective:
        return m23 / (m22 - 1.0), m23 / (m22 + 1.0)
    return (m23 + 1.0) / m22, (m23 - 1.0) / m22


def viewport_view(region_3d, width, height):
    """ViewInput of a 3D viewport (its own view, or the camera's in camera view) at
    width x height pixels (main thread: reads bpy)."""
    view = camera.viewport_view(region_3d, width, height)
    near, far = clip_from_projection(region_3d.window_matrix, region_3d.is_perspective)
    pose = view.pose
    if view.projection == "orthographic":
        # The core sees depths >= 0 only: move the view point back to the near plane.
        pose = pose @ Matrix.Translation((0.0, 0.0, -near))
        near, far = 0.0, far - near
    near = max(near, 0.0)
    if not far > near:
        far = float("inf")
    key = (_matrix_key(region_3d.view_matrix), _matrix_key(region_3d.window_matrix),
           bool(region_3d.is_perspective), int(width), int(height))
    return ViewInput(np.array(pose, dtype=np.float64), view.projection, tuple(view.frame), (near, far),
                     int(width), int(height), key)


# --- what the worker renders ------------------------------------------------------------------

def resolution_steps(width, height, seconds_per_pixel=None, budget_s=FIRST_STEP_BUDGET_S):
    """[(w, h)] of the steps of a request for a width x height region, coarse first, the last
    at full resolution; sizes that repeat (small regions) appear once."""
    if seconds_per_pixel is None:
        divisors = DEFAULT_DIVISORS
    else:
        first = 1
        while first < MAX_DIVISOR and seconds_per_pixel * _size(width, first) * _size(height, first) > budget_s:
            first *= 2
        divisors = []
        while first >= 1:
            divisors.append(first)
            first //= 2
    steps = []
    for divisor in divisors:
        size = (_size(width, divisor), _size(height, divisor))
        if size not in steps:
            steps.append(size)
    return steps


def _size(pixels, divisor):
    return max(1, -(-int(pixels) // divisor))


@dataclasses.dataclass(frozen=True, eq=False)
class Request:
    serial: int
    scene: SceneInput
    view: ViewInput
    steps: tuple  # ((w, h), ...)
    cam_to_object: tuple  # (4, 4) per volume: the view in each object's local space


@dataclasses.dataclass(frozen=True, eq=False)
class PreviewImage:
    """A finished step of a request. `serial` grows with every image published."""

    serial: int
    request: int
    key: tuple  # the request's (scene key, view key)
    step: int
    steps: int
    width: int
    height: int
    pixels: np.ndarray  # (height * width * 4,) float32, rows bottom to top (a texture's order)
    render_s: float

    @property
    def rgba(self):
        """(height, width, 4) premultiplied RGBA, rows top to bottom (a view of `pixels`)."""
        return self.pixels.reshape(self.height, self.width, 4)[::-1]

    @property
    def final(self):
        return self.step == self.steps - 1


class ViewportPreview:
    """The preview of one viewport: the newest scene and view, the worker that renders them,
    and the newest finished image.

    update_scene / update_view (main thread) gather from bpy and start a new request when
    what shows changed; image() is what to draw; poll_redraw() says once per new image that
    a redraw is due; close() cancels and joins the worker.
    """

    def __init__(self, render=cellcast_core.render):
        self._render = render
        self._condition = threading.Condition()
        self._lock = threading.Lock()  # the published image, error and counters
        self._thread = None
        self._closing = False
        self._pending = None  # the Request the worker has not picked up yet
        self._busy = False  # the worker is rendering a request
        self._latest = 0  # serial of the newest request; older ones stop at their next progress call
        self._serials = 0
        self._image_serials = 0
        self._scene = None
        self._view = None
        self._requested_key = None
        self._image = None
        self._redraw_shown = (None, None)  # (image serial, error) a redraw was last asked for
        self.error = None
        self.seconds_per_pixel = None
        self.first_step_budget_s = FIRST_STEP_BUDGET_S
        # Tests: hook(request, step, fraction) in the worker, fraction None as a step starts.
        self.progress_hook = None
        self.requests = 0  # requests started
        self.renders = 0  # core renders called
        self._events = collections.deque(maxlen=256)  # see event_log
        _live.add(self)

    # main thread -------------------------------------------------------------------------

    def update_scene(self, depsgraph):
        """Gather the scene; start a new request if it changed. True when one started."""
        try:
            scene = gather_scene(depsgraph)
        except SceneError as error:
            self._fail(str(error))
            return False
        except Exception as error:  # the core's errors and anything unforeseen
            traceback.print_exc()
            self._fail(str(error))
            return False
        self._scene = scene
        return self._maybe_submit()

    def update_view(self, region_3d, width, height):
        """Gather the viewport's view; start a new request if it changed. True when one started."""
        self._view = viewport_view(region_3d, width, height)
        return self._maybe_submit()

    def event_log(self):
        """[(what, request, step, width, height, detail)] of the latest requests' steps:
        what is "finished" (detail: seconds), "cancelled" (the core's stats), "superseded"
        (a newer request came between two renders) or "error" (the message)."""
        with self._lock:
            return list(self._events)

    def _log(self, *event):
        with self._lock:
            self._events.append(event)

    @property
    def has_scene(self):
        return self._scene is not None or self.error is not None

    def image(self):
        """The newest finished image (possibly of an earlier request), or None."""
        with self._lock:
            return self._image

    @property
    def busy(self):
        """Whether a request is waiting or rendering."""
        with self._condition:
            return self._pending is not None or self._busy

    def poll_redraw(self):
        """True once for each image (or error) published since the last call: a redraw is due."""
        with self._lock:
            image = self._image
            shown = (image.serial if image is not None else None, self.error)
            if shown == self._redraw_shown:
                return False
            self._redraw_shown = shown
            return True

    def wait_idle(self, timeout):
        """Wait (tests) until the worker has nothing to do; True if it got there."""
        deadline = time.monotonic() + timeout
        with self._condition:
            while self._pending is not None or self._busy:
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._condition.wait(left)
        return True

    def close(self, timeout=CLOSE_TIMEOUT_S):
        """Cancel what runs, stop the worker and drop the images. True if the worker ended."""
        with self._condition:
            self._closing = True
            self._pending = None
            self._latest += 1
            self._condition.notify_all()
            thread = self._thread
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout)
        with self._lock:
            self._image = None
        self._scene = self._view = None
        _live.discard(self)
        return thread is None or not thread.is_alive()

    @property
    def closed(self):
        return self._closing

    @property
    def thread(self):
        return self._thread

    def _fail(self, message):
        with self._condition:
            self._scene = None
            self._requested_key = None
            self._pending = None
            self._latest += 1  # cancels what runs: its image would be of a scene that errs
            self._condition.notify_all()
        with self._lock:
            self.error = message
            self._image = None
        self._log("error", None, None, None, None, message)

    def _maybe_submit(self):
        scene, view = self._scene, self._view
        if scene is None or view is None or self._closing:
            return False
        key = (scene.key, view.key)
        if key == self._requested_key:
            return False  # nothing that shows changed: the image in flight or shown stays
        self._requested_key = key
        shown = self.image()
        if shown is not None and shown.final and shown.key == key:
            # Back to what the finished image shows (an undo, a toggle): stop what runs, keep it.
            with self._condition:
                self._latest += 1
                self._pending = None
                self._condition.notify_all()
            return False
        with self._lock:
            self.error = None
        if scene.volumes:
            steps = resolution_steps(view.width, view.height, self.seconds_per_pixel, self.first_step_budget_s)
        else:
            steps = [(view.width, view.height)]  # nothing to render: one empty image
        cam_to_object = tuple(volume.world_to_object @ view.pose for volume in scene.volumes)
        with self._condition:
            self._serials += 1
            request = Request(self._serials, scene, view, tuple(steps), cam_to_object)
            self._latest = request.serial
            self._pending = request
            self.requests += 1
            if self._thread is None:
                self._thread = threading.Thread(target=self._work, name=WORKER_NAME, daemon=True)
                self._thread.start()
            self._condition.notify_all()
        return True

    # worker thread -----------------------------------------------------------------------

    def _work(self):
        while True:
            with self._condition:
                while self._pending is None and not self._closing:
                    self._condition.wait()
                if self._closing:
                    self._busy = False
                    self._condition.notify_all()
                    return
                request, self._pending = self._pending, None
                self._busy = True
            try:
                self._run(request)
            except Exception as error:  # a core error: shown in the viewport's status
                traceback.print_exc()
                with self._lock:
                    self.error = str(error)
                self._log("error", request.serial, None, None, None, str(error))
            finally:
                with self._condition:
                    self._busy = False
                    self._condition.notify_all()

    def _superseded(self, request):
        return self._latest != request.serial or self._closing

    def _run(self, request):
        view, scene = request.view, request.scene
        for step, (width, height) in enumerate(request.steps):
            if self.progress_hook is not None:
                self.progress_hook(request.serial, step, None)  # a step starts
            if self._superseded(request):
                self._log("superseded", request.serial, step, width, height, None)
                return
            started = time.perf_counter()
            results = []
            for volume, cam_to_object in zip(scene.volumes, request.cam_to_object):
                core_camera = cellcast_core.Camera(cam_to_object, view.projection, width, height, view.frame,
                                                   clip=view.clip)

                def keep_going(fraction, step=step):
                    if self.progress_hook is not None:
                        self.progress_hook(request.serial, step, fraction)
                    return not self._superseded(request)

                with self._lock:
                    self.renders += 1
                result = self._render(volume.mesh, core_camera, volume.transfer_function,
                                      progress=keep_going, **scene.options)
                if result.stats["cancelled"]:
                    self._log("cancelled", request.serial, step, width, height, dict(result.stats))
                    return
                results.append(result)
            elapsed = time.perf_counter() - started
            if results:
                rgba = compositing.composite(results, None, width, height)["Combined"]
                self.seconds_per_pixel = elapsed / (width * height)
            else:
                rgba = np.zeros((height, width, 4), dtype=np.float32)
            pixels = np.ascontiguousarray(rgba[::-1], dtype=np.float32).ravel()
            with self._lock:
                # Checked under the lock: an error clearing the image (_fail) is never undone.
                superseded = self._superseded(request)
                if not superseded:
                    self._image_serials += 1
                    self._image = PreviewImage(self._image_serials, request.serial, (scene.key, view.key), step,
                                               len(request.steps), width, height, pixels, elapsed)
            if superseded:
                self._log("superseded", request.serial, step, width, height, None)
                return
            self._log("finished", request.serial, step, width, height, elapsed)


# Every preview not closed yet: unregistering the add-on closes them all.
_live = weakref.WeakSet()


def close_all():
    """Close every open preview (the add-on is unregistered): no worker outlives it."""
    for preview in list(_live):
        preview.close()


def preview_threads():
    """The preview workers still running in this process."""
    return [t for t in threading.enumerate() if t.name == WORKER_NAME and t.is_alive()]


class RedrawTimer:
    """Asks an engine's viewport for a redraw when its preview has a new image (a bpy.app
    timer: on the main thread, where tag_redraw may be called). It holds the engine weakly,
    so that it never keeps a freed engine (and its worker) alive, and stops itself once the
    worker is idle and every image was asked for."""

    def __init__(self, preview, engine):
        engine_ref = weakref.ref(engine)
        self.redraws = 0

        def tick():
            engine = engine_ref()
            if engine is None or preview.closed:
                return None
            busy = preview.busy  # before polling: an image published after it is polled next tick
            if preview.poll_redraw():
                try:
                    engine.tag_redraw()
                except ReferenceError:  # the engine was freed under us
                    return None
                self.redraws += 1
            return REDRAW_POLL_S if busy else None

        self.tick = tick

    def ensure(self):
        if not bpy.app.timers.is_registered(self.tick):
            bpy.app.timers.register(self.tick, first_interval=REDRAW_POLL_S)

    def stop(self):
        if bpy.app.timers.is_registered(self.tick):
            bpy.app.timers.unregister(self.tick)
