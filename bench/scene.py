"""Camera and transfer function of the benchmark, derived from each dataset alone.

The paper does not give its views or transfer functions (section 4.3), so we fix a
reproducible choice that exercises the ray casters the same way on every dataset: an
oblique perspective view that frames the whole mesh, and a semi-transparent transfer
function under which a typical ray crosses the whole volume (optical depth about 2, so
the 0.99 opacity cut-off rarely ends a ray early and the cost reflects full traversals).
"""

from __future__ import annotations

import math

import numpy as np

VIEW_DIRECTION = np.array([1.0, 0.6, 0.8]) / np.linalg.norm([1.0, 0.6, 0.8])  # from the centre to the eye
FIELD_OF_VIEW_DEG = 30.0
WORLD_UP = np.array([0.0, 0.0, 1.0])  # Blender's up axis
TABLE_SIZE = 64
TARGET_OPTICAL_DEPTH = 2.0


def oblique_camera(points: np.ndarray, size: int) -> dict:
    """Keyword arguments of `cellcast_core.Camera` for a size x size perspective view.

    The eye looks at the bounding-box centre along -VIEW_DIRECTION from the distance at
    which the bounding sphere just fits the field of view. cam_to_world's columns are the
    camera's right (+X), up (+Y) and backward (+Z) axes and its position, so that the
    camera looks down its local -Z as the core (and Blender) expect.
    """
    lo, hi = points.min(axis=0), points.max(axis=0)
    centre, radius = (lo + hi) / 2, np.linalg.norm(hi - lo) / 2
    half_angle = math.radians(FIELD_OF_VIEW_DEG / 2)
    eye = centre + VIEW_DIRECTION * radius / math.sin(half_angle)
    backward = VIEW_DIRECTION
    right = np.cross(-backward, WORLD_UP)
    right /= np.linalg.norm(right)
    up = np.cross(backward, right)
    cam_to_world = np.eye(4)
    cam_to_world[:3, 0], cam_to_world[:3, 1], cam_to_world[:3, 2], cam_to_world[:3, 3] = right, up, backward, eye
    t = math.tan(half_angle)
    return dict(cam_to_world=cam_to_world, projection="perspective", width=size, height=size, frame=(-t, t, -t, t))


def widened_camera(points: np.ndarray, width: int, height: int) -> dict:
    """oblique_camera's keyword arguments for a width x height picture: its frame widened
    from the square to the picture's aspect, the height's field of view kept."""
    kwargs = oblique_camera(points, height)
    left, right, bottom, top = kwargs["frame"]
    aspect = width / height
    kwargs.update(width=width, frame=(left * aspect, right * aspect, bottom, top))
    return kwargs


def semi_transparent_tf(points: np.ndarray, scalars: np.ndarray) -> dict:
    """Keyword arguments of `cellcast_core.TransferFunction`: a blue-to-red ramp, alpha rising with the scalar.

    Extinction is alpha * density per unit length. The density makes the mean extinction
    of the data's own values, over half the bounding-box diagonal (a typical chord of a
    ray through the volume), come to TARGET_OPTICAL_DEPTH.
    """
    finite = scalars[np.isfinite(scalars)]
    lo, hi = float(finite.min()), float(finite.max())
    if hi <= lo:
        hi = lo + 1.0
    t = np.linspace(0.0, 1.0, TABLE_SIZE)
    alpha = 0.05 + 0.95 * t
    table = np.column_stack([t, 0.2 + 0.6 * (1.0 - np.abs(2.0 * t - 1.0)), 1.0 - t, alpha])
    mean_alpha = float(np.mean(np.interp((finite - lo) / (hi - lo), t, alpha)))
    chord = 0.5 * float(np.linalg.norm(points.max(axis=0) - points.min(axis=0)))
    return dict(table=table, scalar_range=(lo, hi), density=TARGET_OPTICAL_DEPTH / (mean_alpha * chord))
