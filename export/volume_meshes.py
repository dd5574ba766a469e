"""A volume object's cells as the core's `Mesh`: its volume at a frame (read by
volume_object/frame_reads.py) with the chosen field, built once and kept in the mesh cache
while renders use it, and the field's automatic range over its frames.

The add-on talks to the core through its Python API only (docs/CORE_API.md).
"""

import cellcast_core

from ..messages import SceneError
from ..volume_data import finite_range, positive_range
from ..volume_object.frame_reads import (
    files_key,
    frame_read,
    is_frame_sequence,
    object_volume,
    read_frame,
    sequence_reads,
)
from .mesh_cache import mesh_cache


def _field_values(obj, volume):
    """The values of the object's field in `volume`; None for a volume without fields (and
    none chosen), which renders as a uniform medium."""
    settings = obj.cellcast
    fields = volume.point_fields if settings.field_association == "POINT" else volume.cell_fields
    if not settings.field and not volume.point_fields and not volume.cell_fields:
        return None
    if not settings.field:
        raise SceneError(
            f"Object {obj.name!r} has no field chosen; pick one in its Object Data tab (Cellcast Volume > Field)"
        )
    if settings.field not in fields:
        where = settings.field_association.lower()
        available = (
            ", ".join([f"{n} (point)" for n in volume.point_fields] + [f"{n} (cell)" for n in volume.cell_fields])
            or "none"
        )
        raise SceneError(
            f"Object {obj.name!r}: no {where} field {settings.field!r} in {volume.source}; available: {available}"
        )
    return fields[settings.field]


def _core_mesh(obj, volume, views=None):
    """(cellcast_core.Mesh, scalars, volume) of the object's chosen field in `volume` (scalars
    None, and none in the core, for a volume without fields), culled to `views` if given."""
    scalars = _field_values(obj, volume)
    where = "point" if obj.cellcast.field_association == "POINT" else "cell"
    field = {f"{where}_scalars": scalars} if scalars is not None else {}
    try:
        # Real structured grids collapse rows of points into flat cells; rays cross them.
        mesh = cellcast_core.Mesh(
            volume.points,
            volume.cells,
            volume.cell_types,
            volume.offsets,
            **field,
            flat_cells="keep",
            views=views,
            whole=volume.whole,
        )
    except ValueError as error:
        raise SceneError(f"Object {obj.name!r}: cannot build the volume of {volume.source}: {error}") from None
    return mesh, scalars, volume


def _mesh_key(obj, frame):
    """What the object's core mesh at `frame` is made of: its mesh cache key."""
    settings = obj.cellcast
    association = (settings.field, settings.field_association)
    if settings.source == "DEMO":
        return ("DEMO", settings.demo_resolution, *association)
    read = frame_read(obj, frame)
    return ("FILE", read, files_key(obj, read), *association)


def reads_culled(obj):
    """Whether a culled render reads the object's file culled too (the core's VTK readers drop
    the cells out of view as they read: read_vtk_file): only where nothing the render uses
    needs the whole file: the relative density's mean chord and the automatic range are the
    whole volume's, and a frame sequence's frames are checked against its first file's mesh."""
    settings = obj.cellcast
    return (
        settings.source == "FILE"
        and settings.density_mode == "ABSOLUTE"
        and not (settings.use_auto_range and settings.field)
        and not is_frame_sequence(obj)
    )


def cached_mesh(obj, frame, culling=None):
    """The object's core mesh for `frame` from the mesh cache, built on a miss: the whole
    mesh, or with a `views.Culling` the cells its views reach, its file read culled where
    `reads_culled`. A whole mesh already built (the viewport's) serves a culled render as it
    is; a cull of the whole file that kept every cell is cached as the whole mesh, so a render
    from another view reuses it. A culled read is kept under its views and as read culled:
    another view, or settings that need the whole file, build their own."""
    key = _mesh_key(obj, frame)
    if culling is None or mesh_cache.peek(key) is not None:
        return mesh_cache.get(key, lambda: _core_mesh(obj, object_volume(obj, frame)))
    read_views = culling.views if reads_culled(obj) else None
    entry = mesh_cache.get(
        (key, culling.key, read_views is not None),
        lambda: _core_mesh(obj, object_volume(obj, frame, read_views), culling.views),
        failure_key=key,
    )
    info = entry.mesh.info()
    if read_views is None and info["cells"] == info["cells_given"]:
        mesh_cache.share(key, entry)
    return entry


def loaded_mesh(obj, frame):
    """The object's core mesh for `frame` if the mesh cache holds it, else None (also when its
    file is missing): nothing is read or built."""
    try:
        return mesh_cache.peek(_mesh_key(obj, frame))
    except SceneError:
        return None


def build_failure(obj, frame):
    """Why the last render could not build the object's mesh for `frame` (its message), or
    None: nothing is read or built."""
    try:
        return mesh_cache.failure(_mesh_key(obj, frame))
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
    every member of its sequence (frame files, or time steps).

    A member that cannot be read (or lacks the field) is left out of the range and named
    in a warning: it fails when its own frame renders, and the other frames still render
    (`frame_ranges` are this frame's own, in case none can be read)."""
    settings = obj.cellcast
    reads = sequence_reads(obj)
    files = tuple(files_key(obj, read) for read in reads)
    key = (tuple(reads), files, settings.field, settings.field_association)
    if key not in _sequence_ranges:
        ranges, warnings = [], []
        for read in reads:
            try:
                values = _field_values(obj, read_frame(obj, read))
                if values is not None:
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
    or this frame's; on a logarithmic scale, that of the positive values. None for a mesh
    without fields (a uniform medium)."""
    settings = obj.cellcast
    if entry.uniform:
        return None, ()  # no field: nothing to map
    (finite, positive), warnings = (entry.scalar_range, entry.positive_range), ()
    if settings.range_scope == "SEQUENCE" and is_frame_sequence(obj):
        (finite, positive), warnings = sequence_range(obj, (finite, positive))
    if settings.scale != "LOG":
        return finite, warnings
    if positive is None:
        raise SceneError(
            f"Object {obj.name!r}: field {settings.field!r} has no positive value to map on a "
            f"logarithmic scale; choose the linear scale or another field"
        )
    return positive, warnings
