"""The scene's opaque surfaces, which end the rays through the volumes: every object that
renders and is not a Cellcast volume, as world-space triangles.

What counts as opaque: everything with geometry that the camera sees (meshes, curves,
surfaces, text, metaballs, and their instances from geometry nodes, particles or
collections), whatever its material: a glass or alpha-blended surface stops the volume
behind it too. Objects with camera ray visibility off are seen through; holdout objects
stop rays like any other (what lies behind a holdout is cut out of every layer). Objects
without triangles (empties, lights, points, an edge-only mesh) are skipped.
"""

import dataclasses
import hashlib

import numpy as np

# Object types whose evaluated geometry converts to a mesh (Object.to_mesh).
GEOMETRY_TYPES = {'MESH', 'CURVE', 'SURFACE', 'FONT', 'META'}


@dataclasses.dataclass(frozen=True, eq=False)
class Surfaces:
    points: np.ndarray  # (N, 3) float64, world space
    triangles: np.ndarray  # (T, 3) int64 indices into points
    key: bytes  # a digest of both: equal exactly when the surfaces did not change

    @property
    def empty(self):
        return len(self.triangles) == 0


def local_triangles(obj):
    """(points (N, 3) float64, triangles (T, 3) int64) of an evaluated object's geometry."""
    mesh = obj.to_mesh()
    try:
        mesh.calc_loop_triangles()
        points = np.empty(len(mesh.vertices) * 3, dtype=np.float64)
        mesh.vertices.foreach_get("co", points)
        triangles = np.empty(len(mesh.loop_triangles) * 3, dtype=np.int64)
        mesh.loop_triangles.foreach_get("vertices", triangles)
    finally:
        obj.to_mesh_clear()
    return points.reshape(-1, 3), triangles.reshape(-1, 3)


def _is_surface(instance):
    obj = instance.object
    return (instance.show_self and obj.type in GEOMETRY_TYPES and not obj.original.cellcast.is_volume
            and obj.visible_camera)


def scene_surfaces(depsgraph):
    """Surfaces of every object of `depsgraph` that renders (the render depsgraph holds only
    what is visible: hide_render, excluded collections and disabled instancers never get here)."""
    local = {}  # the geometry of each evaluated object data, shared by its instances
    all_points, all_triangles, count = [], [], 0
    for instance in depsgraph.object_instances:
        if not _is_surface(instance):
            continue
        obj = instance.object
        key = (obj.original.name, obj.data.as_pointer() if obj.data is not None else 0)
        if key not in local:
            local[key] = local_triangles(obj)
        points, triangles = local[key]
        if len(triangles) == 0:
            continue
        matrix = np.array(instance.matrix_world, dtype=np.float64)
        all_points.append(points @ matrix[:3, :3].T + matrix[:3, 3])
        all_triangles.append(triangles + count)
        count += len(points)
    if not all_triangles:
        return NO_SURFACES
    return _surfaces(np.concatenate(all_points), np.concatenate(all_triangles))


def _surfaces(points, triangles):
    digest = hashlib.blake2b(points.tobytes(), digest_size=16)
    digest.update(triangles.tobytes())
    return Surfaces(points, triangles, digest.digest())


NO_SURFACES = _surfaces(np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64))
