"""A volume object's cells as the core's `Mesh`: its file (a sequence's frame file), read and
built once and kept in the mesh cache while renders use it.

The add-on talks to the core through its Python API only (docs/CORE_API.md).
"""

import os
import re

import bpy
import cellcast_core

from ..volume_data import ReaderError, demo_volume, finite_range, read_volume
from .errors import SceneError
from .mesh_cache import mesh_cache

# The last run of '#' in a file name is the frame number, zero-padded to the run's length.
_FRAME_PLACEHOLDER = re.compile(r"#+(?=[^#]*$)")


def source_file(obj, frame):
    """The absolute path of the object's volume file at `frame` (a sequence's frame file)."""
    settings = obj.cellcast
    if not settings.filepath:
        raise SceneError(f"Object {obj.name!r} has no volume file; set one in its Cellcast Volume panel")
    path = bpy.path.abspath(settings.filepath, library=obj.original.library)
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


def cached_mesh(obj, frame):
    """The object's core mesh for `frame` from the mesh cache, built on a miss."""
    settings = obj.cellcast
    association = (settings.field, settings.field_association)
    if settings.source == 'DEMO':
        key = ('DEMO', settings.demo_resolution, *association)
        return mesh_cache.get(key, lambda: _core_mesh(obj, demo_volume(settings.demo_resolution)))
    path, q_path = volume_files(obj, frame)
    key = (
        'FILE', path, _modification_time(path, obj),
        q_path, q_path and _modification_time(q_path, obj),
        settings.split_tets, *association,
    )
    return mesh_cache.get(key, lambda: _core_mesh(obj, read_object_volume(obj, frame)))


def _sequence_files(obj):
    """The files of the object's frame sequence that are on disk, in number order (one file
    for a volume that is no sequence)."""
    pattern = bpy.path.abspath(obj.cellcast.filepath, library=obj.original.library)
    directory, name = os.path.split(pattern)
    match = _FRAME_PLACEHOLDER.search(name)
    if not match:
        return [os.path.normpath(pattern)]
    numbered = re.compile(re.escape(name[:match.start()]) + r"(\d{%d,})" % len(match.group())
                          + re.escape(name[match.end():]) + "$")
    found = sorted((int(m.group(1)), m.group(0)) for m in map(numbered.match, os.listdir(directory or ".")) if m)
    return [os.path.normpath(os.path.join(directory, file)) for _, file in found]


# The field's range over a whole frame sequence, keyed on the files (and their modification
# times), the field and the reader's options: reading every frame is slow, and the range
# stays the same while none of them changes.
_sequence_ranges = {}


def sequence_range(obj, frame_range):
    """((min, max), warnings) of the object's field over every frame file of its sequence.

    A frame file that cannot be read (or lacks the field) is left out of the range and named
    in a warning: it fails when its own frame renders, and the other frames still render
    (`frame_range` is this frame's own, in case no file can be read)."""
    settings = obj.cellcast
    files = tuple((path, _modification_time(path, obj)) for path in _sequence_files(obj))
    q_path = solution_file(obj)
    key = (files, settings.field, settings.field_association, settings.split_tets, q_path)
    if key not in _sequence_ranges:
        ranges, warnings = [], []
        for path, _ in files:
            try:
                ranges.append(finite_range(_field_values(obj, _read(obj, path, q_path))))
            except SceneError as error:
                warnings.append(f"{error}; the sequence's automatic range leaves this frame out")
        _sequence_ranges[key] = (ranges, tuple(warnings))
    ranges, warnings = _sequence_ranges[key]
    ranges = ranges or [frame_range]
    return (min(low for low, _ in ranges), max(high for _, high in ranges)), warnings


def automatic_range(obj, entry):
    """((min, max), warnings): the range the automatic setting maps to the ramp's ends, the
    whole sequence's (the default: a field twice as strong in one frame shows brighter there)
    or this frame's."""
    settings = obj.cellcast
    if settings.source == 'FILE' and settings.range_scope == 'SEQUENCE' and _FRAME_PLACEHOLDER.search(
            os.path.basename(settings.filepath)):
        return sequence_range(obj, entry.scalar_range)
    return entry.scalar_range, ()
