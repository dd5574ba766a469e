"""A volume object's cells as the core's `Mesh`: its file (a sequence's frame file), read and
built once and kept in the mesh cache while renders use it.

The add-on talks to the core through its Python API only (docs/CORE_API.md).
"""

import os

import bpy
import cellcast_core

from ..volume_data import ReaderError, demo_volume, finite_range, positive_range, read_volume
from ..volume_data.frame_sequences import frame_file, frame_files, is_sequence
from .errors import SceneError
from .mesh_cache import mesh_cache

def source_file(obj, frame):
    """The absolute path of the object's volume file at `frame` (a sequence's frame file)."""
    settings = obj.cellcast
    if not settings.filepath:
        raise SceneError(f"Object {obj.name!r} has no volume file; set one in its Cellcast Volume panel")
    pattern = bpy.path.abspath(settings.filepath, library=obj.original.library)
    return os.path.normpath(frame_file(pattern, frame + settings.frame_offset))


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
    """(cellcast_core.Mesh, scalars, points) of the object's chosen field in `volume`."""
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
    return mesh, scalars, volume.points


def solution_file(obj):
    """The absolute path of the object's PLOT3D solution file, or None."""
    settings = obj.cellcast
    if not settings.q_filepath:
        return None
    return os.path.normpath(bpy.path.abspath(settings.q_filepath, library=obj.original.library))


def volume_files(obj, frame):
    """(path, PLOT3D solution path or None) of the object's volume at `frame`, absolute."""
    return source_file(obj, frame), solution_file(obj)


def _read(obj, path, q_path):
    try:
        return read_volume(path, tets=obj.cellcast.split_tets, q_path=q_path)
    except ReaderError as error:
        raise SceneError(f"Object {obj.name!r}: {error}") from None


def read_object_volume(obj, frame):
    """The VolumeData of the object's file at `frame`; a reader's error names the object."""
    return _read(obj, *volume_files(obj, frame))


def _mesh_key(obj, frame):
    """What the object's core mesh at `frame` is made of: its mesh cache key."""
    settings = obj.cellcast
    association = (settings.field, settings.field_association)
    if settings.source == 'DEMO':
        return ('DEMO', settings.demo_resolution, *association)
    path, q_path = volume_files(obj, frame)
    return (
        'FILE', path, _modification_time(path, obj),
        q_path, q_path and _modification_time(q_path, obj),
        settings.split_tets, *association,
    )


def _volume(obj, frame):
    settings = obj.cellcast
    return demo_volume(settings.demo_resolution) if settings.source == 'DEMO' else read_object_volume(obj, frame)


def cached_mesh(obj, frame):
    """The object's core mesh for `frame` from the mesh cache, built on a miss."""
    return mesh_cache.get(_mesh_key(obj, frame), lambda: _core_mesh(obj, _volume(obj, frame)))


def loaded_mesh(obj, frame):
    """The object's core mesh for `frame` if the mesh cache holds it, else None (also when its
    file is missing): nothing is read or built."""
    try:
        return mesh_cache.peek(_mesh_key(obj, frame))
    except SceneError:
        return None


# The field's range over a whole frame sequence, keyed on the files (and their modification
# times), the field and the reader's options: reading every frame is slow, and the range
# stays the same while none of them changes.
_sequence_ranges = {}


def _union(ranges):
    ranges = [r for r in ranges if r is not None]
    return (min(low for low, _ in ranges), max(high for _, high in ranges)) if ranges else None


def sequence_range(obj, frame_ranges):
    """((finite (min, max), positive (min, max) or None), warnings) of the object's field over
    every frame file of its sequence.

    A frame file that cannot be read (or lacks the field) is left out of the range and named
    in a warning: it fails when its own frame renders, and the other frames still render
    (`frame_ranges` are this frame's own, in case no file can be read)."""
    settings = obj.cellcast
    pattern = bpy.path.abspath(settings.filepath, library=obj.original.library)
    files = tuple((path, _modification_time(path, obj)) for _, path in frame_files(os.path.normpath(pattern)))
    q_path = solution_file(obj)
    key = (files, settings.field, settings.field_association, settings.split_tets, q_path)
    if key not in _sequence_ranges:
        ranges, warnings = [], []
        for path, _ in files:
            try:
                values = _field_values(obj, _read(obj, path, q_path))
                ranges.append((finite_range(values), positive_range(values)))
            except SceneError as error:
                warnings.append(f"{error}; the sequence's automatic range leaves this frame out")
        _sequence_ranges[key] = (ranges, tuple(warnings))
    ranges, warnings = _sequence_ranges[key]
    ranges = ranges or [frame_ranges]
    return (_union(r[0] for r in ranges), _union(r[1] for r in ranges)), warnings


def automatic_range(obj, entry):
    """((min, max), warnings): the range the automatic setting maps to the ramp's ends, the
    whole sequence's (the default: a field twice as strong in one frame shows brighter there)
    or this frame's; on a logarithmic scale, that of the positive values."""
    settings = obj.cellcast
    (finite, positive), warnings = (entry.scalar_range, entry.positive_range), ()
    if settings.source == 'FILE' and settings.range_scope == 'SEQUENCE' and is_sequence(settings.filepath):
        (finite, positive), warnings = sequence_range(obj, (finite, positive))
    if settings.scale != 'LOG':
        return finite, warnings
    if positive is None:
        raise SceneError(f"Object {obj.name!r}: field {settings.field!r} has no positive value to map on a "
                         f"logarithmic scale; choose the linear scale or another field")
    return positive, warnings
