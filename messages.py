"""What the add-on tells the user in its own words: the error a render or an operator
reports (and that makes a batch render fail), its one-line form for the viewport's status
text, and a memory size as Blender writes it. Pure Python, imported by every room."""

import re

# A path of at least one folder (POSIX or Windows): its last part is the file's name.
_PATH = re.compile(r"(?:[A-Za-z]:)?[\\/](?:[^\s'\"\\/]+[\\/])+([^\s'\"\\/,;]+)")
# The status text is one line across the top of the viewport: at Blender's UI font, about
# this many characters fit a 1000-pixel-wide viewport.
STATUS_CHARACTERS = 140


class SceneError(Exception):
    """Something in the scene the engine cannot render; the message is shown as is."""


def short_message(text, limit=STATUS_CHARACTERS):
    """`text` for one line: each path as its file name, cut to `limit` characters."""
    text = _PATH.sub(r"\1", text)
    return text if len(text) <= limit else text[: limit - 1].rstrip() + "…"


def byte_size(count):
    """`count` bytes as Blender's status bar writes memory: B, KiB, MiB or GiB."""
    for unit in ("B", "KiB", "MiB"):
        if count < 1024:
            return f"{count:.0f} {unit}" if unit == "B" else f"{count:.1f} {unit}"
        count /= 1024
    return f"{count:.1f} GiB"
