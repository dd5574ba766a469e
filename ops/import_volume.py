"""File > Import > Unstructured Volume, re-reading a volume object's fields, and loading its
core mesh ahead of a render."""

import os

import bpy
from bpy.props import BoolProperty, EnumProperty, StringProperty
from bpy_extras.io_utils import ImportHelper

from ..export.errors import SceneError
from ..export.volume_meshes import cached_mesh, read_object_volume
from ..export.volume_summary import byte_size
from ..volume_data import ReaderError, read_volume
from ..volume_data.frame_sequences import frame_sequence
from ..volume_data.readers import has_blocks, time_steps, vtm_blocks
from ..volume_data.readers.formats import file_patterns
from ..volume_object import colour_management, framing, volume_files
from ..volume_object.blender_objects import active_volume, describe_volume, new_volume_object
from ..volume_object.read_settings import READ_SETTINGS
from . import surface_composite

# The formats the bundled readers read (the readers' own table), and only those.
FILE_PATTERNS = file_patterns()

def _stored_path(path, relative):
    # Like images and VDB volumes: relative to the .blend ('//') once there is a .blend.
    return bpy.path.relpath(path) if relative and bpy.data.is_saved else path


class CELLCAST_OT_import_volume(bpy.types.Operator, ImportHelper):
    """Import a volume mesh as an object showing its boundary, rendered by Cellcast"""

    bl_idname = "cellcast.import_volume"
    bl_label = "Import Unstructured Volume"
    bl_options = {'REGISTER', 'UNDO'}

    filename_ext = ""
    filter_glob: StringProperty(default=FILE_PATTERNS, options={'HIDDEN'})
    q_filepath: StringProperty(
        name="Q File",
        description="PLOT3D solution file; empty finds the grid's usual neighbour (wingxyz.bin -> wingq.bin)",
        subtype='FILE_PATH', options=volume_files.PATH_OPTIONS,
    )
    split_tets: BoolProperty(**READ_SETTINGS["split_tets"])
    use_sequence: BoolProperty(
        name="Frame Sequence",
        description="A numbered file (name_0001.vtu) with numbered siblings is read one file per frame, "
                    "its first file at the scene's start frame (a .pvd's time steps are always one per frame, "
                    "its first step at the start frame)",
        default=True,
    )
    cgns_base: StringProperty(**READ_SETTINGS["cgns_base"])
    cgns_solution: StringProperty(**READ_SETTINGS["cgns_solution"])
    vtm_blocks: EnumProperty(
        name="Blocks",
        description="What a VTK multiblock (.vtm) file becomes",
        items=[
            ('OBJECTS', "One Object per Block", "Each block holding cells becomes an object, named after it"),
            ('MERGED', "Merged", "Every block in one volume object"),
        ],
        default='OBJECTS',
    )
    relative_path: BoolProperty(
        name="Relative Path",
        description="Store the file's path relative to the .blend file",
        default=True,
    )
    faithful_colours: BoolProperty(
        name="Faithful Colours",
        description="Set the scene's view transform to Standard (no look, exposure, gamma or curves), so that "
                    "the picture shows the colour map's colours exactly; Blender's default AgX shifts them",
        default=True,
    )

    frame_camera: BoolProperty(
        name="Frame Camera",
        description="Aim the scene's camera at the volume when it does not see it whole, "
                    "and add a camera when the scene has none",
        default=True,
    )

    composite_surfaces: BoolProperty(
        name="Composite over Surfaces",
        description="When the camera's rays through the volume meet surfaces of the scene, render those with "
                    "Cycles (preview samples, denoised) and composite the volume over them, so that F12 shows "
                    "the surfaces that cut the volume (Render Properties > Cellcast)",
        default=True,
    )

    def execute(self, context):
        path = os.path.abspath(bpy.path.abspath(self.filepath))
        q_path = os.path.abspath(bpy.path.abspath(self.q_filepath)) if self.q_filepath else None
        # Read everything before creating anything, so that a failure leaves the scene unchanged.
        try:
            separate = os.path.isfile(path) and has_blocks(path) and self.vtm_blocks == 'OBJECTS'
            blocks = [block.name for block in vtm_blocks(path)] if separate else [None]
            cgns = {"base": self.cgns_base or None, "solution": self.cgns_solution or None}
            volumes = [read_volume(path, tets=self.split_tets, q_path=q_path, block=block, **cgns) for block in blocks]
            steps = time_steps(path)
        except ReaderError as error:
            self.report({'ERROR'}, str(error))
            return {'CANCELLED'}
        for warning in (w for volume in volumes for w in volume.warnings):
            self.report({'WARNING'}, warning)
        sequence = frame_sequence(path) if self.use_sequence else None

        def configure(settings, block):
            settings.source = 'FILE'
            if sequence:
                pattern, first_number = sequence
                settings.filepath = _stored_path(pattern, self.relative_path)
                settings.frame_offset = first_number - context.scene.frame_start
            else:
                settings.filepath = _stored_path(path, self.relative_path)
                if steps:  # step 0 at the scene's start frame
                    settings.frame_offset = -context.scene.frame_start
            settings.q_filepath = _stored_path(q_path, self.relative_path) if q_path else ""
            settings.split_tets = self.split_tets
            settings.block = block or ""
            settings.cgns_base, settings.cgns_solution = self.cgns_base, self.cgns_solution

        stem = os.path.splitext(os.path.basename(path))[0]
        objects = []
        for block, volume in zip(blocks, volumes):
            name = f"{stem} {block}" if block else stem
            obj = new_volume_object(context, name, volume, lambda settings: configure(settings, block))
            objects.append(obj)
            framed = framing.frame_volume(context, obj) if self.frame_camera else None
            if framed:
                self.report({'INFO'}, framed)
            self.report({'INFO'}, f"Imported {name}: {volume.n_cells:,} cells, "
                                  f"fields: {', '.join(volume.field_names) or 'none'}")
        if self.faithful_colours:
            colour_management.set_faithful_colours(context.scene)
        if self.composite_surfaces:
            self._composite_if_surfaces_meet(context, objects)
        return {'FINISHED'}

    def _composite_if_surfaces_meet(self, context, objects):
        scene = context.scene
        if scene.cellcast.surface_scene is None and any(surface_composite.surfaces_meet_volume(context, obj)
                                                        for obj in objects):
            surfaces = surface_composite.composite_over_surfaces(scene, 'CYCLES')
            self.report({'INFO'}, f"The volume meets the scene's surfaces: they render with Cycles in scene "
                                  f"{surfaces.name!r}, composited under the volume (Render Properties > Cellcast)")


class CELLCAST_OT_reload_fields(bpy.types.Operator):
    """Re-read the volume's file (the current frame's) and list the fields and cells it has"""

    bl_idname = "cellcast.reload_fields"
    bl_label = "Reload Fields"
    bl_options = {'REGISTER', 'UNDO'}

    @classmethod
    def poll(cls, context):
        obj = active_volume(context)
        return obj is not None and obj.cellcast.source == 'FILE'

    def execute(self, context):
        obj = context.object
        try:
            volume = read_object_volume(obj, context.scene.frame_current)
        except SceneError as error:
            self.report({'ERROR'}, str(error))
            return {'CANCELLED'}
        for warning in volume.warnings:
            self.report({'WARNING'}, warning)
        describe_volume(obj.cellcast, volume)
        return {'FINISHED'}


class CELLCAST_OT_load_volume(bpy.types.Operator):
    """Build the volume's core mesh for the current frame, as a render would, to see its memory"""

    bl_idname = "cellcast.load_volume"
    bl_label = "Load"

    @classmethod
    def poll(cls, context):
        return active_volume(context) is not None

    def execute(self, context):
        try:
            entry = cached_mesh(context.object, context.scene.frame_current)
        except SceneError as error:
            self.report({'ERROR'}, str(error))
            return {'CANCELLED'}
        size = byte_size(sum(entry.mesh.info()["bytes"].values()))
        self.report({'INFO'}, f"Loaded {context.object.name!r}: {size} in the core")
        return {'FINISHED'}


def menu_import(self, _context):
    self.layout.operator(CELLCAST_OT_import_volume.bl_idname, text="Unstructured Volume")
