"""The generated demonstration volume: something to render before importing anything.

A cube [-1, 1]^3 gridded into hexahedra, each split into 5 tetrahedra, with smooth analytic
fields. It is regenerated from its resolution whenever it is rendered (cheaply and exactly),
so a .blend holding a demo object needs no file.
"""

import numpy as np

from .structured import structured_volume

SOURCE_NAME = "Cellcast demo volume"


def demo_volume(resolution=16):
    """VolumeData of the demo: point field "blobs" (two Gaussian blobs) and cell field "radius"."""
    n = resolution + 1
    axis = np.linspace(-1.0, 1.0, n)
    # i fastest, as structured_volume numbers the points.
    z, y, x = np.meshgrid(axis, axis, axis, indexing="ij")
    points = np.column_stack([x.ravel(), y.ravel(), z.ravel()])
    blobs = (
        np.exp(-3.0 * ((x - 0.3) ** 2 + y**2 + z**2))
        + 0.7 * np.exp(-8.0 * ((x + 0.45) ** 2 + (y + 0.25) ** 2 + (z - 0.3) ** 2))
    ).ravel()
    volume = structured_volume(points, (n, n, n), {"blobs": blobs}, SOURCE_NAME, tets=True)
    centers = points[volume.cells].mean(axis=1)
    volume.cell_fields["radius"] = np.linalg.norm(centers, axis=1)
    return volume
