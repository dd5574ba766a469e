"""A volume object's files and frames: which file (a '#' sequence's frame file, or the
frame's time step of a .pvd) and reader options its volume at a frame is read from
(`FrameRead`), and that volume read; the operators, the panels and the render's meshes
(export/volume_meshes.py) all ask here.

A frame shows a '#' sequence's file number (frame + Frame Offset), or the time step of that
number in a file of time steps (held at the first and the last step), or, with frames per
time unit, the step of that frame's time (frame_sequences.py).
"""

import dataclasses
import os

import bpy

from ..messages import SceneError
from ..volume_data import ReaderError, demo_volume, read_volume
from ..volume_data.frame_sequences import (
    frame_file,
    frame_files,
    is_sequence,
    mesh_differences,
    mesh_signature,
    time_step,
    timed_step,
)
from ..volume_data.readers import files_read, time_steps
from .volume_files import piece_folders, stored_path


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
    if obj.cellcast.source != "FILE":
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
    return FrameRead(
        path,
        settings.split_tets,
        solution_file(obj),
        step,
        settings.block or None,
        settings.cgns_base or None,
        settings.cgns_solution or None,
        piece_folders(settings),
    )


def frame_step(obj, frame, steps):
    """The time step scene frame `frame` shows of the object's file of time `steps`: one step a
    frame, or by their time values at the object's frames per time unit."""
    number, per_unit = frame + obj.cellcast.frame_offset, obj.cellcast.frames_per_time_unit
    return timed_step(number, steps, per_unit) if per_unit > 0.0 else time_step(number, len(steps))


def frame_time(obj, frame):
    """The time value of the step scene frame `frame` shows of the object's file of time steps,
    or None (a '#' sequence's files, or a single volume, have none)."""
    if obj.cellcast.source != "FILE" or is_sequence(_absolute(obj, "filepath") or ""):
        return None
    path = source_file(obj, frame)
    steps = file_time_steps(obj, path) if os.path.isfile(path) else None
    return steps[frame_step(obj, frame, steps)] if steps else None


def frame_read(obj, frame):
    """The FrameRead of the object's volume at scene frame `frame`."""
    path = source_file(obj, frame)
    steps = file_time_steps(obj, path) if os.path.isfile(path) else None
    return _frame_read(obj, path, frame_step(obj, frame, steps) if steps else None)


def read_frame(obj, read, views=None):
    """The VolumeData `read` (a FrameRead of `obj`) reads, culled to `views` (read_volume's);
    a reader's error names the object."""
    try:
        return read_volume(**dataclasses.asdict(read), views=views)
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
    key = (first_read, files_key(obj, first_read))
    if key not in _first_frames:
        try:
            _first_frames[key] = mesh_signature(read_frame(obj, first_read))
        except SceneError:
            return
    differences = mesh_differences(_first_frames[key], volume)
    if differences:
        raise SceneError(
            f"Object {obj.name!r}: frame {frame}'s file {read.path} differs from the sequence's "
            f"first file {os.path.basename(first)}: {'; '.join(differences)}"
        )


def read_object_volume(obj, frame, views=None):
    """The VolumeData of the object's file at `frame`, culled to `views` (not for a frame
    sequence: its frames are checked against the first file's whole mesh); a reader's error
    names the object, and so does a sequence's frame file that is not of the first file's mesh."""
    read = frame_read(obj, frame)
    volume = read_frame(obj, read, views)
    _check_sequence_frame(obj, frame, read, volume)
    return volume


def files_key(obj, read):
    """(file, modification time) of each file `read` opens; the first must exist, a missing
    piece of a collection is left to the read to report (it names the collection)."""
    _modification_time(read.path, obj)
    try:
        files = read.volume_files()
    except ReaderError:
        files = [read.path]  # the read itself says what is wrong with the collection
    files += [read.q_path] if read.q_path else []
    return tuple((path, os.stat(path).st_mtime_ns if os.path.exists(path) else None) for path in files)


def sequence_reads(obj):
    """The FrameRead of every member of the object's sequence: each frame file on disk of a
    '#' sequence, or each time step of its file; [] for a single volume."""
    path = _absolute(obj, "filepath")
    if is_sequence(path):
        return [_frame_read(obj, file, None) for _, file in frame_files(path)]
    steps = file_time_steps(obj, path) if os.path.isfile(path) else None
    return [_frame_read(obj, path, step) for step in range(len(steps or ()))]


def object_volume(obj, frame, views=None):
    """The VolumeData of the object at `frame`: its file's (culled to `views` as it is read,
    read_object_volume's), or the generated demo volume."""
    settings = obj.cellcast
    return demo_volume(settings.demo_resolution) if settings.source == "DEMO" else read_object_volume(obj, frame, views)
