"""The Cellcast render engine: final renders (F12, batch, animation) and the viewport preview."""

import traceback

import bpy
import cellcast_core
import numpy as np

from . import camera, compositing, preview, viewport_draw
from .errors import SceneError
from .mesh_cache import mesh_cache
from .render_options import render_options
from .volumes import scene_volumes

ENGINE_ID = "CELLCAST"


def render_passes(view_layer):
    """[(name, channels, channel ids, type)] of the passes `view_layer` asks for."""
    passes = [("Combined", 4, "RGBA", 'COLOR')]
    if view_layer.use_pass_z:
        passes.append(("Depth", 1, "Z", 'VALUE'))
    if view_layer.cellcast.use_pass_cells:
        passes.append(("Cells", 1, "X", 'VALUE'))
    if view_layer.cellcast.use_pass_failed:
        passes.append(("Failed", 1, "X", 'VALUE'))
    return passes


def render_view(depsgraph, view, progress=lambda index, count, fraction: True, on_result=None):
    """{pass name: array} of every visible volume seen through `view`, composited.

    progress(index, count, fraction) returning False cancels; on_result(volume, result) sees
    each volume's core result (stats).
    """
    scene = depsgraph.scene
    mesh_cache.begin_render()
    volumes = scene_volumes(depsgraph)
    mesh_cache.end_render()
    options = render_options(scene.cellcast)
    results = []
    for index, volume in enumerate(volumes):
        result = cellcast_core.render(
            volume.mesh, view.core_camera(volume.name, volume.matrix_world), volume.transfer_function,
            progress=lambda fraction, index=index: progress(index, len(volumes), fraction),
            **options,
        )
        if on_result:
            on_result(volume, result)
        results.append(result)
        if result.stats["cancelled"]:
            break
    if results:
        passes = compositing.composite(results, view.region, view.width, view.height)
    else:
        width, height = view.region_size
        passes = compositing.empty_passes(height, width)
    if not scene.render.film_transparent:
        compositing.over_background(passes["Combined"], scene.world.color if scene.world else (0.0, 0.0, 0.0))
    return passes


class CellcastRenderEngine(bpy.types.RenderEngine):
    bl_idname = ENGINE_ID
    bl_label = "Cellcast"
    # Without it the compositor never runs on our result.
    bl_use_postprocess = True
    # Solid and Material Preview shading keep working with Cellcast as the scene's engine.
    bl_use_eevee_viewport = True

    def __init__(self, *args, **kwargs):
        # A bare __init__(self) raises TypeError from Blender 4.5 on.
        super().__init__(*args, **kwargs)

    def update_render_passes(self, scene=None, renderlayer=None):
        for name, channels, channel_ids, kind in render_passes(renderlayer):
            self.register_pass(scene, renderlayer, name, channels, channel_ids, kind)

    def render(self, depsgraph):
        # Only an ERROR report makes the render operator fail (and a batch render exit
        # non-zero without writing the image); an exception alone would still write it.
        try:
            self._render(depsgraph)
        except SceneError as error:
            self.report({'ERROR'}, str(error))
        except Exception as error:  # the core's errors and anything unforeseen
            traceback.print_exc()
            self.report({'ERROR'}, f"Cellcast: {error}")

    def _render(self, depsgraph):
        scene = depsgraph.scene
        camera_object = self.camera_override or scene.camera
        if camera_object is None:
            raise SceneError("The scene has no camera")
        # resolution_x/y already include the resolution percentage.
        view = camera.scene_camera_view(camera_object.evaluated_get(depsgraph), scene.render,
                                        self.resolution_x, self.resolution_y)
        self.update_stats("", "Cellcast: loading volumes")
        passes = render_view(depsgraph, view, self._progress, self._volume_rendered)
        self._write_result(depsgraph.view_layer, *view.region_size, passes)

    def _progress(self, index, count, fraction):
        self.update_progress((index + fraction) / count)
        # Returning False cancels the core's render (Esc in the UI).
        return not self.test_break()

    def _volume_rendered(self, volume, result):
        info = volume.mesh.info()
        self._show_stats(volume, result, info["cells"])
        if info["nonfinite_scalars"]:
            # Not an error: the core renders them transparent, but the image may not be
            # what the user expects (a solver's NaN, a blanked region).
            self.report({'WARNING'}, nonfinite_warning(volume.name, info["nonfinite_scalars"]))

    def _show_stats(self, volume, result, cells):
        stats = result.stats
        used_mb = stats["bytes_total"] / 2**20
        self.update_stats("", f"Cellcast | {volume.name} | {stats['method'].upper()} | "
                              f"{cells:,} cells | {used_mb:.1f} MiB | {stats['render_s']:.2f} s")
        self.update_memory_stats(memory_used=used_mb, memory_peak=used_mb)

    def _write_result(self, view_layer, width, height, passes):
        # With a render border the result is clamped to it: (0, 0) is its bottom-left pixel.
        result = self.begin_result(0, 0, width, height, layer=view_layer.name)
        for render_pass in result.layers[0].passes:
            pixels = passes.get(render_pass.name)
            if pixels is not None:
                render_pass.rect.foreach_set(_bottom_row_first(pixels))
        self.end_result(result)

    # Viewport (Rendered shading). The decisions (what to render, at which resolution, when
    # to stop) are preview.py's; drawing is viewport_draw.py's, the only user of gpu.

    def view_update(self, context, depsgraph):
        """The scene changed (Blender calls this for every depsgraph update): gather it; a
        new request starts only if something that shows changed."""
        viewport = self._viewport_preview()
        if viewport.update_scene(depsgraph):
            self._redraw_timer.ensure()
        if viewport.error:
            self.tag_redraw()  # take down the image of a scene that no longer renders
        self._show_preview_status(viewport)

    def view_draw(self, context, depsgraph):
        """Draw the newest finished image; a changed view (orbit, zoom, resize) starts a new
        request, whose steps the redraw timer asks to draw as they finish."""
        viewport = self._viewport_preview()
        if not viewport.has_scene:
            viewport.update_scene(depsgraph)
        region = context.region
        viewport.update_view(context.region_data, region.width, region.height)
        if viewport.busy:
            self._redraw_timer.ensure()
        self._show_preview_status(viewport)
        image = viewport.image()
        if image is not None:
            self._draw_preview(depsgraph.scene, region.width, region.height, image)

    def _viewport_preview(self):
        viewport = getattr(self, "_viewport", None)
        if viewport is None:
            viewport = self._viewport = preview.ViewportPreview()
            self._redraw_timer = preview.RedrawTimer(viewport, self)
            self._draw_cache = viewport_draw.DrawCache()
            self._preview_status = None
        return viewport

    def _draw_preview(self, scene, width, height, image):
        viewport_draw.draw_image(self, self._draw_cache, scene, width, height, image)

    def _show_preview_status(self, viewport):
        """The viewport's status text: the error, or the step shown; set only when it changes."""
        image = viewport.image()
        if viewport.error:
            text = f"Cellcast: {viewport.error}"
        elif image is None:
            text = "Cellcast: rendering" if viewport.busy else ""
        else:
            step = "" if image.final else f" (step {image.step + 1}/{image.steps})"
            text = f"Cellcast | {image.width} x {image.height}{step}"
        if text != getattr(self, "_preview_status", None):
            self._preview_status = text
            self.update_stats("", text)

    def free_viewport_preview(self):
        """Stop the worker (joined), the redraw timer and the texture: the viewport closed or
        left Rendered shading, or the engine was switched. True if the worker ended."""
        viewport = getattr(self, "_viewport", None)
        if viewport is None:
            return True
        self._viewport = None
        self._redraw_timer.stop()
        self._draw_cache.free()
        return viewport.close()

    def __del__(self):
        # Blender drops its engine when the viewport closes, its shading leaves Rendered or
        # the scene's engine changes; nothing of ours (the timer holds it weakly, the worker
        # not at all) keeps the engine alive, so this runs then.
        self.free_viewport_preview()


def nonfinite_warning(object_name, count):
    """What a render says about a volume whose field has `count` NaN or infinite values."""
    obj = bpy.data.objects.get(object_name)
    field = f"field {obj.cellcast.field!r}" if obj is not None else "its field"
    return f"Object {object_name!r}: {field} has {count:,} NaN or infinite values; they render transparent"


def _bottom_row_first(pixels):
    """Flat float32 pixels, rows bottom to top as Blender stores them (the core's run top down)."""
    return np.ascontiguousarray(pixels[::-1], dtype=np.float32).ravel()


def register():
    bpy.utils.register_class(CellcastRenderEngine)


def unregister():
    preview.close_all()  # no preview worker outlives the add-on
    bpy.utils.unregister_class(CellcastRenderEngine)
    mesh_cache.clear()
