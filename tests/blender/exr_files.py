"""Reading the multilayer EXR files the renders write (Blender 4.x single-part, 5.x multi-part)."""

import numpy as np

OpenEXR = __import__("pytest").importorskip("OpenEXR")


def read_channels(path):
    """{channel name: (H, W) float32}, rows top to bottom, from every part of the file."""
    channels = {}
    with OpenEXR.File(str(path), separate_channels=True) as exr:
        for part in exr.parts:
            for name, channel in part.channels.items():
                channels[name] = np.asarray(channel.pixels, dtype=np.float32)
    return channels
