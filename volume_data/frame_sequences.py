"""Frame sequences: one volume file per frame, named by a pattern whose last run of '#' is
the frame number, zero-padded to the run's length (`flow_####.vtu`: flow_0001.vtu...); or
one file holding several time steps (a .pvd, an Exodus file), one step per frame.

One rule, for the import (which turns a numbered file into a pattern), the render (which
names the frame's file) and the automatic range over the whole sequence (which lists the
files on disk): a file belongs to a pattern exactly when `frame_file` would name it. For a
file of time steps, `time_step` is the one rule from a frame's number to its step.

A numbered file is one file unless the user asks for a sequence; the import asks by default
only when the file is one of a run of the same mesh (`is_run_of_one_mesh`: a neighbouring
number's file has the same cells and fields, `mesh_differences`), so that `case_Re2000.vtk`
beside `case_Re1000.vtk` stays itself. The render reports a frame's file that differs from
the sequence's first (`mesh_differences` again).
"""

from __future__ import annotations

import collections
import os
import re

from .volume import ReaderError

# The last run of '#' in a file name.
_PLACEHOLDER = re.compile(r"#+(?=[^#]*$)")
# name_0012.vtu -> ("name_", "0012", ".vtu")
_NUMBERED_NAME = re.compile(r"^(.*?)(\d+)(\.[^.]+)$")


def is_sequence(pattern) -> bool:
    return _PLACEHOLDER.search(os.path.basename(pattern)) is not None


def frame_file(pattern, number: int) -> str:
    """The file of frame `number` of `pattern` (the pattern itself when it has no '#')."""
    directory, name = os.path.split(pattern)
    match = _PLACEHOLDER.search(name)
    if not match:
        return pattern
    return os.path.join(directory, name[: match.start()] + str(number).zfill(len(match.group())) + name[match.end() :])


def frame_files(pattern) -> list[tuple[int, str]]:
    """[(number, path)] of the pattern's files on disk, in number order."""
    directory, name = os.path.split(pattern)
    match = _PLACEHOLDER.search(name)
    if not match:
        return []
    numbered = re.compile(re.escape(name[: match.start()]) + r"(\d+)" + re.escape(name[match.end() :]) + "$")
    found = []
    for file in os.listdir(directory or "."):
        m = numbered.match(file)
        if m and frame_file(name, int(m.group(1))) == file:
            found.append((int(m.group(1)), os.path.join(directory, file)))
    return sorted(found)


def frame_sequence(path):
    """(pattern with '#' for the number, first file number) when `path` is one file of a
    numbered series (another file of the pattern it makes is on disk), else None."""
    directory, name = os.path.split(path)
    match = _NUMBERED_NAME.match(name)
    if not match:
        return None
    prefix, digits, suffix = match.groups()
    pattern = os.path.join(directory, prefix + "#" * len(digits) + suffix)
    files = frame_files(pattern)
    if len(files) < 2:
        return None
    return pattern, files[0][0]


# What makes files frames of one mesh, kept of a frame without its arrays.
MeshSignature = collections.namedtuple("MeshSignature", "n_cells point_fields cell_fields")


def mesh_signature(volume) -> MeshSignature:
    return MeshSignature(volume.n_cells, tuple(volume.point_fields), tuple(volume.cell_fields))


def mesh_differences(first, other) -> list[str]:
    """What differs between two frames of one sequence (VolumeData or their MeshSignature):
    the cell count and the point and cell field names ([] when they are one mesh's frames)."""
    differences = []
    if first.n_cells != other.n_cells:
        differences.append(f"{other.n_cells:,} cells, not {first.n_cells:,}")
    for kind in ("point", "cell"):
        names, others = list(getattr(first, f"{kind}_fields")), list(getattr(other, f"{kind}_fields"))
        if sorted(names) != sorted(others):
            differences.append(f"{kind} fields {', '.join(others) or 'none'}, not {', '.join(names) or 'none'}")
    return differences


def is_run_of_one_mesh(path, volume, read) -> bool:
    """Whether `path` (read as `volume`) is one of a run of frames of one mesh: the file of
    the next number (else of the previous one) is there and `read(file)` gives the same
    cells and fields. One neighbour is read, nothing more; one that cannot be read is no run."""
    sequence = frame_sequence(path)
    if sequence is None:
        return False
    number = int(_NUMBERED_NAME.match(os.path.basename(path)).group(2))
    for neighbour in (frame_file(sequence[0], number + 1), frame_file(sequence[0], number - 1)):
        if os.path.isfile(neighbour):
            try:
                return not mesh_differences(volume, read(neighbour))
            except ReaderError:  # a neighbour that cannot be read is no frame of this mesh
                return False
    return False


def time_step(number: int, count: int) -> int:
    """The time step (0 to count - 1) frame `number` of a file of `count` steps shows: step
    `number`, the first before it and the last after the steps end, as a viewer holds the
    ends of a time series (a scene longer than the simulation keeps its last state)."""
    return min(max(number, 0), count - 1)


def timed_step(number: int, times, frames_per_unit: float) -> int:
    """The time step frame `number` (0 at the first step) shows when the steps lie by their
    time values, `frames_per_unit` frames per unit of time: the last step at or before the
    frame's time, times[0] + number / frames_per_unit (held at the ends, as time_step)."""
    at = times[0] + number / frames_per_unit
    tolerance = 1e-9 * max(abs(times[-1] - times[0]), 1.0)  # a frame on a step's time shows that step
    return max(0, sum(1 for t in times if t <= at + tolerance) - 1)


def step_frames(times, frames_per_unit: float) -> int:
    """How many frames a time series spans from its first step to its last: one per step, or
    by their time values at `frames_per_unit` frames per unit of time (0: one per step)."""
    if not frames_per_unit > 0.0:
        return len(times)
    return round((times[-1] - times[0]) * frames_per_unit) + 1
