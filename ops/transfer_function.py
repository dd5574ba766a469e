"""Operators that edit a volume object's transfer function (colour map presets,
inversion, a new one in place of a deleted one) and make the scene show its colours faithfully."""

import bpy
from bpy.props import EnumProperty

from ..volume_object import colormaps, colour_management, transfer_function
from ..volume_object.blender_objects import active_volume


def _volume_ramp(context):
    obj = active_volume(context)
    return obj.cellcast.color_ramp if obj is not None else None


class CELLCAST_OT_transfer_function_preset(bpy.types.Operator):
    """Give the transfer function a preset colour map, keeping its opacity"""

    bl_idname = "cellcast.transfer_function_preset"
    bl_label = "Colour Map Preset"
    bl_options = {'REGISTER', 'UNDO'}

    preset: EnumProperty(
        name="Preset",
        items=[(key, label, f"Matplotlib's {label.lower()} colour map") for key, label in colormaps.COLORMAPS.items()],
    )

    @classmethod
    def poll(cls, context):
        return _volume_ramp(context) is not None

    def execute(self, context):
        transfer_function.apply_preset(_volume_ramp(context), self.preset)
        return {'FINISHED'}


class CELLCAST_OT_transfer_function_invert(bpy.types.Operator):
    """Reverse the transfer function's colours, keeping its opacity"""

    bl_idname = "cellcast.transfer_function_invert"
    bl_label = "Invert Colours"
    bl_options = {'REGISTER', 'UNDO'}

    @classmethod
    def poll(cls, context):
        return _volume_ramp(context) is not None

    def execute(self, context):
        transfer_function.invert_colors(_volume_ramp(context))
        return {'FINISHED'}


class CELLCAST_OT_transfer_function_new(bpy.types.Operator):
    """Give the volume a new transfer function (viridis, opacity rising linearly), in place of a missing one"""

    bl_idname = "cellcast.transfer_function_new"
    bl_label = "New Transfer Function"
    bl_options = {'REGISTER', 'UNDO'}

    @classmethod
    def poll(cls, context):
        obj = active_volume(context)
        return obj is not None and obj.cellcast.color_ramp is None

    def execute(self, context):
        obj = context.object
        obj.cellcast.transfer_function = transfer_function.new_transfer_function(f"{obj.name} Transfer Function")
        return {'FINISHED'}


class CELLCAST_OT_faithful_colours(bpy.types.Operator):
    """Show the colour maps' colours exactly: the Standard view transform, no look, no exposure, gamma or curves"""

    bl_idname = "cellcast.faithful_colours"
    bl_label = "Faithful Colours"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context):
        colour_management.set_faithful_colours(context.scene)
        return {'FINISHED'}
