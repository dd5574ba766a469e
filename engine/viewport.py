"""The viewport preview's side in Blender (Rendered shading): reading the scene and the
view on the main thread, the status text, the redraw timer and drawing.

What to render and when is preview_worker.py's (no bpy); drawing is viewport_draw.py's,
its only user of gpu.
"""

import dataclasses
import traceback
import weakref

import bpy
from bpy_extras import view3d_utils

from ..export.snapshot import colour_key, picture_background, snapshot_scene
from ..export.views import viewport_view
from ..messages import SceneError, short_message
from . import viewport_draw
from .preview_worker import PreviewWorker

# How often the redraw timer looks for a finished step while the worker runs.
REDRAW_POLL_S = 0.03


class ViewportSession:
    """One viewport's preview: its worker, the redraw timer and the texture drawn.

    The engine calls update_scene from view_update and draw from view_draw; free stops it all.
    """

    def __init__(self, engine, worker=None):
        self.worker = worker or PreviewWorker()
        self.redraw_timer = RedrawTimer(self.worker, engine)
        self.draw_cache = viewport_draw.DrawCache()
        self.legend_cache = viewport_draw.LegendCache()
        self.surface_cache = viewport_draw.SurfaceCache()
        self.legends = ()  # the newest snapshot's volumes' legends (F12's)
        # (surfaces, background) drawn under the image when the rays meet surfaces, else None
        self.underlay = None
        self.status = None  # the status text shown (update_stats has no getter)
        self.colour_key = None  # the scene's colour_key at the newest snapshot
        _sessions.add(self)

    def update_scene(self, engine, depsgraph):
        """The scene changed (Blender calls view_update for every depsgraph update): take a
        new snapshot; a new request starts only if something that shows changed."""
        started = False
        self.legends = ()
        self.underlay = None
        self.colour_key = colour_key(depsgraph.scene)
        try:
            snapshot = snapshot_scene(depsgraph, shaded_surfaces=True)
            if not snapshot.surfaces.empty:
                # The surfaces the rays stop at are drawn under the volumes, so a cut volume
                # never shows an unexplained hole: the image is the volumes alone then, laid
                # over the surfaces and the background (draw).
                self.underlay = (snapshot.surfaces, picture_background(depsgraph.scene))
                snapshot = dataclasses.replace(snapshot, background=None)
            started = self.worker.set_snapshot(snapshot)
            self.legends = snapshot.overlays
            self.legend_cache.inverse = snapshot.colour_inverse
        except SceneError as error:
            self.worker.fail(str(error))
        except Exception as error:  # the core's errors and anything unforeseen
            traceback.print_exc()
            self.worker.fail(str(error))
        if started:
            self.redraw_timer.ensure()
        if self.worker.error:
            engine.tag_redraw()  # take down the image of a scene that no longer renders
        self.show_status(engine)

    def draw(self, engine, context, depsgraph):
        """Draw the newest finished image; a changed view (orbit, zoom, resize) starts a new
        request, whose steps the redraw timer asks to draw as they finish."""
        if not self.worker.has_snapshot or colour_key(depsgraph.scene) != self.colour_key:
            self.update_scene(engine, depsgraph)
        region = context.region
        self.worker.set_view(viewport_view(context.region_data, region.width, region.height))
        if self.worker.busy:
            self.redraw_timer.ensure()
        self.show_status(engine)
        image = self.worker.image()
        if image is not None:
            if self.underlay is not None:
                engine.draw_preview_surfaces(self.surface_cache, *self.underlay, context.region_data)
            engine.draw_preview_image(self.draw_cache, depsgraph.scene, region.width, region.height, image)
            if self.legends and not self.worker.error:
                engine.draw_preview_legends(self.legend_cache, depsgraph.scene, self.legends, legend_frame(context))

    def show_status(self, engine):
        """The viewport's status text: the error, or the step shown; set only when it changes."""
        image = self.worker.image()
        if self.worker.error:
            text = short_message(f"Cellcast: {self.worker.error}")
        elif image is None:
            text = "Cellcast: rendering" if self.worker.busy else ""
        else:
            step = "" if image.final else f" (step {image.step + 1}/{image.steps})"
            text = f"Cellcast | {image.width} x {image.height}{step}"
        if text != self.status:
            self.status = text
            engine.update_stats("", text)

    def free(self):
        """Stop the worker (joined), the redraw timer and the texture. True if the worker ended."""
        self.redraw_timer.stop()
        self.draw_cache.free()
        self.legend_cache.free()
        self.surface_cache.free()
        return self.worker.close()


def legend_frame(context):
    """(x, y, width, height), from the region's bottom left, of what F12's image shows: the
    camera frame in camera view (as Blender draws its border), else the whole region."""
    region, region_3d = context.region, context.region_data
    camera = context.scene.camera
    if region_3d.view_perspective != "CAMERA" or camera is None:
        return (0, 0, region.width, region.height)
    corners = [camera.matrix_world @ corner for corner in camera.data.view_frame(scene=context.scene)]
    points = [view3d_utils.location_3d_to_region_2d(region, region_3d, corner) for corner in corners]
    if any(point is None for point in points):
        return (0, 0, region.width, region.height)
    xs, ys = [p.x for p in points], [p.y for p in points]
    x, y = round(min(xs)), round(min(ys))
    return (x, y, max(1, round(max(xs)) - x), max(1, round(max(ys)) - y))


# Every viewport session: what statuses() reads.
_sessions = weakref.WeakSet()


def statuses():
    """The status text of each open viewport preview (Blender keeps update_stats' text with no
    getter): what a script, or the window tests, can read of what the viewport says."""
    return [s.status for s in list(_sessions) if not s.worker.closed]


class RedrawTimer:
    """Asks an engine's viewport for a redraw when its preview has a new image (a bpy.app
    timer: on the main thread, where tag_redraw may be called). It holds the engine weakly,
    so that it never keeps a freed engine (and its worker) alive, and stops itself once the
    worker is idle and every image was asked for."""

    def __init__(self, worker, engine):
        engine_ref = weakref.ref(engine)
        self.redraws = 0

        def tick():
            engine = engine_ref()
            if engine is None or worker.closed:
                return None
            busy = worker.busy  # before polling: an image published after it is polled next tick
            if worker.poll_redraw():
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
