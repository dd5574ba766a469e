"""Drawing the viewport preview: the scene's surfaces under the volumes' image, the image,
and the volumes' colour legends over it (the volumes' wireframe in other shadings is
volume_object/wireframe.py's).

In background mode `gpu` imports but every drawing call raises, so it is imported inside
the drawing function, never at module level. What to draw is decided in preview.py.

The legends are F12's (legend.legend_layer: the same layout, Blender's font through blf),
laid out for the frame they lie in and uploaded once per change, so that the viewport shows
exactly what F12 writes, at the viewport's size.
"""

import numpy as np

from ..legend import bar as legend
from . import compositing


class DrawCache:
    """The texture of the image drawn last; a new one is uploaded only for a new image."""

    def __init__(self):
        self.texture = None
        self.serial = None
        self.uploads = 0

    def texture_for(self, image):
        if image.serial != self.serial or self.texture is None:
            self.texture = _texture(image.width, image.height, image.pixels)
            self.serial = image.serial
            self.uploads += 1
        return self.texture

    def free(self):
        self.texture = None
        self.serial = None


class LegendCache:
    """The texture of the legends drawn last (cropped to where they are) and where it lies;
    made again only when the legends or the frame they lie in change."""

    def __init__(self):
        self.key = None
        self.texture = None
        self.rect = None  # (x, y, width, height) of the texture in the region, from the bottom left
        self.made = 0
        self.inverse = None  # the snapshot's colour_inverse: the legends' colours through it, as F12's

    def texture_for(self, legends, frame):
        """(texture, rect) of the legends laid out as F12 lays them out in an image of the
        frame's size (x, y, width, height: the camera frame in camera view, else the region),
        or (None, None) when none shows."""
        key = (tuple(legend.layer_key(item) for item in legends), frame, self.inverse)
        if key != self.key:
            self.key, self.texture, self.rect = key, None, None
            pixels, self.rect = legend_placement(legends, frame)
            if pixels is not None:
                compositing.through_view_inverse(pixels, self.inverse)
                self.texture = _texture(pixels.shape[1], pixels.shape[0], pixels.ravel())
                self.made += 1
        return self.texture, self.rect

    def free(self):
        self.key = self.texture = self.rect = None


def legend_placement(legends, frame):
    """(pixels, rect) of the legends as F12 lays them out in an image of the frame's size: the
    (h, w, 4) premultiplied pixels (rows from the bottom, as GL's) of where they lie, and that
    rect (x, y, width, height) in the region, from its bottom left; (None, None) when none shows."""
    x, y, width, height = frame
    layer = legend.legend_layer(legends, width, height)
    rows, cols = np.nonzero(layer[..., 3] > 0.0)
    if not len(rows):
        return None, None
    top, bottom, left, right = rows.min(), rows.max() + 1, cols.min(), cols.max() + 1
    pixels = np.ascontiguousarray(layer[top:bottom, left:right][::-1])
    return pixels, (x + int(left), y + height - int(bottom), int(right - left), int(bottom - top))


class SurfaceCache:
    """The batch of the surfaces drawn last, each triangle with its corners' normals and its
    colour; made again only when the surfaces or their shading change."""

    def __init__(self):
        self.surfaces = None  # the Surfaces the batch was made of (a snapshot's: new each update)
        self.key = None
        self.batch = None
        self.shader = None
        self.made = 0

    def batch_for(self, surfaces):
        if surfaces is not self.surfaces:
            self.surfaces = surfaces
            key = (surfaces.key, surfaces.shading.key)
            if key != self.key:
                self.key, self.batch = key, None
        if self.batch is None:
            self.shader = self.shader or _surface_shader()
            self.batch = _surface_batch(self.shader, surfaces)
            self.made += 1
        return self.shader, self.batch

    def free(self):
        self.surfaces = self.key = self.batch = self.shader = None


def corner_attributes(surfaces):
    """{"pos", "nor", "color"} at each triangle's corners, (3T, 3) float32 positions and unit
    normals and (3T, 4) colours with whether light shades them (Surfaces.shading): a corner of
    its own for every triangle, as flat and smooth faces both need."""
    shading = surfaces.shading
    return {
        "pos": surfaces.points[surfaces.triangles].reshape(-1, 3).astype(np.float32),
        "nor": np.ascontiguousarray(shading.normals.reshape(-1, 3), dtype=np.float32),
        "color": np.repeat(np.asarray(shading.colors, dtype=np.float32), 3, axis=0),
    }


# The surfaces' shading: an emitting surface in its colour, as every renderer shows it; the
# others lit from the eye, as Solid shading's default studio light and the headlight of most
# previews, two-sided (a mesh's inside shows as its outside does), with an ambient floor so
# that a surface seen edge-on is still told from the background.
SURFACE_AMBIENT = 0.25
# (World space throughout: a view matrix besides view_projection would pass the 128 bytes of
# push constants some drivers allow, Mesa's among them.)
_SURFACE_VERTEX = """
void main()
{
  vec3 to_eye = perspective > 0.5 ? eye - pos : -forward;
  float facing = abs(dot(nor, normalize(to_eye)));
  shaded = vec4(color.rgb * mix(1.0, ambient + (1.0 - ambient) * facing, color.a), 1.0);
  gl_Position = view_projection * vec4(pos, 1.0);
}
"""
_SURFACE_FRAGMENT = """
void main()
{
  frag_color = shaded;
}
"""


def _surface_shader():
    import gpu  # here: see the module's docstring

    info = gpu.types.GPUShaderCreateInfo()
    info.push_constant("MAT4", "view_projection")
    info.push_constant("VEC3", "eye")
    info.push_constant("VEC3", "forward")
    info.push_constant("FLOAT", "perspective")
    info.push_constant("FLOAT", "ambient")
    info.vertex_in(0, "VEC3", "pos")
    info.vertex_in(1, "VEC3", "nor")
    info.vertex_in(2, "VEC4", "color")
    interface = gpu.types.GPUStageInterfaceInfo("cellcast_surface")
    interface.smooth("VEC4", "shaded")
    info.vertex_out(interface)
    info.fragment_out(0, "VEC4", "frag_color")
    info.vertex_source(_SURFACE_VERTEX)
    info.fragment_source(_SURFACE_FRAGMENT)
    return gpu.shader.create_from_info(info)


def _surface_batch(shader, surfaces):
    from gpu_extras.batch import batch_for_shader

    return batch_for_shader(shader, "TRIS", corner_attributes(surfaces))


def draw_surfaces(cache, surfaces, background, region_3d):
    """Clear the view to `background` (scene-linear RGB; None, with transparent film, leaves
    what Blender drew) and draw the surfaces through the viewport's own matrices, depth
    tested among themselves: what the volumes' image (whose rays stop at the same surfaces)
    is then laid over, premultiplied, as F12 lays the volumes over the surfaces' render."""
    import gpu  # here: see the module's docstring

    framebuffer = gpu.state.active_framebuffer_get()
    framebuffer.clear(color=None if background is None else (*background, 1.0), depth=1.0)
    if surfaces.empty:
        return
    shader, batch = cache.batch_for(surfaces)
    gpu.state.depth_test_set("LESS_EQUAL")
    gpu.state.depth_mask_set(True)
    try:
        shader.bind()
        camera_to_world = region_3d.view_matrix.inverted()
        shader.uniform_float("view_projection", region_3d.window_matrix @ region_3d.view_matrix)
        shader.uniform_float("eye", camera_to_world.translation)
        shader.uniform_float("forward", -camera_to_world.col[2].xyz.normalized())  # the view looks down its -Z
        shader.uniform_float("perspective", 1.0 if region_3d.is_perspective else 0.0)
        shader.uniform_float("ambient", SURFACE_AMBIENT)
        batch.draw(shader)
    finally:
        gpu.state.depth_mask_set(False)
        gpu.state.depth_test_set("NONE")


def _texture(width, height, pixels):
    """An RGBA16F texture of width x height float32 RGBA `pixels` (flat), rows from the bottom."""
    import gpu  # here: see the module's docstring

    buffer = gpu.types.Buffer("FLOAT", width * height * 4, pixels)
    return gpu.types.GPUTexture((width, height), format="RGBA16F", data=buffer)


def draw_legends(engine, cache, scene, legends, frame):
    """Draw the volumes' legends over the image, placed and sized in `frame` as F12 places them
    in its image, through the scene's view transform as the image (and F12's legends) are."""
    import gpu  # here: see the module's docstring
    from gpu_extras.presets import draw_texture_2d

    texture, rect = cache.texture_for(legends, frame)
    if texture is None:
        return
    gpu.state.blend_set("ALPHA_PREMULT")
    engine.bind_display_space_shader(scene)
    try:
        draw_texture_2d(texture, rect[:2], *rect[2:])
    finally:
        engine.unbind_display_space_shader()
        gpu.state.blend_set("NONE")


def draw_image(engine, cache, scene, width, height, image):
    """Draw `image` stretched over the width x height region: opaque (the volumes over the
    World's colour, as F12 renders them), or premultiplied over the surfaces draw_surfaces
    drew, or, with transparent film, over what Blender draws behind a render engine's view
    (the transparency checkerboard).

    The display-space shader only samples the texture: the viewport's buffer is scene
    linear, and Blender applies the scene's view transform, look, exposure, gamma and curves
    to all of it afterwards, as it does to Cycles' and EEVEE's views. So what lies under the
    image (the World's colour, the surfaces) is scene linear too, composited in linear light
    as F12 composites it."""
    import gpu  # here: see the module's docstring
    from gpu_extras.presets import draw_texture_2d

    texture = cache.texture_for(image)
    gpu.state.blend_set("ALPHA_PREMULT")
    engine.bind_display_space_shader(scene)
    try:
        draw_texture_2d(texture, (0, 0), width, height)
    finally:
        engine.unbind_display_space_shader()
        gpu.state.blend_set("NONE")
