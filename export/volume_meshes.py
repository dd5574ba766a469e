"""Scene to core: each visible volume object of a render as a core mesh and transfer function.

The add-on talks to the core through its Python API only (docs/CORE_API.md).
"""

import collections
import dataclasses
import os
import re

import bpy
import cellcast_core

from ..volume_data import ReaderError, demo_volume, read_volume
from .errors import SceneError
from .mesh_cache import mesh_cache

# The last run of '#' in a file name is the frame number, zero-padded to the run's length.
_FRAME_PLACEHOLDER = re.compile(r"#+(?=[^#]*$)")

TABLE_SAMPLES = 256

# Transfer functions kept between renders and preview updates, keyed on what they are
# made of: the core builds a pre-integration table inside a TransferFunction on its first
# render (a fraction of a second to seconds), so handing it a new object each time would
# rebuild the table each time. Each holds about 3 MB of table; a few cover the objects of
# a scene and the last edits of a colour ramp.
_TRANSFER_FUNCTIONS_KEPT = 8
_transfer_functions = collections.OrderedDict()


@dataclasses.dataclass
class Volume:
    """One volume object ready to render."""

    name: str
    matrix_world: object  # mathutils.Matrix of the object (or instance) in the world
    mesh: object  # cellcast_core.Mesh
    transfer_function: object  # cellcast_core.TransferFunction


def visible_volume_objects(depsgraph):
    """[(object, matrix_world)] of the volume objects this render shows; instances included.

    The render depsgraph holds only what is visible for rendering, so hidden objects
    (hide_render, excluded collections) never get here and their files are never read.
    """
    found = []
    for instance in depsgraph.object_instances:
        obj = instance.object.original
        if instance.show_self and obj.type == 'MESH' and obj.cellcast.is_volume:
            found.append((obj, instance.matrix_world.copy()))
    return found


def source_file(obj, frame):
    """The absolute path of the object's volume file at `frame` (a sequence's frame file)."""
    settings = obj.cellcast
    if not settings.filepath:
        raise SceneError(f"Object {obj.name!r} has no volume file; set one in its Cellcast Volume panel")
    path = bpy.path.abspath(settings.filepath, library=obj.library)
    name = os.path.basename(path)
    match = _FRAME_PLACEHOLDER.search(name)
    if match:
        number = str(frame + settings.frame_offset).zfill(len(match.group()))
        name = name[:match.start()] + number + name[match.end():]
        path = os.path.join(os.path.dirname(path), name)
    return os.path.normpath(path)


def _modification_time(path, obj):
    try:
        return os.stat(path).st_mtime_ns
    except OSError:
        raise SceneError(f"Object {obj.name!r}: volume file {path} not found") from None


def _field_values(obj, volume):
    settings = obj.cellcast
    fields = volume.point_fields if settings.field_association == 'POINT' else volume.cell_fields
    if not settings.field:
        raise SceneError(f"Object {obj.name!r} has no field chosen; pick one in its Cellcast Volume panel")
    if settings.field not in fields:
        where = settings.field_association.lower()
        available = ", ".join(
            [f"{n} (point)" for n in volume.point_fields] + [f"{n} (cell)" for n in volume.cell_fields]
        ) or "none"
        raise SceneError(
            f"Object {obj.name!r}: no {where} field {settings.field!r} in {volume.source}; available: {available}"
        )
    return fields[settings.field]


def _core_mesh(obj, volume):
    """(cellcast_core.Mesh, scalars) of the object's chosen field in `volume`."""
    scalars = _field_values(obj, volume)
    where = "point" if obj.cellcast.field_association == 'POINT' else "cell"
    try:
        # Real structured grids collapse rows of points into flat cells; rays cross them.
        mesh = cellcast_core.Mesh(
            volume.points, volume.cells, volume.cell_types, volume.offsets, **{f"{where}_scalars": scalars},
            flat_cells="keep",
        )
    except ValueError as error:
        raise SceneError(f"Object {obj.name!r}: cannot build the volume of {volume.source}: {error}") from None
    return mesh, scalars


def _read(obj, path, q_path):
    try:
        return read_volume(path, tets=obj.cellcast.split_tets, q_path=q_path)
    except ReaderError as error:
        raise SceneError(f"Object {obj.name!r}: {error}") from None


def cached_mesh(obj, frame):
    """The object's core mesh for `frame` from the mesh cache, built on a miss."""
    settings = obj.cellcast
    association = (settings.field, settings.field_association)
    if settings.source == 'DEMO':
        key = ('DEMO', settings.demo_resolution, *association)
        return mesh_cache.get(key, lambda: _core_mesh(obj, demo_volume(settings.demo_resolution)))
    path = source_file(obj, frame)
    q_path = bpy.path.abspath(settings.q_filepath, library=obj.library) if settings.q_filepath else None
    key = (
        'FILE', path, _modification_time(path, obj),
        q_path, q_path and _modification_time(q_path, obj),
        settings.split_tets, *association,
    )
    return mesh_cache.get(key, lambda: _core_mesh(obj, _read(obj, path, q_path)))


def transfer_function(obj, auto_range):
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


def scene_volumes(depsgraph):
    """[Volume] for every visible volume object of the render, meshes from the cache."""
    frame = depsgraph.scene.frame_current
    volumes = []
    for obj, matrix_world in visible_volume_objects(depsgraph):
        entry = cached_mesh(obj, frame)
        volumes.append(Volume(obj.name, matrix_world, entry.mesh, transfer_function(obj, entry.scalar_range)))
    return volumes
