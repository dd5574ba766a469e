"""Drawing the viewport preview's image (the volumes' wireframe in other shadings is
volume_object/wireframe.py's).

In background mode `gpu` imports but every drawing call raises, so it is imported inside
the drawing function, never at module level. What to draw is decided in preview.py.
"""


class DrawCache:
    """The texture of the image drawn last; a new one is uploaded only for a new image."""

    def __init__(self):
        self.texture = None
        self.serial = None
        self.uploads = 0

    def texture_for(self, image):
        if image.serial != self.serial or self.texture is None:
            import gpu

            buffer = gpu.types.Buffer('FLOAT', image.width * image.height * 4, image.pixels)
            self.texture = gpu.types.GPUTexture((image.width, image.height), format='RGBA16F', data=buffer)
            self.serial = image.serial
            self.uploads += 1
        return self.texture

    def free(self):
        self.texture = None
        self.serial = None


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
