"""Reading the multilayer EXR files the renders write (Blender 4.x single-part, 5.x multi-part)."""

import numpy as np
import pytest


def read_channels(path):
    """{channel name: (H, W) float32}, rows top to bottom, from every part of the file."""
    # Imported here: Blender sessions import the test modules too, and a distribution's Blender
    # (test_distribution_blender.py) has no OpenEXR.
    OpenEXR = pytest.importorskip("OpenEXR")
    channels = {}
    with OpenEXR.File(str(path), separate_channels=True) as exr:
        for part in exr.parts:
            for name, channel in part.channels.items():
                channels[name] = np.asarray(channel.pixels, dtype=np.float32)
    return channels
