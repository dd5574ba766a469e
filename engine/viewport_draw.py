"""Drawing the viewport preview's image and the volumes' colour legends over it (the volumes'
wireframe in other shadings is volume_object/wireframe.py's).

In background mode `gpu` imports but every drawing call raises, so it is imported inside
the drawing function, never at module level. What to draw is decided in preview.py.

The legends are F12's (legend.legend_layer: the same layout, Blender's font through blf),
laid out for the frame they lie in and uploaded once per change, so that the viewport shows
exactly what F12 writes, at the viewport's size.
"""

import numpy as np

from . import legend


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

    def texture_for(self, legends, frame):
        """(texture, rect) of the legends laid out as F12 lays them out in an image of the
        frame's size (x, y, width, height: the camera frame in camera view, else the region),
        or (None, None) when none shows."""
        key = (tuple(legend.layer_key(item) for item in legends), frame)
        if key != self.key:
            self.key, self.texture, self.rect = key, None, None
            pixels, self.rect = legend_placement(legends, frame)
            if pixels is not None:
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


def _texture(width, height, pixels):
    """An RGBA16F texture of width x height float32 RGBA `pixels` (flat), rows from the bottom."""
    import gpu  # here: see the module's docstring

    buffer = gpu.types.Buffer('FLOAT', width * height * 4, pixels)
    return gpu.types.GPUTexture((width, height), format='RGBA16F', data=buffer)


def draw_legends(engine, cache, scene, legends, frame):
    """Draw the volumes' legends over the image, placed and sized in `frame` as F12 places them
    in its image, through the scene's view transform as the image (and F12's legends) are."""
    import gpu  # here: see the module's docstring
    from gpu_extras.presets import draw_texture_2d

    texture, rect = cache.texture_for(legends, frame)
    if texture is None:
        return
    gpu.state.blend_set('ALPHA_PREMULT')
    engine.bind_display_space_shader(scene)
    try:
        draw_texture_2d(texture, rect[:2], *rect[2:])
    finally:
        engine.unbind_display_space_shader()
        gpu.state.blend_set('NONE')


def draw_image(engine, cache, scene, width, height, image):
    """Draw `image` stretched over the width x height region: opaque (the volumes over the
    World's colour, as F12 renders them) or, with transparent film, premultiplied over what
    Blender draws behind a render engine's view (the transparency checkerboard).

    The display-space shader only samples the texture: the viewport's buffer is scene
    linear, and Blender applies the scene's view transform, look, exposure, gamma and curves
    to all of it afterwards, as it does to Cycles' and EEVEE's views. So the background must
    already be in the pixels (composited in linear light, as F12 does), not drawn under them."""
    import gpu  # here: see the module's docstring
    from gpu_extras.presets import draw_texture_2d

    texture = cache.texture_for(image)
    gpu.state.blend_set('ALPHA_PREMULT')
    engine.bind_display_space_shader(scene)
    try:
        draw_texture_2d(texture, (0, 0), width, height)
    finally:
        engine.unbind_display_space_shader()
        gpu.state.blend_set('NONE')
