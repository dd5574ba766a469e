"""The mean chord of a volume mesh, 4 V / S (Cauchy's formula: the mean length of the chords of
a convex body over uniformly random lines, V its volume and S its surface area), what the
relative density is an optical depth across. Unlike the bounding-box diagonal it follows the
volume's thinnest side: a cube of side a has 2a/3, a 100:100:1 slab about twice its thickness.

V is the cells' volumes summed, S the boundary faces' areas summed, both from the mesh. They
are kept as the volume and the boundary faces' vector areas in object space, so that the mean
chord under any linear map (the object's transform, non-uniform scales included) is exact:
a map M takes a volume V to |det M| V and a vector area a to cof(M) a. Pure numpy (no bpy).
"""

import dataclasses

import numpy as np

from .boundary import CELL_FACES, boundary_surface, cells_by_type


def _triangle_fans(faces):
    """Each face (its vertex indices, in order) as the triangles (0, i, i + 1) of a fan."""
    return [(face[0], face[i], face[i + 1]) for face in faces for i in range(1, len(face) - 1)]


def cell_volume(volume):
    """The sum of the volumes of the cells (inverted cells counted positive): each cell's
    faces, split into triangles, form tetrahedra with its centroid, their signed volumes
    summed per cell."""
    total = 0.0
    for vtk_type, cells in cells_by_type(volume).items():
        corners = volume.points[cells]  # (M, size, 3)
        centroid = corners.mean(axis=1)
        signed = np.zeros(len(cells))
        for a, b, c in _triangle_fans(CELL_FACES[vtk_type]):
            ra, rb, rc = (corners[:, k] - centroid for k in (a, b, c))
            signed += np.einsum("ij,ij->i", ra, np.cross(rb, rc)) / 6.0
        total += float(np.abs(signed).sum())
    return total


def boundary_vector_areas(volume):
    """(F, 3) the vector area (area times unit normal) of each boundary face: half the sum of
    the cross products of its fan's edges (exact for planar faces)."""
    vertices, sizes, loops = boundary_surface(volume)
    vertices = vertices.astype(np.float64)
    areas = []
    starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    for size in np.unique(sizes):
        faces = loops[starts[sizes == size][:, None] + np.arange(size)]
        corners = vertices[faces]  # (F_size, size, 3)
        area = np.zeros((len(faces), 3))
        for _, b, c in _triangle_fans([tuple(range(size))]):
            area += 0.5 * np.cross(corners[:, b] - corners[:, 0], corners[:, c] - corners[:, 0])
        areas.append(area)
    return np.concatenate(areas)


@dataclasses.dataclass(frozen=True)
class MeanChord:
    volume: float  # object space
    vector_areas: np.ndarray  # (F, 3) of the boundary faces, object space

    @classmethod
    def of(cls, volume_data):
        return cls(cell_volume(volume_data), boundary_vector_areas(volume_data))

    def length(self, linear=np.eye(3)):
        """4 V / S of the volume under the 3x3 `linear` map; 0 when it flattens the volume."""
        m = np.asarray(linear, dtype=np.float64)
        columns = m.T
        # The cofactor matrix, det(M) M^-T, by columns: it exists for a singular M too.
        cofactor = np.stack(
            [np.cross(columns[1], columns[2]), np.cross(columns[2], columns[0]), np.cross(columns[0], columns[1])],
            axis=1,
        )
        surface = float(np.linalg.norm(self.vector_areas @ cofactor.T, axis=1).sum())
        volume = abs(float(np.linalg.det(m))) * self.volume
        return 4.0 * volume / surface if surface > 0.0 else 0.0
