"""What the viewport draws under the volumes' image, before it reaches the GPU: each surface
triangle's corners with their normals and colours (engine/viewport_draw.py; the drawing itself
is checked in real windows by tests/gui)."""

import numpy as np

from engine.viewport_draw import corner_attributes
from export.surfaces import Shading, _surfaces


def test_each_triangle_gets_corners_of_its_own():
    # Two triangles sharing the edge 1-2 of a unit square in z = 0: one lit red (flat, normal
    # +Z at every corner), one emitting blue (its corners' normals tilted as a smooth face's).
    points = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], dtype=np.float64)
    triangles = np.array([[0, 1, 2], [1, 3, 2]])
    tilted = np.array([0.6, 0.0, 0.8], dtype=np.float32)
    shading = Shading(colors=np.array([[1, 0, 0, 1], [0, 0, 2, 0]], dtype=np.float32),
                      normals=np.array([[[0, 0, 1]] * 3, [tilted] * 3], dtype=np.float32))
    drawn = corner_attributes(_surfaces(points, triangles, shading))
    assert drawn["pos"].tolist() == [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]
    assert drawn["nor"].tolist() == [[0, 0, 1]] * 3 + [tilted.tolist()] * 3
    assert drawn["color"].tolist() == [[1, 0, 0, 1]] * 3 + [[0, 0, 2, 0]] * 3
    assert {array.dtype for array in drawn.values()} == {np.dtype(np.float32)}
