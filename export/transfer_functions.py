"""A volume object's colour ramp, range and density as the core's `TransferFunction`, kept
between renders."""

import collections

import cellcast_core
import numpy as np

from . import scene_error


TABLE_SAMPLES = 256

# Transfer functions kept between renders and preview updates, keyed on what they are
# made of: the core builds a pre-integration table inside a TransferFunction on its first
# render (tens to a hundred milliseconds), so handing it a new object each time would
# rebuild the table each time. Each holds about 3 MB of table; a few cover the objects of
# a scene and the last edits of a colour ramp.
_TRANSFER_FUNCTIONS_KEPT = 8
_transfer_functions = collections.OrderedDict()


def extinction_per_world_unit(settings, mean_chord, matrix_world):
    """The core's density (extinction per world unit at full ramp opacity) of the settings.

    'RELATIVE': the density is the optical depth across the volume's mean chord (4 V / S,
    volume_data/mean_chord.py) in world units under the object's current transform, so the
    picture is the same at any object scale, and a slab or a pipe reads like a cube.
    'ABSOLUTE': it is the extinction per world unit already."""
    if settings.density_mode == "ABSOLUTE":
        return settings.density
    chord = mean_chord.length([[matrix_world[row][col] for col in range(3)] for row in range(3)])
    return settings.density / chord if chord > 0.0 else 0.0


def colour_mapping(obj, auto_range):
    """(table, (low, high)) of `obj`'s settings: its colour ramp as (TABLE_SAMPLES, 4) RGBA
    evenly spaced over the scalar range it maps (on its scale: in the logarithm of the value
    on a logarithmic one); `auto_range` is what the automatic range spans. What the render
    maps with, and what its legend shows.

    A volume without fields (`auto_range` None) is a uniform medium: every entry is the
    ramp's top one (colour and opacity: what the highest value of a field would get), so
    that the ramp still sets its colour and the density with its opacity."""
    settings = obj.cellcast
    table = settings.transfer_function_table(TABLE_SAMPLES)
    if table is None:
        raise scene_error(f"Object {obj.name!r} has lost its transfer function's colour ramp")
    if auto_range is None:
        return np.repeat(table[-1:], len(table), axis=0), (0.0, 1.0)
    low, high = auto_range if settings.use_auto_range else (settings.range_min, settings.range_max)
    if settings.scale == "LOG" and not low > 0.0:
        raise scene_error(
            f"Object {obj.name!r}: a logarithmic scale needs a positive Minimum, got {low:g}; "
            f"set one, or use the automatic range"
        )
    if not high > low:
        # A constant field (or an empty manual range) maps every value to the ramp's left end.
        high = low + max(abs(low), 1.0) * 1e-6
    return table, (low, high)


def transfer_function(obj, entry, matrix_world, mapping):
    """The core TransferFunction of `obj`'s settings, for its mesh cache entry `entry` (its
    mean chord for the relative density) seen through `matrix_world` (the object's, or its
    instance's); `mapping` is its colour_mapping.

    Equal ramps, ranges and densities give the same object, so identity tells whether the
    colour map changed."""
    settings = obj.cellcast
    table, (low, high) = mapping
    density = extinction_per_world_unit(settings, entry.mean_chord, matrix_world)
    scale = "linear" if entry.uniform else settings.scale.lower()  # a uniform medium has no values to scale
    key = (table.tobytes(), low, high, density, scale)
    tf = _transfer_functions.pop(key, None)
    if tf is None:
        tf = cellcast_core.TransferFunction(table, (low, high), density=density, scale=scale)
    _transfer_functions[key] = tf  # most recently used last
    while len(_transfer_functions) > _TRANSFER_FUNCTIONS_KEPT:
        _transfer_functions.popitem(last=False)
    return tf


def clear():
    _transfer_functions.clear()
