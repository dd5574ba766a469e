"""What the add-on needs beside the wheels it bundles: numpy, which Blender's official builds
bring, while a Linux distribution's Blender runs on the system's Python and leaves numpy to a
package of its own (Debian's `python3-numpy`...)."""

import sys

# The command that installs numpy for the system's Python, per distribution family.
NUMPY_PACKAGES = (
    ("Debian, Ubuntu", "sudo apt install python3-numpy"),
    ("Fedora", "sudo dnf install python3-numpy"),
    ("Arch", "sudo pacman -S python-numpy"),
)


def missing_numpy():
    """None when numpy imports; else what to tell the user: what is missing and how to install it.

    The message starts with "Add-on ": Blender's addon_utils then prints it alone to the console
    instead of a traceback (it treats such an ImportError as an add-on that cannot load)."""
    try:
        import numpy  # noqa: F401
    except ImportError as error:
        python = f"Python {sys.version_info.major}.{sys.version_info.minor}, {sys.executable}"
        commands = "; ".join(f"{family}: {command}" for family, command in NUMPY_PACKAGES)
        return (
            f"Add-on Cellcast needs numpy, which this Blender's Python ({python}) does not have ({error}). "
            f"Blender's official builds bring numpy; a Linux distribution's Blender runs on the system's "
            f"Python: install the distribution's numpy package ({commands}), then restart Blender"
        )
    return None
