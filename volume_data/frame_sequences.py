"""Frame sequences: one volume file per frame, named by a pattern whose last run of '#' is
the frame number, zero-padded to the run's length (`flow_####.vtu`: flow_0001.vtu...); or
one file holding several time steps (a .pvd, an Exodus file), one step per frame.

One rule, for the import (which turns a numbered file into a pattern), the render (which
names the frame's file) and the automatic range over the whole sequence (which lists the
files on disk): a file belongs to a pattern exactly when `frame_file` would name it. For a
file of time steps, `time_step` is the one rule from a frame's number to its step.
"""

from __future__ import annotations

import os
import re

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
    return os.path.join(directory, name[:match.start()] + str(number).zfill(len(match.group())) + name[match.end():])


def frame_files(pattern) -> list[tuple[int, str]]:
    """[(number, path)] of the pattern's files on disk, in number order."""
    directory, name = os.path.split(pattern)
    match = _PLACEHOLDER.search(name)
    if not match:
        return []
    numbered = re.compile(re.escape(name[:match.start()]) + r"(\d+)" + re.escape(name[match.end():]) + "$")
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


def time_step(number: int, count: int) -> int:
    """The time step (0 to count - 1) frame `number` of a file of `count` steps shows: step
    `number`, the first before it and the last after the steps end, as a viewer holds the
    ends of a time series (a scene longer than the simulation keeps its last state)."""
    return min(max(number, 0), count - 1)
