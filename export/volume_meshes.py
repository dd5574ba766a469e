"""A volume object's cells as the core's `Mesh`: its file (a sequence's frame file, or the
frame's time step of a .pvd), read and built once and kept in the mesh cache while renders
use it.

A frame shows a '#' sequence's file number (frame + Frame Offset), or the time step of that
number in a file of time steps (held at the first and the last step; frame_sequences.py).

The add-on talks to the core through its Python API only (docs/CORE_API.md).
"""

import dataclasses
import os

import bpy
import cellcast_core

from ..volume_data import ReaderError, demo_volume, finite_range, positive_range, read_volume
from ..volume_data.frame_sequences import frame_file, frame_files, is_sequence, mesh_differences, mesh_signature, time_step
from ..volume_data.readers import files_read, time_steps
from ..volume_object.volume_files import piece_folders, stored_path
from .errors import SceneError
from .mesh_cache import mesh_cache


def _absolute(obj, key):
    """The object's stored path `key` ('filepath': a '#' sequence's pattern, or 'q_filepath')
    made absolute (relative to the .blend, or to the library the path comes from), or None."""
    path, library = stored_path(obj.cellcast, key)
    return os.path.normpath(bpy.path.abspath(path, library=library)) if path else None


def source_file(obj, frame):
    """The absolute path of the object's volume file at `frame` (a sequence's frame file)."""
    pattern = _absolute(obj, "filepath")
    if pattern is None:
        raise SceneError(f"Object {obj.name!r} has no volume file; set one in its Object Data tab (Cellcast Volume)")
    return os.path.normpath(frame_file(pattern, frame + obj.cellcast.frame_offset))


def _modification_time(path, obj):
    try:
        return os.stat(path).st_mtime_ns
    except OSError:
        raise SceneError(f"Object {obj.name!r}: volume file {path} not found") from None


# The time steps of each file holding several, keyed on the file and its modification time:
# the panel and every render ask, and the file is parsed (a .pvd) or its header read to
# answer. Files of one step are answered by their name alone and not kept.
_time_steps = {}


def file_time_steps(obj, path):
    """The time steps of the object's file `path` (a .pvd's), or None for a file of one."""
    key = (path, _modification_time(path, obj))
    if key not in _time_steps:
        try:
            steps = time_steps(path)
        except ReaderError as error:
            raise SceneError(f"Object {obj.name!r}: {error}") from None
        if steps is None:
            return None
        _time_steps[key] = steps
    return _time_steps[key]


def is_frame_sequence(obj):
    """Whether the object's frames show different data: a '#' sequence, or a file of several
    time steps. False when its file is unset or missing (its render says why)."""
    if obj.cellcast.source != 'FILE':
        return False
    path = _absolute(obj, "filepath")
    if path is None:
        return False
    if is_sequence(path):
        return True
    try:
        return len(file_time_steps(obj, path) or ()) > 1
    except SceneError:
        return False


def _field_values(obj, volume):
    """The values of the object's field in `volume`; None for a volume without fields (and
    none chosen), which renders as a uniform medium."""
    settings = obj.cellcast
    fields = volume.point_fields if settings.field_association == 'POINT' else volume.cell_fields
    if not settings.field and not volume.point_fields and not volume.cell_fields:
        return None
    if not settings.field:
        raise SceneError(f"Object {obj.name!r} has no field chosen; pick one in its Object Data tab (Cellcast Volume > Field)")
    if settings.field not in fields:
        where = settings.field_association.lower()
        available = ", ".join(
            [f"{n} (point)" for n in volume.point_fields] + [f"{n} (cell)" for n in volume.cell_fields]
        ) or "none"
        raise SceneError(
            f"Object {obj.name!r}: no {where} field {settings.field!r} in {volume.source}; available: {available}"
        )
    return fields[settings.field]


def _core_mesh(obj, volume, views=None):
    """(cellcast_core.Mesh, scalars, volume) of the object's chosen field in `volume` (scalars
    None, and none in the core, for a volume without fields), culled to `views` if given."""
    scalars = _field_values(obj, volume)
    where = "point" if obj.cellcast.field_association == 'POINT' else "cell"
    field = {f"{where}_scalars": scalars} if scalars is not None else {}
    try:
        # Real structured grids collapse rows of points into flat cells; rays cross them.
        mesh = cellcast_core.Mesh(
            volume.points, volume.cells, volume.cell_types, volume.offsets, **field, flat_cells="keep", views=views,
        )
    except ValueError as error:
        raise SceneError(f"Object {obj.name!r}: cannot build the volume of {volume.source}: {error}") from None
    return mesh, scalars, volume


def solution_file(obj):
    """The absolute path of the object's PLOT3D solution file, or None."""
    return _absolute(obj, "q_filepath")


@dataclasses.dataclass(frozen=True)
class FrameRead:
    """What the object's volume at one frame is read from: `read_volume`'s arguments, which
    also key its mesh in the mesh cache."""

    path: str  # absolute: a '#' sequence's frame file, or the file
    tets: bool  # structured grids split into tetrahedra
    q_path: str | None  # a PLOT3D grid's solution file
    step: int | None  # the time step of a file holding several
    block: str | None  # a .vtm's block; None: every block merged
    base: str | None  # a CGNS file's base; None: the first
    solution: str | None  # a CGNS base's flow solution; None: the first
    piece_folders: tuple  # ((folder as named, where its pieces are), ...) of a collection or parallel file

    def volume_files(self):
        """The file and, for a collection or parallel file, the pieces this read opens (not
        the solution file): the mesh cache keys on their modification times, Pack for Render
        Farm copies them. Raises ReaderError when a collection cannot be parsed."""
        return [os.path.normpath(f) for f in files_read(self.path, self.step, self.block, self.piece_folders)]


def _frame_read(obj, path, step):
    """The FrameRead of `path` (at `step`) with the object's reader options."""
    settings = obj.cellcast
    return FrameRead(path, settings.split_tets, solution_file(obj), step, settings.block or None,
                     settings.cgns_base or None, settings.cgns_solution or None, piece_folders(settings))


def frame_read(obj, frame):
    """The FrameRead of the object's volume at scene frame `frame`."""
    path = source_file(obj, frame)
    steps = file_time_steps(obj, path) if os.path.isfile(path) else None
    return _frame_read(obj, path, time_step(frame + obj.cellcast.frame_offset, len(steps)) if steps else None)


def _read(obj, read):
    try:
        return read_volume(**dataclasses.asdict(read))
    except ReaderError as error:
        raise SceneError(f"Object {obj.name!r}: {error}") from None


# The MeshSignature of each sequence's first file, keyed on its FrameRead and files: every
# other frame's file is checked against it, so the first is read once while it does not
# change (a signature is a count and names: kept without bound).
_first_frames = {}


def _check_sequence_frame(obj, frame, read, volume):
    """Refuse a '#' sequence's frame file that is not a frame of the first file's mesh (other
    cells or fields: a file that only shares the name), naming the frame, the file and what
    differs. A first file that cannot be read is its own frame's error, not this one's."""
    pattern = _absolute(obj, "filepath")
    files = frame_files(pattern) if is_sequence(pattern) else []
    first = os.path.normpath(files[0][1]) if files else read.path
    if first == read.path:
        return
    first_read = dataclasses.replace(read, path=first)
    key = (first_read, _files_key(obj, first_read))
    if key not in _first_frames:
        try:
            _first_frames[key] = mesh_signature(_read(obj, first_read))
        except SceneError:
            return
    differences = mesh_differences(_first_frames[key], volume)
    if differences:
        raise SceneError(f"Object {obj.name!r}: frame {frame}'s file {read.path} differs from the sequence's "
                         f"first file {os.path.basename(first)}: {'; '.join(differences)}")


def read_object_volume(obj, frame):
    """The VolumeData of the object's file at `frame`; a reader's error names the object, and
    so does a sequence's frame file that is not of the first file's mesh."""
    read = frame_read(obj, frame)
    volume = _read(obj, read)
    _check_sequence_frame(obj, frame, read, volume)
    return volume


def _files_key(obj, read):
    """(file, modification time) of each file `read` opens; the first must exist, a missing
    piece of a collection is left to the read to report (it names the collection)."""
    _modification_time(read.path, obj)
    try:
        files = read.volume_files()
    except ReaderError:
        files = [read.path]  # the read itself says what is wrong with the collection
    files += [read.q_path] if read.q_path else []
    return tuple((path, os.stat(path).st_mtime_ns if os.path.exists(path) else None) for path in files)


def _mesh_key(obj, frame):
    """What the object's core mesh at `frame` is made of: its mesh cache key."""
    settings = obj.cellcast
    association = (settings.field, settings.field_association)
    if settings.source == 'DEMO':
        return ('DEMO', settings.demo_resolution, *association)
    read = frame_read(obj, frame)
    return ('FILE', read, _files_key(obj, read), *association)


def _volume(obj, frame):
    settings = obj.cellcast
    return demo_volume(settings.demo_resolution) if settings.source == 'DEMO' else read_object_volume(obj, frame)


def cached_mesh(obj, frame, culling=None):
    """The object's core mesh for `frame` from the mesh cache, built on a miss: the whole
    mesh, or with a `views.Culling` the cells its views reach. A whole mesh already built
    (the viewport's) serves a culled render as it is; a cull that kept every cell is cached
    as the whole mesh, so a render from another view reuses it."""
    key = _mesh_key(obj, frame)
    if culling is None or mesh_cache.peek(key) is not None:
        return mesh_cache.get(key, lambda: _core_mesh(obj, _volume(obj, frame)))
    entry = mesh_cache.get((key, culling.key), lambda: _core_mesh(obj, _volume(obj, frame), culling.views))
    info = entry.mesh.info()
    if info["cells"] == info["cells_given"]:
        mesh_cache.share(key, entry)
    return entry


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


def sequence_reads(obj):
    """The FrameRead of every member of the object's sequence: each frame file on disk of a
    '#' sequence, or each time step of its file; [] for a single volume."""
    path = _absolute(obj, "filepath")
    if is_sequence(path):
        return [_frame_read(obj, file, None) for _, file in frame_files(path)]
    steps = file_time_steps(obj, path) if os.path.isfile(path) else None
    return [_frame_read(obj, path, step) for step in range(len(steps or ()))]


def sequence_range(obj, frame_ranges):
    """((finite (min, max), positive (min, max) or None), warnings) of the object's field over
    every member of its sequence (frame files, or time steps).

    A member that cannot be read (or lacks the field) is left out of the range and named
    in a warning: it fails when its own frame renders, and the other frames still render
    (`frame_ranges` are this frame's own, in case none can be read)."""
    settings = obj.cellcast
    reads = sequence_reads(obj)
    files = tuple(_files_key(obj, read) for read in reads)
    key = (tuple(reads), files, settings.field, settings.field_association)
    if key not in _sequence_ranges:
        ranges, warnings = [], []
        for read in reads:
            try:
                values = _field_values(obj, _read(obj, read))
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
    if settings.range_scope == 'SEQUENCE' and is_frame_sequence(obj):
        (finite, positive), warnings = sequence_range(obj, (finite, positive))
    if settings.scale != 'LOG':
        return finite, warnings
    if positive is None:
        raise SceneError(f"Object {obj.name!r}: field {settings.field!r} has no positive value to map on a "
                         f"logarithmic scale; choose the linear scale or another field")
    return positive, warnings
