"""The viewport preview's worker: what to render, at which resolutions, and when to stop.

No bpy here. The main thread (engine/viewport.py) hands over plain data, a
`SceneSnapshot` and a `View` (export/); a worker thread renders the newest pair with
engine/pipeline.py, coarse first (1/8 of the region's resolution, then 1/4, 1/2 and full),
and publishes each finished step as a `PreviewImage`. Its progress callback returns False
as soon as a newer request exists, which makes the core stop (stats["cancelled"]) and the
worker start over. The main thread only reads the newest finished image.
"""

import collections
import dataclasses
import threading
import time
import traceback
import weakref

import cellcast_core
import numpy as np

from .pipeline import render_snapshot

# Resolution steps: the region's resolution divided by each, coarse first. Without a
# measured speed the first step is 1/8; once one is known, the first step is the finest
# whose estimated time fits FIRST_STEP_BUDGET_S (down to 1/MAX_DIVISOR).
DEFAULT_DIVISORS = (8, 4, 2, 1)
MAX_DIVISOR = 32
FIRST_STEP_BUDGET_S = 0.1
# How long closing waits for the worker (a cancelled core render stops within ~50 ms).
CLOSE_TIMEOUT_S = 5.0
WORKER_NAME = "cellcast-preview"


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
    snapshot: object  # export.snapshot.SceneSnapshot
    view: object  # export.views.View at the region's full resolution
    steps: tuple  # ((w, h), ...)

    @property
    def key(self):
        return (self.snapshot.key, self.view.key)


@dataclasses.dataclass(frozen=True, eq=False)
class PreviewImage:
    """A finished step of a request. `serial` grows with every image published."""

    serial: int
    request: int
    key: tuple  # the request's (snapshot key, view key)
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


@dataclasses.dataclass(frozen=True)
class PreviewEvent:
    """What became of one step of a request, for the event log."""

    kind: str  # "finished", "cancelled" (the core stopped), "superseded" (a newer request
    #            came between two renders) or "error"
    request: int = None
    step: int = None
    width: int = None
    height: int = None
    seconds: float = None  # "finished": the step's render time
    stats: dict = None  # "cancelled": the core's stats
    message: str = None  # "error"


class PreviewWorker:
    """The preview of one viewport: the newest snapshot and view, the thread that renders
    them, and the newest finished image.

    set_snapshot / set_view / fail (main thread) start a new request when what shows
    changed; image() is what to draw; poll_redraw() says once per new image that a redraw
    is due; close() cancels and joins the thread. `render_scene` is the core's, handed to
    engine/pipeline.py (a caller may wrap it to watch or slow the renders).
    """

    def __init__(self, render_scene=cellcast_core.render_scene):
        self._render_scene = render_scene
        self._condition = threading.Condition()
        self._lock = threading.Lock()  # the published image, error, events and counters
        self._thread = None
        self._closing = False
        self._pending = None  # the Request the thread has not picked up yet
        self._busy = False  # the thread is rendering a request
        self._latest = 0  # serial of the newest request; older ones stop at their next progress call
        self._serials = 0
        self._image_serials = 0
        self._snapshot = None
        self._view = None
        self._requested_key = None
        self._image = None
        self._redraw_shown = (None, None)  # (image serial, error) a redraw was last asked for
        self.error = None
        self.seconds_per_pixel = None
        self.first_step_budget_s = FIRST_STEP_BUDGET_S
        self.requests = 0  # requests started
        self.renders = 0  # core renders called
        self._events = collections.deque(maxlen=256)
        _live.add(self)

    # main thread -------------------------------------------------------------------------

    def set_snapshot(self, snapshot):
        """The scene to show; starts a new request if it changed. True when one started."""
        self._snapshot = snapshot
        return self._maybe_submit()

    def set_view(self, view):
        """The view to show; starts a new request if it changed. True when one started."""
        self._view = view
        return self._maybe_submit()

    def fail(self, message):
        """The scene cannot be rendered: cancel what runs, take the image down, keep `message`."""
        with self._condition:
            self._snapshot = None
            self._requested_key = None
            self._pending = None
            self._latest += 1  # cancels what runs: its image would be of a scene that errs
            self._condition.notify_all()
        with self._lock:
            self.error = message
            self._image = None
        self._log(PreviewEvent("error", message=message))

    def events(self):
        """[PreviewEvent] of the latest requests' steps, oldest first."""
        with self._lock:
            return list(self._events)

    def _log(self, event):
        with self._lock:
            self._events.append(event)

    @property
    def has_snapshot(self):
        return self._snapshot is not None or self.error is not None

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
        """Wait until the thread has nothing to do; True if it got there."""
        deadline = time.monotonic() + timeout
        with self._condition:
            while self._pending is not None or self._busy:
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._condition.wait(left)
        return True

    def close(self, timeout=CLOSE_TIMEOUT_S):
        """Cancel what runs, stop the thread and drop the images. True if the thread ended."""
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
        self._snapshot = self._view = None
        _live.discard(self)
        return thread is None or not thread.is_alive()

    @property
    def closed(self):
        return self._closing

    @property
    def thread(self):
        return self._thread

    def _maybe_submit(self):
        snapshot, view = self._snapshot, self._view
        if snapshot is None or view is None or self._closing:
            return False
        key = (snapshot.key, view.key)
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
        if snapshot.volumes:
            steps = resolution_steps(view.width, view.height, self.seconds_per_pixel, self.first_step_budget_s)
        else:
            steps = [(view.width, view.height)]  # nothing to render: one empty image
        with self._condition:
            self._serials += 1
            request = Request(self._serials, snapshot, view, tuple(steps))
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
                self._log(PreviewEvent("error", request.serial, message=str(error)))
            finally:
                with self._condition:
                    self._busy = False
                    self._condition.notify_all()

    def _superseded(self, request):
        return self._latest != request.serial or self._closing

    def _counted_render(self, *args, **kwargs):
        with self._lock:
            self.renders += 1
        return self._render_scene(*args, **kwargs)

    def _run(self, request):
        for step, (width, height) in enumerate(request.steps):
            if self._superseded(request):
                self._log(PreviewEvent("superseded", request.serial, step, width, height))
                return
            rendered = render_snapshot(
                request.snapshot,
                request.view.resized(width, height),
                lambda _fraction: not self._superseded(request),
                render_scene=self._counted_render,
            )
            if rendered.cancelled:
                stats = dict(rendered.result.stats)
                self._log(PreviewEvent("cancelled", request.serial, step, width, height, stats=stats))
                return
            if rendered.result is not None:
                self.seconds_per_pixel = rendered.seconds / (width * height)
            pixels = np.ascontiguousarray(rendered.passes["Combined"][::-1], dtype=np.float32).ravel()
            with self._lock:
                # Checked under the lock: an error clearing the image (fail) is never undone.
                superseded = self._superseded(request)
                if not superseded:
                    self._image_serials += 1
                    self._image = PreviewImage(
                        self._image_serials,
                        request.serial,
                        request.key,
                        step,
                        len(request.steps),
                        width,
                        height,
                        pixels,
                        rendered.seconds,
                    )
            if superseded:
                self._log(PreviewEvent("superseded", request.serial, step, width, height))
                return
            self._log(PreviewEvent("finished", request.serial, step, width, height, seconds=rendered.seconds))


# Every preview not closed yet: unregistering the add-on closes them all.
_live = weakref.WeakSet()


def close_all():
    """Close every open preview (the add-on is unregistered): no worker outlives it."""
    for preview in list(_live):
        preview.close()


def preview_threads():
    """The preview workers still running in this process."""
    return [t for t in threading.enumerate() if t.name == WORKER_NAME and t.is_alive()]
