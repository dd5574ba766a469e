"""A volume object's colour ramp, range and density as the core's `TransferFunction`, kept
between renders."""

import collections

import cellcast_core

from .errors import SceneError

TABLE_SAMPLES = 256

# Transfer functions kept between renders and preview updates, keyed on what they are
# made of: the core builds a pre-integration table inside a TransferFunction on its first
# render (a fraction of a second to seconds), so handing it a new object each time would
# rebuild the table each time. Each holds about 3 MB of table; a few cover the objects of
# a scene and the last edits of a colour ramp.
_TRANSFER_FUNCTIONS_KEPT = 8
_transfer_functions = collections.OrderedDict()


def transfer_function(obj, auto_range):
    """The core TransferFunction of `obj`'s settings; `auto_range` is its field's (min, max).

    Equal ramps, ranges and densities give the same object, so identity tells whether the
    colour map changed."""
    settings = obj.cellcast
    table = settings.transfer_function_table(TABLE_SAMPLES)
    if table is None:
        raise SceneError(f"Object {obj.name!r} has lost its transfer function's colour ramp")
    low, high = auto_range if settings.use_auto_range else (settings.range_min, settings.range_max)
    if not high > low:
        # A constant field (or an empty manual range) maps every value to the ramp's left end.
        high = low + max(abs(low), 1.0) * 1e-6
    key = (table.tobytes(), low, high, settings.density)
    tf = _transfer_functions.pop(key, None)
    if tf is None:
        tf = cellcast_core.TransferFunction(table, (low, high), density=settings.density)
    _transfer_functions[key] = tf  # most recently used last
    while len(_transfer_functions) > _TRANSFER_FUNCTIONS_KEPT:
        _transfer_functions.popitem(last=False)
    return tf


def clear():
    _transfer_functions.clear()
