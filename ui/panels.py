"""Cellcast's panels (render settings, passes, volume object, transfer function), and the
Blender panels that Cellcast reuses."""

import bpy

from ..ids import ENGINE_ID
from ..volume_object import transfer_function

# Blender's generic panels list 'BLENDER_RENDER' in COMPAT_ENGINES (the EEVEE id changed
# between 4.x and 5.x, that one did not). Of those, these make no sense for Cellcast:
# it renders no lights, materials, Freestyle lines, Grease Pencil or stereo views.
_UNUSED_PANEL_PREFIXES = (
    "DATA_PT_light", "DATA_PT_spot", "DATA_PT_cone", "NODE_DATA_PT_light", "DATA_PT_lightprobe",
    "MATERIAL_PT_freestyle", "EEVEE_MATERIAL_PT", "RENDER_PT_freestyle", "VIEWLAYER_PT_freestyle",
    "RENDER_PT_gpencil", "RENDER_PT_grease_pencil", "RENDER_PT_stereoscopy", "DATA_PT_camera_stereoscopy",
)

_panels_made_compatible = []


class PropertiesPanel:
    """What every Cellcast panel of the Properties editor shares (as Cycles' base panel)."""

    bl_space_type = 'PROPERTIES'
    bl_region_type = 'WINDOW'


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
        layout.prop(context.scene.render, "film_transparent", text="Transparent Film")
        surfaces = settings.surface_scene
        if surfaces is None:
            layout.operator_menu_enum("cellcast.composite_surfaces", "engine", text="Composite over Surfaces")
        else:
            layout.label(text=f"Surfaces: {surfaces.name} ({surfaces.render.engine.title()})", icon='SCENE_DATA')
            layout.operator("cellcast.composite_surfaces_remove")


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


class CELLCAST_PT_volume(PropertiesPanel, bpy.types.Panel):
    bl_label = "Cellcast Volume"
    bl_context = "object"

    # Shown whatever the engine, so a volume can be set up before switching to Cellcast.
    @classmethod
    def poll(cls, context):
        return context.object is not None and context.object.cellcast.is_volume

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        settings = context.object.cellcast
        layout.prop(settings, "source")
        if settings.source == 'FILE':
            row = layout.row(align=True)
            row.prop(settings, "filepath")
            row.operator("cellcast.reload_fields", text="", icon='FILE_REFRESH')
            if "#" in settings.filepath:
                layout.prop(settings, "frame_offset")
            layout.prop(settings, "q_filepath")
            layout.prop(settings, "split_tets")
        else:
            layout.prop(settings, "demo_resolution")
        row = layout.row()
        row.prop_search(settings, "field", settings, "fields")
        row.label(text=settings.field_association.title())
        layout.prop(settings, "use_auto_range")
        column = layout.column(align=True)
        column.active = not settings.use_auto_range
        column.prop(settings, "range_min")
        column.prop(settings, "range_max")
        layout.prop(settings, "density")


class CELLCAST_MT_transfer_function_presets(bpy.types.Menu):
    bl_label = "Colour Map Presets"

    def draw(self, _context):
        self.layout.operator_enum("cellcast.transfer_function_preset", "preset")


class CELLCAST_PT_transfer_function(PropertiesPanel, bpy.types.Panel):
    bl_label = "Transfer Function"
    bl_context = "object"
    bl_parent_id = "CELLCAST_PT_volume"

    def draw(self, context):
        layout = self.layout
        settings = context.object.cellcast
        if settings.color_ramp is None:
            layout.label(text="The transfer function's node group is missing", icon='ERROR')
            return
        row = layout.row(align=True)
        row.menu("CELLCAST_MT_transfer_function_presets", text="Presets")
        row.operator("cellcast.transfer_function_invert", text="", icon='ARROW_LEFTRIGHT')
        layout.template_color_ramp(transfer_function.ramp_node(settings.transfer_function), "color_ramp", expand=True)


classes = (
    CELLCAST_PT_render,
    CELLCAST_PT_passes,
    CELLCAST_PT_volume,
    CELLCAST_MT_transfer_function_presets,
    CELLCAST_PT_transfer_function,
)


def make_generic_panels_compatible():
    for panel in bpy.types.Panel.__subclasses__():
        engines = getattr(panel, "COMPAT_ENGINES", None)
        if engines and 'BLENDER_RENDER' in engines and not panel.__name__.startswith(_UNUSED_PANEL_PREFIXES):
            engines.add(ENGINE_ID)
            _panels_made_compatible.append(panel)


def restore_generic_panels():
    for panel in _panels_made_compatible:
        panel.COMPAT_ENGINES.discard(ENGINE_ID)
    _panels_made_compatible.clear()


def register():
    for cls in classes:
        bpy.utils.register_class(cls)
    make_generic_panels_compatible()


def unregister():
    restore_generic_panels()
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
