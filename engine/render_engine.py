"""The Cellcast render engine: final renders (F12, batch, animation) and the viewport preview."""

import traceback

import bpy
import cellcast_core
import numpy as np

from . import camera, compositing
from .errors import SceneError
from .mesh_cache import mesh_cache
from .volumes import scene_volumes

ENGINE_ID = "CELLCAST"

CORE_METHODS = {'EME': "eme", 'ME': "me", 'BUNYK': "bunyk", 'ZSWEEP': "zsweep"}

# The viewport preview renders one pixel per VIEWPORT_PIXEL_SIZE^2 screen pixels: fast enough
# to redraw while orbiting a mesh of a few hundred thousand cells.
VIEWPORT_PIXEL_SIZE = 3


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
    settings = scene.cellcast
    results = []
    for index, volume in enumerate(volumes):
        result = cellcast_core.render(
            volume.mesh, view.core_camera(volume.name, volume.matrix_world), volume.transfer_function,
            method=CORE_METHODS[settings.method],
            threads=settings.threads,
            progress=lambda fraction, index=index: progress(index, len(volumes), fraction),
            opacity_threshold=settings.opacity_threshold,
            integration=settings.integration.lower(),
            # The baselines interpolate between faces only.
            interpolation=settings.interpolation.lower() if settings.method in {'EME', 'ME'} else "faces",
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
        passes = render_view(depsgraph, view, self._progress, self._show_stats)
        self._write_result(depsgraph.view_layer, *view.region_size, passes)

    def _progress(self, index, count, fraction):
        self.update_progress((index + fraction) / count)
        # Returning False cancels the core's render (Esc in the UI).
        return not self.test_break()

    def _show_stats(self, volume, result):
        stats = result.stats
        used_mb = stats["bytes_total"] / 2**20
        cells = volume.mesh.info()["cells"]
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

    # Viewport (Rendered shading). Not reachable in background mode, where drawing raises.

    def view_update(self, context, depsgraph):
        self.tag_redraw()

    def view_draw(self, context, depsgraph):
        import gpu  # here: in background mode gpu imports but every drawing call raises
        from gpu_extras.presets import draw_texture_2d

        region = context.region
        width = max(1, region.width // VIEWPORT_PIXEL_SIZE)
        height = max(1, region.height // VIEWPORT_PIXEL_SIZE)
        try:
            passes = render_view(depsgraph, camera.viewport_view(context.region_data, width, height))
        except Exception as error:  # nowhere to report from a draw call but the status bar
            self.update_stats("", f"Cellcast: {error}")
            return
        pixels = gpu.types.Buffer('FLOAT', width * height * 4, _bottom_row_first(passes["Combined"]))
        texture = gpu.types.GPUTexture((width, height), format='RGBA16F', data=pixels)
        gpu.state.blend_set('ALPHA_PREMULT')
        self.bind_display_space_shader(depsgraph.scene)
        draw_texture_2d(texture, (0, 0), region.width, region.height)
        self.unbind_display_space_shader()
        gpu.state.blend_set('NONE')


def _bottom_row_first(pixels):
    """Flat float32 pixels, rows bottom to top as Blender stores them (the core's run top down)."""
    return np.ascontiguousarray(pixels[::-1], dtype=np.float32).ravel()


def register():
    bpy.utils.register_class(CellcastRenderEngine)


def unregister():
    bpy.utils.unregister_class(CellcastRenderEngine)
    mesh_cache.clear()
