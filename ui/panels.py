"""Cellcast's panels (render settings, passes, volume object, transfer function), and the
Blender panels that Cellcast reuses."""

import textwrap

import bpy
from bl_ui import properties_data_mesh, properties_material

from ..ids import ENGINE_ID
from ..ops import surface_composite
from ..volume_data.field_units import split_units
from ..volume_data.frame_sequences import is_sequence
from ..volume_data.readers import has_blocks
from ..volume_data.readers.formats import format_of
from ..volume_object import colour_management, transfer_function
from ..volume_object.blender_objects import active_volume
from ..volume_object.frame_reads import is_frame_sequence
from ..legend.bar import ANYWHERE
from .volume_summary import volume_summary

# Blender's generic panels list 'BLENDER_RENDER' in COMPAT_ENGINES (the EEVEE id changed
# between 4.x and 5.x, that one did not); Cellcast shows those that do something for it,
# named here group by group (a name missing from a Blender version is skipped). Left out,
# because Cellcast ignores them: stereoscopy and multi-view output (it renders one view),
# Simplify, Freestyle and Grease Pencil, light probes, the shader nodes' texture mapping,
# the Shading / light linking panel, OpenVDB volume data, curves (hair) and point cloud
# data, particles' render settings, a mesh's texture space, and the light/material preview
# (a preview render by Cellcast shows no surface). (Listed in bpy 4.2, 5.0 and 5.1: of the
# 290 (4.2) or 300 (5.x) such panels, 64 (4.2) or 68 (5.x) stay hidden.)
_GENERIC_PANELS = (
    # Output: Blender writes, encodes, stamps and post-processes what Cellcast renders, at
    # the format's size, for the frame range (time stretching remaps the frames it renders).
    "RENDER_PT_format",
    "RENDER_PT_frame_range",
    "RENDER_PT_time_stretching",
    "RENDER_PT_output",
    "RENDER_PT_output_color_management",
    "RENDER_PT_output_pixel_density",
    "RENDER_PT_encoding",
    "RENDER_PT_encoding_video",
    "RENDER_PT_encoding_audio",
    "RENDER_PT_post_processing",
    "RENDER_PT_stamp",
    "RENDER_PT_stamp_note",
    "RENDER_PT_stamp_burn",
    # Colour management: the view transform, look, exposure and curves apply to Cellcast's
    # image as to any engine's (the Cellcast panel warns when they change the colour map).
    "RENDER_PT_color_management",
    "RENDER_PT_color_management_display_settings",
    "RENDER_PT_color_management_curves",
    "RENDER_PT_color_management_white_balance",
    "RENDER_PT_color_management_working_space",
    "RENDER_PT_color_management_advanced",
    # View layers: Use for Rendering and Render Single Layer decide which layers render.
    "VIEWLAYER_PT_context_layer",
    "VIEWLAYER_PT_layer",
    # World: the background behind the volumes is the World's colour.
    "WORLD_PT_context_world",
    "WORLD_PT_custom_props",
    "WORLD_PT_animation",
    # Lights and materials light and colour the surfaces that Composite over Surfaces renders
    # under the volumes (the light's own settings: _SURFACE_PANELS).
    "DATA_PT_context_light",
    "DATA_PT_spot",
    "DATA_PT_custom_props_light",
    "DATA_PT_light_animation",
    "MATERIAL_PT_custom_props",
    "MATERIAL_PT_animation",
    # Objects: visibility (Show in Renders, holdouts of collections) is honoured.
    "OBJECT_PT_visibility",
    "OBJECT_PT_custom_props",
    # Cameras: lens, sensor, clipping, shift and the viewport's guides are what Cellcast's
    # camera is made of (not stereoscopy, not depth of field, which has no such panel).
    "DATA_PT_context_camera",
    "DATA_PT_lens",
    "DATA_PT_camera",
    "CAMERA_PT_presets",
    "DATA_PT_camera_display",
    "DATA_PT_camera_display_composition_guides",
    "DATA_PT_camera_safe_areas",
    "DATA_PT_camera_safe_areas_center_cut",
    "CAMERA_PT_safe_areas_presets",
    "DATA_PT_camera_background_image",
    "DATA_PT_custom_props_camera",
    "DATA_PT_camera_animation",
    # Meshes: a volume object is a mesh (its boundary), and the scene's other meshes are the
    # surfaces composited under the volumes; editing geometry is no engine's business.
    "DATA_PT_context_mesh",
    "DATA_PT_vertex_groups",
    "DATA_PT_shape_keys",
    "DATA_PT_uv_texture",
    "DATA_PT_vertex_colors",
    "DATA_PT_mesh_attributes",
    "DATA_PT_customdata",
    "DATA_PT_remesh",
    "DATA_PT_custom_props_mesh",
    "DATA_PT_mesh_animation",
    # Speakers: their sound goes into an encoded animation whatever renders the pictures.
    "DATA_PT_context_speaker",
    "DATA_PT_speaker",
    "DATA_PT_distance",
    "DATA_PT_cone",
    "DATA_PT_custom_props_speaker",
    "DATA_PT_speaker_animation",
    # The sequencer's strips (Post Processing > Sequencer).
    "SEQUENCER_PT_custom_props",
    "STRIP_PT_custom_props",
    # Custom properties of armatures, bones, curves, lattices and metaballs: scripts and
    # drivers read them whatever renders (4.2 lists these for its engines; 5.0 for all).
    "BONE_PT_custom_props",
    "DATA_PT_custom_props_arm",
    "DATA_PT_custom_props_bcoll",
    "DATA_PT_custom_props_curve",
    "DATA_PT_custom_props_lattice",
    "DATA_PT_custom_props_metaball",
)
# Whole families that are simulation or editing tools rather than rendering: physics (a
# rigid body moves a volume object; the rest simulates the surfaces), particle systems'
# simulation, and the textures that modifiers, brushes and force fields read.
_GENERIC_PANEL_FAMILIES = ("PHYSICS_PT_", "PARTICLE_PT_", "TEXTURE_PT_")
_UNUSED_IN_FAMILIES = ("PARTICLE_PT_render",)  # how particles render: Cellcast does not
# The surfaces' own settings, which Cycles and EEVEE render under the volumes (Composite over
# Surfaces): no generic panel shows a light's colour and power or the World's surface shader
# (in 4.2, 5.0 and 5.1 those list no 'BLENDER_RENDER'), so Cellcast shows EEVEE's, whose ids
# are the same in every version (the EEVEE engine's id is not). EEVEE's light distance,
# shadow and influence panels are EEVEE's alone, so not these.
_SURFACE_PANELS = ("DATA_PT_EEVEE_light", "EEVEE_WORLD_PT_surface")

# Blender's mesh panels that do nothing for a volume object, whose mesh is only the
# volume's boundary (its name, animation and custom properties stay): hidden for volume
# objects, whatever the engine, as Blender's Volume objects have no such panels. Surface
# meshes keep them. (Their ids in 4.2 and 5.x; one missing from a version is skipped.)
_MESH_PANELS_HIDDEN_FOR_VOLUMES = (
    "DATA_PT_vertex_groups",
    "DATA_PT_shape_keys",
    "DATA_PT_uv_texture",
    "DATA_PT_vertex_colors",
    "DATA_PT_mesh_attributes",
    "DATA_PT_customdata",
    "DATA_PT_remesh",
    "DATA_PT_texture_space",
)
# How wide a character of Blender's UI font is, about, at UI scale 1 (for wrapping labels),
# the pixels a panel's margins and a label's icon take of the region's width, and the label
# column's share of a row split as use_property_split splits it.
CHARACTER_PX = 7
MARGIN_PX = 40
SPLIT_FACTOR = 0.4

_panels_made_compatible = []
_polls_wrapped = {}  # panel class: its own poll (in its __dict__) or None


def split_layout(layout):
    """`layout` with labels on the left of their values, as Blender's panels draw properties."""
    layout.use_property_split = True
    layout.use_property_decorate = False
    return layout


def full_width(layout):
    """A column of `layout` whose properties take the whole width (a check box's label beside
    it, not cut in a narrow editor's value column)."""
    column = layout.column()
    column.use_property_split = False
    return column


def wrapped_label(layout, context, text, icon="NONE", share=1.0):
    """`text` as labels wrapped to the `share` of the region's width they get (a label is
    one line, cut where it overflows)."""
    column = layout.column(align=True)
    region = context.region
    width = (region.width * share - MARGIN_PX) / (CHARACTER_PX * context.preferences.view.ui_scale) if region else 60
    for i, line in enumerate(textwrap.wrap(text, max(16, int(width))) or [""]):
        column.label(text=line, icon=icon if i == 0 or icon == "NONE" else "BLANK1")
    return column


def labelled_text(layout, context, label, text, icon="NONE"):
    """A label on the left and (wrapped) text on the right, split as Blender splits a property."""
    split = layout.split(factor=SPLIT_FACTOR)
    labels = split.column()
    labels.alignment = "RIGHT"
    labels.label(text=label)
    wrapped_label(split, context, text, icon, share=1.0 - SPLIT_FACTOR)


class PropertiesPanel:
    """What every Cellcast panel of the Properties editor shares (as Cycles' base panel)."""

    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"


class EnginePanel(PropertiesPanel):
    """A panel shown only while Cellcast is the render engine."""

    @classmethod
    def poll(cls, context):
        return context.engine == ENGINE_ID


class CELLCAST_PT_render(EnginePanel, bpy.types.Panel):
    bl_label = "Cellcast"
    bl_context = "render"

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        settings = context.scene.cellcast
        layout.prop(settings, "method")
        layout.prop(settings, "integration")
        layout.prop(settings, "interpolation")
        layout.prop(settings, "opacity_threshold")
        alterations = colour_management.colour_map_alterations(context.scene)
        if alterations:
            layout.prop(settings, "exact_colour_maps")
        if not colour_management.shows_colour_maps(context.scene):
            column = wrapped_label(
                layout, context, f"Colours are not the colour map's: {', '.join(alterations)}", "ERROR"
            )
            column.operator_enum("cellcast.faithful_colours", "scope")  # a button per scope
        if settings.surface_scene is None:
            layout.operator_menu_enum("cellcast.composite_surfaces", "engine", text="Composite over Surfaces")
        layout.operator("cellcast.pack_render_farm", icon="PACKAGE")


class CELLCAST_PT_surfaces(EnginePanel, bpy.types.Panel):
    # The Surfaces scene's render settings, drawn here: they are part of this scene's F12.
    bl_label = "Surfaces"
    bl_context = "render"
    bl_parent_id = "CELLCAST_PT_render"

    @classmethod
    def poll(cls, context):
        return super().poll(context) and context.scene.cellcast.surface_scene is not None

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        surfaces = context.scene.cellcast.surface_scene
        layout.label(text=f"{surfaces.name}, rendered by {surface_composite.engine_name(surfaces)}", icon="SCENE_DATA")
        for group, name in surface_composite.SHOWN_SETTINGS.get(surfaces.render.engine, ()):
            layout.prop(getattr(surfaces, group), name)
        layout.operator("cellcast.composite_surfaces_remove")


class CELLCAST_PT_sampling(EnginePanel, bpy.types.Panel):
    # Where Cycles keeps its samples (Render > Sampling).
    bl_label = "Sampling"
    bl_context = "render"

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        settings = context.scene.cellcast
        layout.prop(settings, "samples", text="Render")
        layout.prop(settings, "use_adaptive_sampling")


class CELLCAST_PT_film(EnginePanel, bpy.types.Panel):
    # Where Cycles and EEVEE keep Transparent; Blender has no generic Film panel to reuse
    # (none lists 'BLENDER_RENDER' in 4.2, 5.0 or 5.1).
    bl_label = "Film"
    bl_context = "render"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        layout.prop(context.scene.render, "filter_size")
        layout.prop(context.scene.render, "film_transparent", text="Transparent")


class CELLCAST_PT_performance(EnginePanel, bpy.types.Panel):
    # Where Cycles keeps Threads (Render > Performance > Threads).
    bl_label = "Performance"
    bl_context = "render"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        pass  # a heading: its sub-panels draw, as Cycles' Performance panel


class CELLCAST_PT_threads(EnginePanel, bpy.types.Panel):
    # Blender's own setting, as Cycles draws it; `blender -t N` shows here as Fixed, N
    # (export/render_options.render_threads reads it for F12 and the viewport).
    bl_label = "Threads"
    bl_context = "render"
    bl_parent_id = "CELLCAST_PT_performance"

    def draw(self, context):
        layout = split_layout(self.layout)
        render = context.scene.render
        column = layout.column()
        column.prop(render, "threads_mode")
        sub = column.column(align=True)
        sub.enabled = render.threads_mode == "FIXED"
        sub.prop(render, "threads")


class CELLCAST_PT_passes(EnginePanel, bpy.types.Panel):
    bl_label = "Passes"
    bl_context = "view_layer"

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        view_layer = context.view_layer
        column = layout.column(heading="Include", align=True)
        column.prop(view_layer, "use_pass_z", text="Depth")
        column.prop(view_layer.cellcast, "use_pass_cells", text="Cells Traversed")
        column.prop(view_layer.cellcast, "use_pass_failed", text="Failed Traversal")
        column.prop(view_layer.cellcast, "use_pass_legend", text="Legend")


class VolumePanel(PropertiesPanel):
    """A panel of a volume object's Object Data tab (where Blender's Volume objects keep their
    file, grids and render settings), shown whatever the engine, so a volume can be set up
    before switching to Cellcast."""

    bl_context = "data"

    @classmethod
    def poll(cls, context):
        return active_volume(context) is not None


class CELLCAST_PT_volume(VolumePanel, bpy.types.Panel):
    bl_label = "Cellcast Volume"

    def draw(self, context):
        layout = split_layout(self.layout)
        settings = context.object.cellcast
        layout.prop(settings, "source", expand=True)
        if settings.source == "DEMO":
            layout.prop(settings, "demo_resolution")
            return
        # The file across the whole width, without a label, as Blender's Volume objects show
        # theirs: split, a narrow editor showed "/wor…" (a path field shows its start).
        row = full_width(layout).row(align=True)
        row.prop(settings, "filepath", text="")
        row.operator("cellcast.reload_fields", text="", icon="FILE_REFRESH")
        if is_frame_sequence(context.object):  # a '#' sequence or a file of time steps
            layout.prop(settings, "frame_offset")
            if not is_sequence(settings.filepath):  # time steps have time values
                layout.prop(settings, "frames_per_time_unit")
                layout.prop(settings, "show_time")
        if settings.block or has_blocks(settings.filepath):
            layout.prop(settings, "block")
        if settings.cgns_base or settings.cgns_solution or settings.filepath.lower().endswith(".cgns"):
            column = layout.column(align=True)
            column.prop(settings, "cgns_base", text="CGNS Base")
            column.prop(settings, "cgns_solution", text="Solution")
        if settings.q_filepath or getattr(format_of(settings.filepath), "reader", None) == "plot3d":
            layout.prop(settings, "q_filepath")
        full_width(layout).prop(settings, "split_tets")


class CELLCAST_PT_clip(VolumePanel, bpy.types.Panel):
    bl_label = "Clip"
    bl_parent_id = "CELLCAST_PT_volume"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        layout = split_layout(self.layout)
        settings = context.object.cellcast
        layout.prop(settings, "clip_object")
        column = full_width(layout)
        column.active = settings.clip_object is not None
        column.prop(settings, "clip_shade_cut_face")


class CELLCAST_PT_field(VolumePanel, bpy.types.Panel):
    bl_label = "Field"
    bl_parent_id = "CELLCAST_PT_volume"

    def draw(self, context):
        layout = split_layout(self.layout)
        settings = context.object.cellcast
        if not settings.fields and not settings.field:
            # export/transfer_functions.colour_mapping: the ramp's top colour and opacity.
            wrapped_label(
                layout, context, "No fields: rendered as a uniform medium (the ramp's top colour and opacity)", "INFO"
            )
            return
        layout.prop_search(settings, "field", settings, "fields", text="Field")
        associations = {f.association for f in settings.fields if f.name == settings.field}
        if len(associations) > 1:  # a point and a cell field of one name: the user picks
            layout.row().prop(settings, "field_association", expand=True)
        else:
            labelled_text(layout, context, "Data", settings.field_association.title())
        layout.prop(settings, "scale")
        layout.column(heading="Range").prop(settings, "use_auto_range", text="Automatic")
        if settings.use_auto_range and is_frame_sequence(context.object):
            layout.prop(settings, "range_scope")
        column = layout.column(align=True)
        column.active = not settings.use_auto_range
        column.prop(settings, "range_min")
        column.prop(settings, "range_max")


class CELLCAST_PT_density(VolumePanel, bpy.types.Panel):
    bl_label = "Density"
    bl_parent_id = "CELLCAST_PT_volume"

    def draw(self, context):
        layout = split_layout(self.layout)
        settings = context.object.cellcast
        layout.prop(settings, "density_mode", text="Mode")
        layout.prop(settings, "density")


class CELLCAST_PT_volume_data(VolumePanel, bpy.types.Panel):
    # What the volume's file holds (its mesh is only the volume's boundary).
    bl_label = "Volume Data"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        layout = self.layout
        for label, text, icon in volume_summary(context.object, context.scene.frame_current):
            labelled_text(layout, context, label, text, icon)
        row = layout.row()
        row.operator("cellcast.reload_fields", icon="FILE_REFRESH")
        row.operator("cellcast.load_volume", icon="IMPORT")


class SurfaceMaterialPanel:
    """One of EEVEE's material panels (the other base class), shown for Cellcast as the surfaces
    under the volumes need it, but not for a volume object: a material on its boundary mesh
    does nothing (only Cellcast renders it). Copies rather than EEVEE's own panels, so that the
    poll can leave volume objects out."""

    COMPAT_ENGINES = {ENGINE_ID}

    @classmethod
    def poll(cls, context):
        return active_volume(context) is None and super().poll(context)


class CELLCAST_PT_material_slots(SurfaceMaterialPanel, properties_material.EEVEE_MATERIAL_PT_context_material):
    bl_idname = "CELLCAST_PT_material_slots"  # not its base's, which Blender's class names


class CELLCAST_PT_material_surface(SurfaceMaterialPanel, properties_material.EEVEE_MATERIAL_PT_surface):
    bl_idname = "CELLCAST_PT_material_surface"


class CELLCAST_MT_transfer_function_presets(bpy.types.Menu):
    bl_label = "Colour Map Presets"

    def draw(self, _context):
        self.layout.operator_enum("cellcast.transfer_function_preset", "preset")


class CELLCAST_PT_transfer_function(VolumePanel, bpy.types.Panel):
    bl_label = "Transfer Function"
    bl_parent_id = "CELLCAST_PT_volume"

    def draw(self, context):
        layout = self.layout
        settings = context.object.cellcast
        if settings.color_ramp is None:
            layout.label(text="The transfer function's node group is missing", icon="ERROR")
            layout.operator("cellcast.transfer_function_new", icon="ADD")
            return
        layout.prop(settings, "share_colour_map")
        row = layout.row(align=True)
        row.menu("CELLCAST_MT_transfer_function_presets", text="Presets")
        row.operator("cellcast.transfer_function_invert", text="", icon="ARROW_LEFTRIGHT")
        layout.template_color_ramp(transfer_function.ramp_node(settings.transfer_function), "color_ramp", expand=True)
        opacity = transfer_function.opacity_node(settings.transfer_function)
        if opacity is None:  # a transfer function made before the opacity curve: its ramp's alpha
            layout.operator("cellcast.opacity_curve_separate", icon="FCURVE")
            return
        layout.menu("CELLCAST_MT_opacity_presets", text="Opacity Presets")
        layout.template_curve_mapping(opacity, "mapping")


class CELLCAST_MT_opacity_presets(bpy.types.Menu):
    bl_label = "Opacity Presets"

    def draw(self, _context):
        self.layout.operator_enum("cellcast.opacity_preset", "preset")


class CELLCAST_PT_legend(VolumePanel, bpy.types.Panel):
    bl_label = "Legend"
    bl_parent_id = "CELLCAST_PT_volume"
    bl_options = {"DEFAULT_CLOSED"}

    def draw_header(self, context):
        self.layout.prop(context.object.cellcast, "show_legend", text="")

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        settings = context.object.cellcast
        layout.active = settings.show_legend
        title, units = split_units(settings.field)  # what empty Title and Units stand for
        layout.prop(settings, "legend_title", placeholder=title)
        layout.prop(settings, "legend_units", placeholder=units or "None")
        layout.prop(settings, "legend_orientation", expand=True)
        layout.prop(settings, "legend_format")
        layout.prop(settings, "legend_corner")
        if settings.legend_corner == ANYWHERE:
            layout.prop(settings, "legend_position")
        layout.prop(settings, "legend_size")


classes = (
    CELLCAST_PT_render,
    CELLCAST_PT_sampling,
    CELLCAST_PT_surfaces,
    CELLCAST_PT_film,
    CELLCAST_PT_passes,
    CELLCAST_PT_performance,
    CELLCAST_PT_threads,
    # The Object Data tab: after the mesh's name (Blender's, registered first), before its
    # Animation and Custom Properties (Blender orders those last: bl_order 999 and 1000).
    CELLCAST_PT_volume,
    CELLCAST_PT_field,
    CELLCAST_PT_clip,
    CELLCAST_PT_density,
    CELLCAST_MT_transfer_function_presets,
    CELLCAST_PT_transfer_function,
    CELLCAST_MT_opacity_presets,
    CELLCAST_PT_legend,
    CELLCAST_PT_volume_data,
    CELLCAST_PT_material_slots,
    CELLCAST_PT_material_surface,
)


def _panel_classes(cls=bpy.types.Panel):
    for sub in cls.__subclasses__():
        yield sub
        yield from _panel_classes(sub)


def shows_for_cellcast(name):
    """Whether Blender's generic panel `name` (one listing 'BLENDER_RENDER') shows for Cellcast."""
    if name in _GENERIC_PANELS:
        return True
    return name.startswith(_GENERIC_PANEL_FAMILIES) and not name.startswith(_UNUSED_IN_FAMILIES)


def _made_compatible(panel):
    engines = getattr(panel, "COMPAT_ENGINES", None)
    if not engines:
        return False
    return panel.__name__ in _SURFACE_PANELS or ("BLENDER_RENDER" in engines and shows_for_cellcast(panel.__name__))


def make_generic_panels_compatible():
    for panel in set(_panel_classes()):
        engines = getattr(panel, "COMPAT_ENGINES", None)
        if _made_compatible(panel):
            engines.add(ENGINE_ID)
            _panels_made_compatible.append(panel)


def restore_generic_panels():
    for panel in _panels_made_compatible:
        panel.COMPAT_ENGINES.discard(ENGINE_ID)
    _panels_made_compatible.clear()


def _hidden_for_volumes(poll):
    """A poll that is `poll` (a bound classmethod) but False for a volume object."""

    @classmethod
    def hidden_for_volumes(cls, context):
        return active_volume(context) is None and poll.__func__(cls, context)

    return hidden_for_volumes


def hide_mesh_panels_for_volumes():
    """Wrap the poll of each of Blender's mesh panels that do nothing for a volume (as add-ons
    wrap Blender's panels: the class's own poll kept, put back on unregister)."""
    for name in _MESH_PANELS_HIDDEN_FOR_VOLUMES:
        panel = getattr(properties_data_mesh, name, None)
        if panel is None or panel in _polls_wrapped:
            continue
        _polls_wrapped[panel] = panel.__dict__.get("poll")
        panel.poll = _hidden_for_volumes(panel.poll)


def restore_mesh_panels():
    for panel, poll in _polls_wrapped.items():
        if poll is None:
            del panel.poll  # it inherited its poll (MeshButtonsPanel's)
        else:
            panel.poll = poll
    _polls_wrapped.clear()


def register():
    for cls in classes:
        bpy.utils.register_class(cls)
    make_generic_panels_compatible()
    hide_mesh_panels_for_volumes()


def unregister():
    restore_mesh_panels()
    restore_generic_panels()
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
