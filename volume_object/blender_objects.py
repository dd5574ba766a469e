"""Blender objects that carry a volume: boundary mesh, volume settings, transfer function."""

import bpy
import numpy as np

from . import shared_maps
from ..volume_data import boundary_surface, default_field, finite_range
from .frame_reads import is_frame_sequence


def boundary_mesh(name, volume):
    """A Blender mesh of the volume's boundary surface."""
    vertices, sizes, loops = boundary_surface(volume)
    mesh = bpy.data.meshes.new(name)
    mesh.vertices.add(len(vertices))
    mesh.vertices.foreach_set("co", vertices.ravel())
    mesh.loops.add(len(loops))
    mesh.loops.foreach_set("vertex_index", loops.astype(np.int32))
    mesh.polygons.add(len(sizes))
    # Polygon sizes follow from consecutive loop starts.
    mesh.polygons.foreach_set("loop_start", (np.cumsum(sizes) - sizes).astype(np.int32))
    mesh.update()
    return mesh


def describe_volume(settings, volume):
    """Record in `settings` what `volume` holds: its points and cells by kind, and its fields,
    keeping the chosen field if it is still there, else choosing volume_data's default field."""
    settings.point_count = volume.n_points
    settings.cell_counts.clear()
    for kind, count in volume.cell_counts().items():
        item = settings.cell_counts.add()
        item.name = kind
        item.count = count
    chosen = settings.field
    settings.fields.clear()
    for association, fields in (("POINT", volume.point_fields), ("CELL", volume.cell_fields)):
        for name, values in fields.items():
            item = settings.fields.add()
            item.name = name
            item.association = association
            item.value_range = finite_range(values)
    names = [f.name for f in settings.fields]
    # Assigning the field sets its association and range (the property's update callback).
    sequence = is_frame_sequence(settings.id_data)
    settings.field = chosen if chosen in names else (default_field(volume, sequence) or "")


# Ray visibility of the boundary mesh in Cycles and EEVEE: none. The mesh only stands for the
# volume (to select, transform and frame it); rendered as a surface it would be an opaque
# box hiding what is inside. Cellcast reads the volume, not these flags.
_RAY_VISIBILITY = (
    "visible_camera",
    "visible_diffuse",
    "visible_glossy",
    "visible_transmission",
    "visible_volume_scatter",
    "visible_shadow",
)


# The viewport material of the boundary meshes: a clear colour (see wireframe.py).
CLEAR_MATERIAL = "Cellcast Volume Boundary"


def hide_from_surface_engines(obj):
    """Make a volume object invisible to Cycles and EEVEE, and in the viewport draw nothing
    but the selection outline in Rendered shading and a wireframe (wireframe.py's) in Solid
    and Material Preview shading: only Cellcast renders it."""
    for flag in _RAY_VISIBILITY:
        setattr(obj, flag, False)
    # Display type Solid with alpha 0 in the colours the Workbench uses (the material's, the
    # object's): Blender draws no surface and no wire, only the outline when selected.
    obj.display_type = "SOLID"
    obj.color[3] = 0.0
    obj.data.materials.append(clear_material())


def clear_material():
    material = bpy.data.materials.get(CLEAR_MATERIAL)
    if material is None:
        material = bpy.data.materials.new(CLEAR_MATERIAL)
        material.diffuse_color = (0.8, 0.8, 0.8, 0.0)
    return material


def active_volume(context):
    """The context's object if it carries a Cellcast volume, else None: what the volume's
    panels and operators act on."""
    obj = context.object
    return obj if obj is not None and obj.cellcast.is_volume else None


def new_volume_object(context, name, volume, configure):
    """Link a new object showing `volume`'s boundary to the active collection and select it.

    `configure(settings)` fills in where the volume comes from before the fields are listed.
    """
    obj = bpy.data.objects.new(name, boundary_mesh(name, volume))
    settings = obj.cellcast
    settings.is_volume = True
    configure(settings)
    describe_volume(settings, volume)
    shared_maps.assign_transfer_function(obj)
    hide_from_surface_engines(obj)
    context.collection.objects.link(obj)
    for selected in context.selected_objects:
        selected.select_set(False)
    obj.select_set(True)
    context.view_layer.objects.active = obj
    return obj
