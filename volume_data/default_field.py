"""The field a fresh import renders: the first of the file's fields (in `field_names`' order)
that is a physical quantity, not a flag, an id, a mask or a blanking array.

A field is taken for a label when a word of its name says so (PLOT3D's `iblank`, VTK's
`vtkGhostType` and `vtkOriginalCellIds`, Gmsh's `gmsh:physical`, material or region ids...),
or when its values are few distinct whole numbers, none negative (ids, flags and masks count
from 0 or 1; a coarse mesh's quantity may take few whole values too, -10, 0 and 10);
a field holding one value shows nothing and is passed over too, unless the volume is one
frame of a sequence (where it may vary from frame to frame). When every field is passed
over, the first one that varies is rendered, else the first.
"""

import re

import numpy as np

from .volume import finite_range

# Words of a field's name (split at separators, case changes and digits) that name a label.
LABEL_WORDS = frozenset(
    {
        "iblank",
        "blank",
        "blanking",
        "id",
        "ids",
        "flag",
        "flags",
        "mask",
        "ghost",
        "material",
        "mat",
        "region",
        "zone",
        "block",
        "part",
        "partition",
        "rank",
        "proc",
        "processor",
        "tag",
        "tags",
        "label",
        "labels",
        "physical",
        "geometrical",
    }
)
# A field of whole numbers, none negative, with at most this many distinct values is a label.
MAX_LABEL_VALUES = 16


def name_words(name):
    """The lower-case words of a field's name: 'vtkGhostType' -> ['vtk', 'ghost', 'type']."""
    return [word.lower() for word in re.findall(r"[A-Z]+(?![a-z])|[A-Z]?[a-z]+|\d+", name)]


def is_label(name, values):
    """Whether the field `name` with `values` is a label (flag, id, mask, blanking) by the rule above."""
    if LABEL_WORDS.intersection(name_words(name)):
        return True
    finite = values[np.isfinite(values)]
    # The whole-number test first: it is one pass, np.unique sorts.
    whole = bool(np.all(finite == np.round(finite))) and not np.any(finite < 0)
    return whole and np.unique(finite).size <= MAX_LABEL_VALUES


def _varies(values):
    low, high = finite_range(values)
    return high > low


def default_field(volume, sequence=False):
    """The name of the field `volume` is first rendered with, or None when it has none;
    `sequence`: the volume is one frame of several (a '#' sequence, a .pvd's time step)."""
    names = volume.field_names
    fields = [(name, volume.field(name)[0]) for name in names]
    varying = [name for name, values in fields if sequence or _varies(values)]
    physical = [name for name, values in fields if name in varying and not is_label(name, values)]
    return next(iter(physical + varying + names), None)
