"""Combining the core's per-object results into the render's passes.

Each visible volume object is rendered on its own; the results are composited front to back
per pixel, ordered by the depth at which each ray entered each volume. That is exact for
volumes whose extents along the ray do not overlap and an approximation where they do
(the nearer volume is taken as wholly in front).
"""

import numpy as np

# Depth written where no volume was hit: what Cycles writes, where +inf breaks compositor nodes.
MISS_DEPTH = 1e10


def in_region(array, region, width, height):
    """`array` cut to the region (x0, y0, x1, y1) if the core returned the whole image."""
    if region is None or array.shape[:2] != (height, width):
        return array
    x0, y0, x1, y1 = region
    return array[y0:y1, x0:x1]


def composite(results, region, width, height):
    """{pass name: (h, w[, 4]) array} of the results of the volumes of one render.

    Combined is premultiplied RGBA; Depth the nearest volume's; Cells adds the cells each
    volume's traversal visited; Failed is 1 where any traversal lost its way.
    """
    rgba = np.stack([in_region(r.rgba, region, width, height) for r in results]).astype(np.float32)
    depth = np.stack([in_region(r.depth, region, width, height) for r in results]).astype(np.float32)
    cells = sum(in_region(r.cells, region, width, height).astype(np.float32) for r in results)
    failed = np.any(np.stack([in_region(r.failed, region, width, height) for r in results]), axis=0)
    order = np.argsort(depth, axis=0, kind="stable")
    combined = np.zeros(rgba.shape[1:], dtype=np.float32)
    for layer in np.take_along_axis(rgba, order[..., None], axis=0):
        combined += (1.0 - combined[..., 3:4]) * layer
    nearest = depth.min(axis=0)
    return {
        "Combined": combined,
        "Depth": np.where(np.isfinite(nearest), nearest, MISS_DEPTH).astype(np.float32),
        "Cells": cells,
        "Failed": failed.astype(np.float32),
    }


def empty_passes(height, width):
    """The passes of a render with no visible volume."""
    return {
        "Combined": np.zeros((height, width, 4), dtype=np.float32),
        "Depth": np.full((height, width), MISS_DEPTH, dtype=np.float32),
        "Cells": np.zeros((height, width), dtype=np.float32),
        "Failed": np.zeros((height, width), dtype=np.float32),
    }


def over_background(combined, color):
    """Make premultiplied RGBA opaque over a constant colour (film not transparent)."""
    combined[..., :3] += (1.0 - combined[..., 3:4]) * np.asarray(color[:3], dtype=np.float32)
    combined[..., 3] = 1.0
