"""The error a render reports to the user (and that makes a batch render fail), and its
one-line form for the viewport's status text."""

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
    return text if len(text) <= limit else text[:limit - 1].rstrip() + "…"
