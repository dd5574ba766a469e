"""Where the pieces a file names are: where it names them, or where a render farm's packer put
them.

A collection (.pvd, .vtm) or a parallel file (.pvtu, .pvts, .pvtr, .pvti) names its pieces
relative to its own folder. A packer that keeps files where Blender's paths point (BAT) may
move pieces away from that place (pieces outside its project go to `_outside_project/`, the
collection stays); the Blender add-on keeps, for each folder of pieces, the folder they are
in now, as `piece_folders` {folder as named, relative to the read file's folder: the folder
they are in}.

A `locate` function maps a piece as the file being read names it (its folder / the name) to
the file to open; `nested` gives the one of a piece that names pieces itself (a .pvd of
.vtm files), whose names are relative to the piece where it was named, not where it is.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Callable

Locate = Callable[[Path], Path]


def piece_locator(path, piece_folders=None) -> Locate:
    """The `locate` of the file `path` read with `piece_folders` (None: every piece where named)."""
    top = Path(path).parent
    moved = {os.path.normpath(folder): Path(now) for folder, now in dict(piece_folders or {}).items()}

    def locate(named: Path) -> Path:
        now = moved.get(os.path.normpath(os.path.relpath(named.parent, top)))
        return now / named.name if now is not None else named

    return locate


def nested(locate: Locate, named: Path, found: Path) -> Locate:
    """The `locate` of the piece `named` by its file, opened at `found` (`locate(named)`)."""
    return lambda piece: locate(named.parent / piece.relative_to(found.parent))
