"""The core's result of a render as Blender's passes, and the film's background."""

import numpy as np

# Depth written where no volume was hit: what Cycles writes, where +inf breaks compositor nodes.
MISS_DEPTH = 1e10


def passes(result, view):
    """{pass name: (h, w[, 4]) float32} of the core's result for `view`'s region: Combined
    premultiplied RGBA (the mean of a pixel's samples), Depth of the nearest first point its
    samples saw (MISS_DEPTH where none; Blender's Z is not filtered), Cells traversed over
    all volumes by all its rays, Failed the fraction of its samples whose traversal lost
    its way (1 for a lost pixel of one sample)."""
    depth = result.depth
    return {
        "Combined": np.asarray(result.rgba, dtype=np.float32),
        "Depth": np.where(np.isfinite(depth), depth, MISS_DEPTH).astype(np.float32),
        "Cells": result.cells.astype(np.float32),
        "Failed": (result.failed_samples / result.samples).astype(np.float32),
    }


def empty_passes(height, width):
    """The passes of a render with no visible volume."""
    return {
        "Combined": np.zeros((height, width, 4), dtype=np.float32),
        "Depth": np.full((height, width), MISS_DEPTH, dtype=np.float32),
        "Cells": np.zeros((height, width), dtype=np.float32),
        "Failed": np.zeros((height, width), dtype=np.float32),
    }


def cut_holdout(passes, holdout):
    """Cut the holdout volumes' opacity (the colour of `holdout`, the core's render of the
    holdouts white and the other volumes black) out of the Combined alpha; kept as the
    "Holdout" array, what the background must not fill."""
    cut = np.asarray(holdout.rgba, dtype=np.float32)[..., 0]
    combined = passes["Combined"]
    combined[..., 3] = np.maximum(combined[..., 3] - cut, 0.0)  # max: float32 rounding only
    passes["Holdout"] = cut


def through_view_inverse(rgba, inverse):
    """Premultiplied RGBA whose opaque colours Blender's view transform shows as the
    Standard view shows those of `rgba` (Exact Colour Maps), in place; None leaves it. Each
    pixel's own colour c (unpremultiplied) becomes a^2 x + (1 - a^2) c, x = c through
    `inverse` (volume_object/view_inverse.ViewInverse), a its alpha: exact where opaque. The
    weight a^2, not 1: a pixel of alpha a over a surface adds a times its colour in linear
    light, and the view transform then bends the sum, so no colour of its own makes it
    exact; the inverse's colours for bright entries lie stops above 1 (AgX and Filmic reach
    white only there), so a thin volume given them over a dark surface came out up to
    71/255 too bright (Filmic, alpha 0.25, viridis over grey 0.18), 18/255 with the weight
    (docs/MANUAL.md, Exact Colour Maps)."""
    if inverse is None:
        return
    alpha = rgba[..., 3]
    shown = alpha > 0.0
    a = alpha[shown, None]
    colour = rgba[shown, :3] / a
    weight = a * a
    rgba[shown, :3] = (weight * inverse.linear(colour) + (1.0 - weight) * colour) * a


def over_background(combined, color, holdout=None):
    """Make premultiplied RGBA opaque over a constant colour (film not transparent), except
    where holdout volumes cut it (`holdout`: their opacity per pixel): the background fills
    what the volumes' transmittance lets through, and the alpha is 1 less the holdouts'.
    With `color` None (transparent film) leave it premultiplied."""
    if color is None:
        return
    cut = 0.0 if holdout is None else holdout
    transmitted = 1.0 - combined[..., 3] - cut
    combined[..., :3] += transmitted[..., None] * np.asarray(color[:3], dtype=np.float32)
    combined[..., 3] = 1.0 - cut
