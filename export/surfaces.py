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
GEOMETRY_TYPES = {"MESH", "CURVE", "SURFACE", "FONT", "META"}
# A triangle without a material: Blender's default surface colour (its default material's), lit.
NO_MATERIAL_COLOR = (0.8, 0.8, 0.8, 1.0)


@dataclasses.dataclass(frozen=True, eq=False)
class Shading:
    """How the viewport preview draws the surfaces (engine/viewport_draw.py), per triangle."""

    colors: np.ndarray  # (T, 4) float32: material_color of its material
    # (T, 3, 3) float32 unit world-space normal at each corner (smooth or flat, as Blender shades it)
    normals: np.ndarray
    key: bytes  # a digest of both: equal exactly when the shading did not change


@dataclasses.dataclass(frozen=True, eq=False)
class Surfaces:
    points: np.ndarray  # (N, 3) float64, world space
    triangles: np.ndarray  # (T, 3) int64 indices into points
    key: bytes  # a digest of both: equal exactly when the surfaces did not change
    # The viewport's drawing of them, when asked for (scene_surfaces); not in `key`: the rays
    # do not depend on it.
    shading: Shading = None

    @property
    def empty(self):
        return len(self.triangles) == 0


def local_triangles(obj):
    """(points (N, 3) float64, triangles (T, 3) int64) of an evaluated object's geometry."""
    mesh = obj.to_mesh()
    try:
        return _mesh_triangles(mesh)
    finally:
        obj.to_mesh_clear()


def _mesh_triangles(mesh):
    mesh.calc_loop_triangles()
    points = np.empty(len(mesh.vertices) * 3, dtype=np.float64)
    mesh.vertices.foreach_get("co", points)
    triangles = np.empty(len(mesh.loop_triangles) * 3, dtype=np.int64)
    mesh.loop_triangles.foreach_get("vertices", triangles)
    return points.reshape(-1, 3), triangles.reshape(-1, 3)


def _shaded_triangles(obj):
    """(points, triangles, colors (T, 4) float32, object-space corner normals (T, 3, 3) float32)."""
    mesh = obj.to_mesh()
    try:
        points, triangles = _mesh_triangles(mesh)
        slots = np.array(
            [material_color(slot.material) for slot in obj.material_slots] or [NO_MATERIAL_COLOR], dtype=np.float32
        )
        material = np.empty(len(triangles), dtype=np.int32)
        mesh.loop_triangles.foreach_get("material_index", material)
        normals = np.empty(len(triangles) * 9, dtype=np.float32)
        mesh.loop_triangles.foreach_get("split_normals", normals)
    finally:
        obj.to_mesh_clear()
    return points, triangles, slots[np.clip(material, 0, len(slots) - 1)], normals.reshape(-1, 3, 3)


def material_color(material):
    """(r, g, b, lit) of a material as a preview draws it: an Emission shader feeding its
    Material Output emits its Color times Strength (lit 0: as every renderer shows it); another
    shader is lit, in its Base Color (or Color); where those inputs are linked to what this
    cannot evaluate (a texture), in the material's viewport display colour, as Solid shading."""
    if material is None:
        return NO_MATERIAL_COLOR
    shader = None
    # use_nodes is gone in Blender 5 (materials always use nodes there).
    if material.node_tree is not None and getattr(material, "use_nodes", True):
        output = next((n for n in material.node_tree.nodes if n.type == "OUTPUT_MATERIAL" and n.is_active_output), None)
        surface = output.inputs["Surface"] if output is not None else None
        if surface is not None and surface.is_linked:
            shader = surface.links[0].from_node
    if shader is not None and shader.type == "EMISSION":
        color, strength = shader.inputs["Color"], shader.inputs["Strength"]
        if not (color.is_linked or strength.is_linked):
            return (*(float(c) * float(strength.default_value) for c in color.default_value[:3]), 0.0)
    color = shader and (shader.inputs.get("Base Color") or shader.inputs.get("Color"))
    if color is not None and not color.is_linked:
        return (*(float(c) for c in color.default_value[:3]), 1.0)
    return (*(float(c) for c in material.diffuse_color[:3]), 1.0)


def _is_surface(instance):
    obj = instance.object
    return (
        instance.show_self and obj.type in GEOMETRY_TYPES and not obj.original.cellcast.is_volume and obj.visible_camera
    )


def scene_surfaces(depsgraph, shaded=False):
    """Surfaces of every object of `depsgraph` that renders (the render depsgraph holds only
    what is visible: hide_render, excluded collections and disabled instancers never get here);
    shaded, with the Shading the viewport draws them with (F12 needs none)."""
    local = {}  # the geometry of each evaluated object data, shared by its instances
    all_points, all_triangles, all_colors, all_normals, count = [], [], [], [], 0
    for instance in depsgraph.object_instances:
        if not _is_surface(instance):
            continue
        obj = instance.object
        key = (obj.original.name, obj.data.as_pointer() if obj.data is not None else 0)
        if key not in local:
            local[key] = _shaded_triangles(obj) if shaded else local_triangles(obj)
        points, triangles, *shading = local[key]
        if len(triangles) == 0:
            continue
        matrix = np.array(instance.matrix_world, dtype=np.float64)
        all_points.append(points @ matrix[:3, :3].T + matrix[:3, 3])
        all_triangles.append(triangles + count)
        count += len(points)
        if shaded:
            colors, normals = shading
            all_colors.append(colors)
            all_normals.append(_world_normals(normals, matrix))
    if not all_triangles:
        return NO_SURFACES
    shading = _shading(np.concatenate(all_colors), np.concatenate(all_normals)) if shaded else None
    return _surfaces(np.concatenate(all_points), np.concatenate(all_triangles), shading)


def _world_normals(normals, matrix):
    """Object-space unit normals (..., 3) through an object's world matrix (its inverse
    transpose: normals stay perpendicular under non-uniform scale), unit again."""
    world = normals @ np.linalg.inv(matrix[:3, :3]).astype(np.float32)
    lengths = np.linalg.norm(world, axis=-1, keepdims=True)
    return np.divide(world, lengths, out=np.zeros_like(world), where=lengths > 0.0)


def _shading(colors, normals):
    digest = hashlib.blake2b(colors.tobytes(), digest_size=16)
    digest.update(normals.tobytes())
    return Shading(colors, normals, digest.digest())


def _surfaces(points, triangles, shading=None):
    digest = hashlib.blake2b(points.tobytes(), digest_size=16)
    digest.update(triangles.tobytes())
    return Surfaces(points, triangles, digest.digest(), shading)


NO_SURFACES = _surfaces(np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64))
