"""Render Properties > Cellcast > Composite over Surfaces, and its undo: one F12, one Render
Animation, one `blender -b scene.blend -a` gives the scene's surfaces rendered by Cycles or
EEVEE with the Cellcast volumes over them.

The mechanism is Blender's own way of mixing engines: a second scene, "<scene> Surfaces",
renders with the surface engine and has the Cellcast scene as its background set, so it
holds every object of the scene, those added later included (volume objects are invisible
to Cycles and EEVEE, see volume_object/blender_objects.py). The Cellcast scene's compositor
reads both scenes' Render Layers in the same render and lays the volumes over the surfaces
with a premultiplied Alpha Over. The volumes' rays stop at the surfaces (export/surfaces.py),
so what is behind a surface is not painted over it. The import sets it up itself when the
volume's rays meet surfaces (`surfaces_meet_volume`). Everything is data in the .blend: it
survives saving, reopening, and render-farm workers started with --factory-startup.
"""

import bpy
import cellcast_core
import numpy as np
from bpy.props import EnumProperty

from ..export import views
from ..export.surfaces import local_triangles, scene_surfaces
from ..ids import ENGINE_ID

# Blender 5 keeps a compositor as a node group of its own; 4.x as the scene's node tree.
_COMPOSITOR_GROUPS = bpy.app.version >= (5, 0, 0)
# The EEVEE id changed between 4.x and 5.x.
_EEVEE_ID = "BLENDER_EEVEE" if bpy.app.version >= (5, 0, 0) else "BLENDER_EEVEE_NEXT"
SURFACE_ENGINES = {"CYCLES": "CYCLES", "EEVEE": _EEVEE_ID}
# The Surfaces scene renders a preview, not a final frame: Cycles' default 4096 samples took
# a minute at 480x270 (17 at 1920x1080, issue 32); 32 adaptive samples are a preview's, and
# the denoiser (OpenImageDenoise, bundled with Blender's Cycles) hides their noise. EEVEE
# keeps its defaults.
# {engine: {settings group of the scene: {property: value}}}; drawn, and changed, in
# Render Properties > Cellcast > Surfaces.
PREVIEW_SETTINGS = {
    "CYCLES": {"cycles": {"samples": 32, "use_adaptive_sampling": True, "use_denoising": True}},
    "EEVEE": {},
}
# What Render Properties > Cellcast > Surfaces shows of the Surfaces scene, by its engine id:
# [(settings group of the scene, property)].
SHOWN_SETTINGS = {
    "CYCLES": [
        ("cycles", "samples"),
        ("cycles", "use_adaptive_sampling"),
        ("cycles", "adaptive_threshold"),
        ("cycles", "use_denoising"),
        ("cycles", "denoiser"),
    ],
    _EEVEE_ID: [("eevee", "taa_render_samples")],
}
# The width of the camera picture in which surfaces_meet_volume looks for a ray meeting both.
_MEETING_TEST_WIDTH = 128
_SEPARATOR = "\t"


def engine_name(scene):
    """The scene's render engine as Blender's menu names it ("Cycles", "EEVEE")."""
    return bpy.types.UILayout.enum_item_name(scene.render, "engine", scene.render.engine)


def _new_compositor_group(scene, surfaces):
    """A compositor node group: the surfaces' image under the volumes' (5.x)."""
    tree = bpy.data.node_groups.new(f"{scene.name} Cellcast Composite", "CompositorNodeTree")
    tree.interface.new_socket("Image", in_out="OUTPUT", socket_type="NodeSocketColor")
    volumes_layer = tree.nodes.new("CompositorNodeRLayers")
    volumes_layer.scene = scene
    surfaces_layer = tree.nodes.new("CompositorNodeRLayers")
    surfaces_layer.scene = surfaces
    over = tree.nodes.new("CompositorNodeAlphaOver")  # premultiplied unless Straight Alpha
    output = tree.nodes.new("NodeGroupOutput")
    volumes_layer.location, surfaces_layer.location = (-400, 200), (-400, -200)
    output.location = (300, 0)
    tree.links.new(surfaces_layer.outputs["Image"], over.inputs["Background"])
    tree.links.new(volumes_layer.outputs["Image"], over.inputs["Foreground"])
    tree.links.new(over.outputs["Image"], output.inputs["Image"])
    return tree


def _set_up_compositor(scene, surfaces):
    settings = scene.cellcast
    if _COMPOSITOR_GROUPS:
        settings.composite_saved_compositor = scene.compositing_node_group
        scene.compositing_node_group = _new_compositor_group(scene, surfaces)
        return
    # 4.x: add our nodes to the scene's tree, remembering what fed its Composite node.
    settings.composite_saved_use_nodes = scene.use_nodes
    scene.use_nodes = True
    tree = scene.node_tree
    created = []

    def node(kind, reuse=lambda n: False):
        found = next((n for n in tree.nodes if n.bl_idname == kind and reuse(n)), None)
        if found is None:
            found = tree.nodes.new(kind)
            created.append(found.name)
        return found

    composite = node("CompositorNodeComposite", lambda n: True)
    image = composite.inputs["Image"]
    if image.is_linked:
        link = image.links[0]
        settings.composite_saved_link = _SEPARATOR.join((link.from_node.name, link.from_socket.identifier))
    volumes_layer = node("CompositorNodeRLayers", lambda n: n.scene == scene)
    surfaces_layer = node("CompositorNodeRLayers")
    surfaces_layer.scene = surfaces
    surfaces_layer.location = volumes_layer.location.x, volumes_layer.location.y - 400
    over = node("CompositorNodeAlphaOver")  # premultiplied unless Convert Premultiplied
    over.location = composite.location.x - 200, composite.location.y
    tree.links.new(surfaces_layer.outputs["Image"], over.inputs[1])
    tree.links.new(volumes_layer.outputs["Image"], over.inputs[2])
    tree.links.new(over.outputs["Image"], image)
    settings.composite_nodes = _SEPARATOR.join(created)


def _restore_compositor(scene):
    settings = scene.cellcast
    if _COMPOSITOR_GROUPS:
        ours = scene.compositing_node_group
        scene.compositing_node_group = settings.composite_saved_compositor
        settings.composite_saved_compositor = None
        if ours is not None and ours.users == 0:
            bpy.data.node_groups.remove(ours)
        return
    tree = scene.node_tree
    for name in filter(None, settings.composite_nodes.split(_SEPARATOR)):
        if name in tree.nodes:
            tree.nodes.remove(tree.nodes[name])
    if settings.composite_saved_link:
        node_name, socket = settings.composite_saved_link.split(_SEPARATOR)
        composite = next((n for n in tree.nodes if n.bl_idname == "CompositorNodeComposite"), None)
        source = tree.nodes.get(node_name)
        output = next((o for o in source.outputs if o.identifier == socket), None) if source else None
        if composite is not None and output is not None:
            tree.links.new(output, composite.inputs["Image"])
    scene.use_nodes = settings.composite_saved_use_nodes
    settings.composite_nodes = settings.composite_saved_link = ""


def _cycles_denoises():
    """Whether this Blender's Cycles has OpenImageDenoise (the PREVIEW_SETTINGS' denoiser)."""
    import _cycles  # Cycles' compiled module, there whenever the Cycles engine is

    return bool(getattr(_cycles, "with_openimagedenoise", True))


def composite_over_surfaces(scene, engine):
    """Add the Surfaces scene rendering `scene`'s surfaces with `engine` ('CYCLES', 'EEVEE')
    at the preview settings and composite the volumes over it; the Surfaces scene."""
    surfaces = bpy.data.scenes.new(f"{scene.name} Surfaces")
    surfaces.render.engine = SURFACE_ENGINES[engine]
    for group, values in PREVIEW_SETTINGS[engine].items():
        for name, value in values.items():
            setattr(getattr(surfaces, group), name, value)
    if engine == "CYCLES" and not _cycles_denoises():
        # Denoising on, Cycles without OpenImageDenoise (some Linux distributions' builds)
        # prints "Failed to denoise" at every render and renders noisy anyway.
        surfaces.cycles.use_denoising = False
    surfaces.background_set = scene  # every object of the scene, those added later too
    surfaces.camera = scene.camera
    surfaces.world = scene.world
    # The film's transparency is the final picture's: the surfaces' (the World shows
    # behind them, HDRI included); the volumes' layer must be premultiplied over nothing.
    surfaces.render.film_transparent = scene.render.film_transparent
    scene.cellcast.composite_saved_film_transparent = scene.render.film_transparent
    scene.render.film_transparent = True
    scene.cellcast.surface_scene = surfaces
    _set_up_compositor(scene, surfaces)
    return surfaces


def surfaces_meet_volume(context, obj):
    """Whether a ray of the scene camera through the volume object `obj` meets a surface
    (in front of the volume, inside it or behind it), tested with the core's rays at a
    coarse resolution of the camera's picture: then Cellcast alone would show a hole there."""
    scene = context.scene
    depsgraph = context.evaluated_depsgraph_get()
    surfaces = scene_surfaces(depsgraph)
    if scene.camera is None or surfaces.empty:
        return False
    aspect = (scene.render.resolution_y * scene.render.pixel_aspect_y) / (
        scene.render.resolution_x * scene.render.pixel_aspect_x
    )
    width, height = _MEETING_TEST_WIDTH, max(1, round(_MEETING_TEST_WIDTH * aspect))
    camera = views.scene_camera_view(scene.camera.evaluated_get(depsgraph), scene.render, width, height).core_camera()
    boundary = obj.evaluated_get(depsgraph)
    points, triangles = local_triangles(boundary)
    matrix = np.array(boundary.matrix_world, dtype=np.float64)
    volume = cellcast_core.surface_depth(points @ matrix[:3, :3].T + matrix[:3, 3], triangles, camera)
    met = cellcast_core.surface_depth(surfaces.points, surfaces.triangles, camera)
    return bool(np.any(np.isfinite(volume) & np.isfinite(met)))


class CELLCAST_OT_composite_surfaces(bpy.types.Operator):
    """Render the scene's surfaces with Cycles or EEVEE and composite the volumes over them, in one render"""

    bl_idname = "cellcast.composite_surfaces"
    bl_label = "Composite over Surfaces"
    bl_options = {"REGISTER", "UNDO"}

    engine: EnumProperty(
        name="Surface Engine",
        items=[
            ("CYCLES", "Cycles", "Render the surfaces with Cycles"),
            ("EEVEE", "EEVEE", "Render the surfaces with EEVEE"),
        ],
        default="CYCLES",
    )

    @classmethod
    def poll(cls, context):
        scene = context.scene
        return scene.render.engine == ENGINE_ID and scene.cellcast.surface_scene is None

    def execute(self, context):
        scene = context.scene
        if scene.camera is None:
            self.report({"ERROR"}, "The scene has no camera; add one before compositing over surfaces")
            return {"CANCELLED"}
        surfaces = composite_over_surfaces(scene, self.engine)
        self.report(
            {"INFO"},
            f"Surfaces render with {engine_name(surfaces)} in scene {surfaces.name!r}; "
            f"its samples are in Render Properties > Cellcast > Surfaces",
        )
        return {"FINISHED"}


class CELLCAST_OT_composite_surfaces_remove(bpy.types.Operator):
    """Stop compositing over surfaces: remove the surface scene and restore the compositor and film"""

    bl_idname = "cellcast.composite_surfaces_remove"
    bl_label = "Stop Compositing over Surfaces"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return context.scene.cellcast.surface_scene is not None

    def execute(self, context):
        scene = context.scene
        settings = scene.cellcast
        _restore_compositor(scene)
        scene.render.film_transparent = settings.composite_saved_film_transparent
        surfaces = settings.surface_scene
        settings.surface_scene = None
        bpy.data.scenes.remove(surfaces)
        return {"FINISHED"}
