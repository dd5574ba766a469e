"""Add > Volume Mesh: the generated demo volume, so a new user sees a volume at once."""

import bpy
from bpy.props import IntProperty

from ..volume_data import demo_volume
from ..volume_object.blender_objects import new_volume_object


class CELLCAST_OT_add_demo_volume(bpy.types.Operator):
    """Add the Cellcast demo volume: a tetrahedral cube with two smooth blobs"""

    bl_idname = "cellcast.add_demo_volume"
    bl_label = "Volume Mesh"
    bl_options = {"REGISTER", "UNDO"}

    resolution: IntProperty(
        name="Resolution",
        description="Hexahedra along each side of the grid (each split into 5 tetrahedra)",
        default=16,
        min=2,
        max=128,
    )

    def execute(self, context):
        volume = demo_volume(self.resolution)

        def configure(settings):
            settings.source = "DEMO"
            settings.demo_resolution = self.resolution
            # The density is the default relative one, as for an imported file: seen from a
            # side, alpha reaches about 0.82 (the old absolute 4 per unit, 13.9 relative,
            # was nearly opaque).

        obj = new_volume_object(context, "Volume Mesh", volume, configure)
        obj.location = context.scene.cursor.location
        return {"FINISHED"}


def menu_add(self, _context):
    self.layout.operator(CELLCAST_OT_add_demo_volume.bl_idname, text="Volume Mesh", icon="OUTLINER_OB_VOLUME")
