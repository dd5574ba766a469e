"""Operators that edit a volume object's transfer function (colour map presets,
inversion, a new one in place of a deleted one) and make the scene show its colours faithfully."""

import bpy
from bpy.props import EnumProperty, FloatProperty

from ..volume_object import colormaps, colour_management, opacity_curves, transfer_function
from ..volume_object.blender_objects import active_volume


def _volume_ramp(context):
    obj = active_volume(context)
    return obj.cellcast.color_ramp if obj is not None else None


class CELLCAST_OT_transfer_function_preset(bpy.types.Operator):
    """Give the transfer function a preset colour map, keeping its opacity"""

    bl_idname = "cellcast.transfer_function_preset"
    bl_label = "Colour Map Preset"
    bl_options = {"REGISTER", "UNDO"}

    preset: EnumProperty(
        name="Preset",
        items=[(key, label, f"Matplotlib's {label.lower()} colour map") for key, label in colormaps.COLORMAPS.items()],
    )

    @classmethod
    def poll(cls, context):
        return _volume_ramp(context) is not None

    def execute(self, context):
        transfer_function.apply_preset(_volume_ramp(context), self.preset)
        return {"FINISHED"}


class CELLCAST_OT_transfer_function_invert(bpy.types.Operator):
    """Reverse the transfer function's colours, keeping its opacity"""

    bl_idname = "cellcast.transfer_function_invert"
    bl_label = "Invert Colours"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return _volume_ramp(context) is not None

    def execute(self, context):
        transfer_function.invert_colors(_volume_ramp(context))
        return {"FINISHED"}


class CELLCAST_OT_opacity_preset(bpy.types.Operator):
    """Give the opacity curve a preset shape, keeping the colour map"""

    bl_idname = "cellcast.opacity_preset"
    bl_label = "Opacity Preset"
    bl_options = {"REGISTER", "UNDO"}

    preset: EnumProperty(name="Preset", items=[(key, *text) for key, text in opacity_curves.PRESETS.items()])
    value: FloatProperty(
        name="Value",
        description="The field value of a tent's peak or a step's rise (opening: the middle of the volume's range)",
    )
    width: FloatProperty(
        name="Width",
        description="A tent's half-width, a fraction of the range",
        default=0.1,
        min=0.001,
        max=1.0,
        subtype="FACTOR",
    )
    level: FloatProperty(
        name="Opacity",
        description="The opacity of the tent's peak, the step's top, the ramp's top, or everywhere (flat)",
        default=1.0,
        min=0.0,
        max=1.0,
        subtype="FACTOR",
    )

    @classmethod
    def poll(cls, context):
        return _volume_ramp(context) is not None

    def invoke(self, context, _event):
        if not self.properties.is_property_set("value"):
            settings = active_volume(context).cellcast
            self.value = (settings.range_min + settings.range_max) / 2
        return self.execute(context)

    def execute(self, context):
        settings = active_volume(context).cellcast
        position = opacity_curves.position_of(self.value, (settings.range_min, settings.range_max), settings.scale)
        points = opacity_curves.preset_points(self.preset, position, self.width, self.level)
        transfer_function.set_opacity_points(transfer_function.opacity_curve(settings.transfer_function), points)
        settings.id_data.update_tag()  # the render reads the curve from the evaluated object
        return {"FINISHED"}


class CELLCAST_OT_opacity_curve_separate(bpy.types.Operator):
    """Move the colour ramp's opacity into an opacity curve of its own (a transfer function made before the curve)"""

    bl_idname = "cellcast.opacity_curve_separate"
    bl_label = "Separate Opacity Curve"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        obj = active_volume(context)
        return (
            obj is not None
            and obj.cellcast.color_ramp is not None
            and transfer_function.opacity_node(obj.cellcast.transfer_function) is None
        )

    def execute(self, context):
        transfer_function.opacity_curve(context.object.cellcast.transfer_function)
        return {"FINISHED"}


class CELLCAST_OT_transfer_function_new(bpy.types.Operator):
    """Give the volume a new transfer function (viridis, the default opacity curve), in place of a missing one"""

    bl_idname = "cellcast.transfer_function_new"
    bl_label = "New Transfer Function"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        obj = active_volume(context)
        return obj is not None and obj.cellcast.color_ramp is None

    def execute(self, context):
        obj = context.object
        obj.cellcast.transfer_function = transfer_function.new_transfer_function(f"{obj.name} Transfer Function")
        return {"FINISHED"}


class CELLCAST_OT_faithful_colours(bpy.types.Operator):
    """Show the colour maps' colours: through the inverse of the view transform for the volumes alone, or the Standard view transform for the whole scene"""

    bl_idname = "cellcast.faithful_colours"
    bl_label = "Faithful Colours"
    bl_options = {"REGISTER", "UNDO"}

    scope: EnumProperty(name="Scope", items=colour_management.FAITHFUL_SCOPES, default="VOLUMES")

    def execute(self, context):
        colour_management.set_faithful_colours(context.scene, self.scope)
        return {"FINISHED"}
