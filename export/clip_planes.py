"""Clip Empties as the core's clip planes (issue 31): world-space half-spaces (a, b, c, d),
each keeping a x + b y + c z + d <= 0, that cut one volume exactly (the core moves each
ray's start or end to where it crosses them, as the camera's clip range does).

A Cube Empty keeps its cube (local [-size, size]^3, size its display size), six planes;
any other Empty keeps the side of its local XY plane away from its local +Z (local z <= 0).
No bpy here: the matrix, display type and size are read by the snapshot.
"""

import numpy as np


def clip_planes(matrix_world, display_type, display_size):
    """(K, 4) float64 world planes of a clip Empty whose object matrix is `matrix_world`.

    A world point w is at local (inv(M) w): the local coordinate k of it is row k of inv(M)
    applied to (w, 1), so local z <= 0 is that row itself, and |local k| <= size its pair
    of rows, offset by -size."""
    local = np.linalg.inv(np.asarray(matrix_world, dtype=np.float64))
    if display_type != "CUBE":
        return local[2:3].copy()
    planes = []
    for k in range(3):
        for sign in (1.0, -1.0):
            row = sign * local[k]
            row[3] -= display_size
            planes.append(row)
    return np.array(planes)
