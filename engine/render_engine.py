"""The Cellcast render engine: Blender's entry points, each handed on to the module that
does the work (final_render.py for F12 and batch, viewport.py for Rendered shading)."""

import traceback

import bpy

from ..export.mesh_cache import mesh_cache
from ..ids import ENGINE_ID
from ..messages import SceneError
from . import final_render, preview_worker, viewport, viewport_draw


class CellcastRenderEngine(bpy.types.RenderEngine):
    bl_idname = ENGINE_ID
    bl_label = "Cellcast"
    # Without it the compositor never runs on our result.
    bl_use_postprocess = True
    # Solid and Material Preview shading keep working with Cellcast as the scene's engine.
    bl_use_eevee_viewport = True

    # The ViewportSession, made on the first view_update/view_draw. A class attribute, not
    # set in __init__: Blender 4.2 does not call __init__ for every engine it makes.
    viewport = None

    def __init__(self, *args, **kwargs):
        # A bare __init__(self) raises TypeError from Blender 4.5 on.
        super().__init__(*args, **kwargs)

    def update_render_passes(self, scene=None, renderlayer=None):
        for name, channels, channel_ids, kind in final_render.render_passes(renderlayer):
            self.register_pass(scene, renderlayer, name, channels, channel_ids, kind)

    def render(self, depsgraph):
        # The one error policy: only an ERROR report makes the render operator fail (and a
        # batch render exit non-zero without writing the image); an exception alone would
        # still write it.
        try:
            final_render.render(self, depsgraph)
        except SceneError as error:
            self.report({"ERROR"}, str(error))
        except Exception as error:  # the core's errors and anything unforeseen
            traceback.print_exc()
            self.report({"ERROR"}, f"Cellcast: {error}")

    def view_update(self, context, depsgraph):
        self._viewport_session().update_scene(self, depsgraph)

    def view_draw(self, context, depsgraph):
        self._viewport_session().draw(self, context, depsgraph)

    def draw_preview_image(self, cache, scene, width, height, image):
        viewport_draw.draw_image(self, cache, scene, width, height, image)

    def draw_preview_surfaces(self, cache, surfaces, background, region_3d):
        viewport_draw.draw_surfaces(cache, surfaces, background, region_3d)

    def draw_preview_legends(self, cache, scene, legends, frame):
        viewport_draw.draw_legends(self, cache, scene, legends, frame)

    def _viewport_session(self):
        if self.viewport is None:
            self.viewport = viewport.ViewportSession(self)
        return self.viewport

    def free_viewport_preview(self):
        """Stop the viewport's worker (joined), timer and texture: the viewport closed or left
        Rendered shading, or the engine was switched. True if the worker ended."""
        session, self.viewport = self.viewport, None
        return session.free() if session is not None else True

    def __del__(self):
        # Blender drops its engine when the viewport closes, its shading leaves Rendered or
        # the scene's engine changes; nothing of ours (the timer holds it weakly, the worker
        # not at all) keeps the engine alive, so this runs then.
        self.free_viewport_preview()


def register():
    bpy.utils.register_class(CellcastRenderEngine)


def unregister():
    preview_worker.close_all()  # no preview worker outlives the add-on
    bpy.utils.unregister_class(CellcastRenderEngine)
    mesh_cache.clear()
