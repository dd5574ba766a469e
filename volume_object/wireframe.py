"""The volume objects' wireframe in Solid and Material Preview shading, drawn per viewport.

A volume object's boundary mesh has display type Solid and a clear viewport colour (alpha 0
in its material and object colour: the Workbench draws such a surface as nothing). In
Rendered shading Blender then draws only what the render engine draws, plus the selection
outline, as for its own Volume objects. Display type Wire, which drew the wireframe before,
is an overlay that Blender draws in every shading, Rendered included (a black cage over the
volume; on 5.x every boundary edge), and an object's display settings are the same in every
viewport. So the wireframe of Solid and Material Preview shading is drawn here, where the
viewport's shading is known; Wireframe shading draws the mesh's wires itself.
"""

import bpy
import numpy as np

# The shadings that get the wireframe: those where Blender draws meshes, but not their wires.
WIREFRAME_SHADINGS = {"SOLID", "MATERIAL"}
# Two faces whose unit normals' dot product is above this are coplanar: their shared edge is
# left out, as Blender's wireframe threshold leaves it out (a cube's split faces show 12 edges).
COPLANAR_DOT = 1.0 - 1e-6

_handle = None
_batches = {}  # {mesh session_uid: (vertex and edge counts, GPUBatch)}


def feature_edges(mesh):
    """(n, 2) vertex indices of the edges of `mesh` its wireframe shows: edges of one face (or
    more than two), and edges between two faces that are not coplanar."""
    n_loops, n_polys, n_edges = len(mesh.loops), len(mesh.polygons), len(mesh.edges)
    edge_of_loop = np.empty(n_loops, dtype=np.int32)
    mesh.loops.foreach_get("edge_index", edge_of_loop)
    sizes = np.empty(n_polys, dtype=np.int32)
    mesh.polygons.foreach_get("loop_total", sizes)
    normals = np.empty(n_polys * 3, dtype=np.float64)
    mesh.polygons.foreach_get("normal", normals)
    normals = normals.reshape(-1, 3)
    poly_of_loop = np.repeat(np.arange(n_polys), sizes)
    order = np.argsort(edge_of_loop, kind="stable")
    faces = poly_of_loop[order]  # each edge's faces, edge by edge
    counts = np.bincount(edge_of_loop, minlength=n_edges)
    starts = np.cumsum(counts) - counts
    shown = counts != 2
    pairs = ~shown
    first, second = faces[starts[pairs]], faces[starts[pairs] + 1]
    shown[pairs] = np.einsum("ij,ij->i", normals[first], normals[second]) <= COPLANAR_DOT
    vertices = np.empty(n_edges * 2, dtype=np.int32)
    mesh.edges.foreach_get("vertices", vertices)
    return vertices.reshape(-1, 2)[shown]


def _batch(mesh, shader):
    from gpu_extras.batch import batch_for_shader

    key = (len(mesh.vertices), len(mesh.edges))
    cached = _batches.get(mesh.session_uid)
    if cached is None or cached[0] != key:
        points = np.empty(len(mesh.vertices) * 3, dtype=np.float32)
        mesh.vertices.foreach_get("co", points)
        batch = batch_for_shader(shader, "LINES", {"pos": points.reshape(-1, 3)}, indices=feature_edges(mesh))
        cached = _batches[mesh.session_uid] = (key, batch)
    return cached[1]


def _wire_colour(context, obj, theme):
    """Blender's wire colours of its theme: active, selected, or not selected."""
    if not obj.select_get():
        return theme.wire
    return theme.object_active if obj == context.view_layer.objects.active else theme.object_selected


def draw_wireframes():
    """(A 3D viewport's POST_VIEW handler) The wireframe of each visible volume object."""
    context = bpy.context
    space = context.space_data
    if space.shading.type not in WIREFRAME_SHADINGS or not space.overlay.show_overlays:
        return
    import gpu  # here: in background mode `gpu` imports but drawing raises

    volumes = [obj for obj in context.visible_objects if obj.type == "MESH" and obj.cellcast.is_volume]
    if not volumes:
        return
    shader = gpu.shader.from_builtin("UNIFORM_COLOR")
    theme = context.preferences.themes[0].view_3d
    # No depth test: the clear surface is still in the depth buffer, where it hides the back
    # edges and breaks the front ones into dashes. So the wireframe lies in front of
    # everything, as Blender draws an object with In Front. (5.x enters with depth test on.)
    gpu.state.depth_test_set("NONE")
    for obj in volumes:
        batch = _batch(obj.data, shader)
        with gpu.matrix.push_pop():
            gpu.matrix.multiply_matrix(obj.matrix_world)
            shader.uniform_float("color", (*_wire_colour(context, obj, theme), 1.0))
            batch.draw(shader)


def register():
    global _handle
    _handle = bpy.types.SpaceView3D.draw_handler_add(draw_wireframes, (), "WINDOW", "POST_VIEW")


def unregister():
    global _handle
    if _handle is not None:
        bpy.types.SpaceView3D.draw_handler_remove(_handle, "WINDOW")
    _handle = None
    _batches.clear()
