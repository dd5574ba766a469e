"""File > Import > Unstructured Volume, re-reading a volume object's fields, and loading its
core mesh ahead of a render."""

import os

import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, StringProperty
from bpy_extras.io_utils import ImportHelper

from ..export.volume_meshes import cached_mesh
from ..messages import SceneError, byte_size
from ..volume_data import ReaderError, read_volume
from ..volume_data.frame_sequences import frame_files, frame_sequence, is_run_of_one_mesh, is_sequence, step_frames
from ..volume_data.readers import has_blocks, plot3d_files, read_vtm_blocks, time_steps
from ..volume_data.readers.formats import file_patterns, reader_of
from ..volume_object import colour_management, framing, volume_files
from ..volume_object.blender_objects import active_volume, describe_volume, new_volume_object
from ..volume_object.frame_reads import read_object_volume
from ..volume_object.read_settings import READ_SETTINGS
from . import surface_composite

# The formats the bundled readers read (the readers' own table), and only those.
FILE_PATTERNS = file_patterns()
# File > Import's entry, named as Blender names its own ("Wavefront (.obj)"): the best-known
# of those formats, the rest in the dialog's filter.
MENU_LABEL = "Unstructured Volume (.vtu, .vtk, .cgns, …)"


def dialog_sections(path):
    """The import dialog's foldable sections of options for the file `path`: each format's
    own options only for its files."""
    reader = reader_of(path)  # a Genesis .g is no PLOT3D grid
    own = {"cgns": "CGNS", "vtm": "Blocks", "plot3d": "PLOT3D"}.get(reader)
    return ("Volume", own, "Scene") if own else ("Volume", "Scene")


def found_q_file(path):
    """What the dialog says of the Q file a PLOT3D grid's import reads when none is chosen."""
    try:
        grid, solution = plot3d_files(path)
    except ReaderError as error:
        return str(error)
    if solution is None:
        return "No Q file found beside the grid"
    if os.path.samefile(solution, path):
        return f"A Q file: its grid found beside it, {grid.name}"
    return f"Found beside the grid: {solution.name}"


def _stored_path(path, relative):
    # Like images and VDB volumes: relative to the .blend ('//') once there is a .blend.
    return bpy.path.relpath(path) if relative and bpy.data.is_saved else path


def _frames_spanned(sequence, steps, frames_per_time_unit):
    """How many frames a time series spans: a '#' sequence's file numbers from its first to its
    last, or a file's time steps (frame_sequences.step_frames); 1 for a single volume."""
    if sequence:
        numbers = [number for number, _ in frame_files(sequence[0])]
        return numbers[-1] - numbers[0] + 1
    return step_frames(steps, frames_per_time_unit) if steps else 1


class CELLCAST_OT_import_volume(bpy.types.Operator, ImportHelper):
    """Import a volume mesh as an object showing its boundary, rendered by Cellcast"""

    bl_idname = "cellcast.import_volume"
    bl_label = "Import Unstructured Volume"
    bl_options = {"REGISTER", "UNDO"}

    filename_ext = ""
    filter_glob: StringProperty(default=FILE_PATTERNS, options={"HIDDEN"})
    q_filepath: StringProperty(
        name="Q File",
        description="PLOT3D solution file; empty finds the grid's usual neighbour (wingxyz.bin -> wingq.bin), "
        "which becomes the object's Q File",
        subtype="FILE_PATH",
        options=volume_files.PATH_OPTIONS,
    )
    split_tets: BoolProperty(**READ_SETTINGS["split_tets"])
    use_sequence: BoolProperty(
        name="Sequence",
        description="Read a numbered file (name_0001.vtu) and its numbered neighbours one file per frame, the "
        "first at the scene's start frame; unticked, the file is read alone whatever its name. Ticked "
        "by default only when the next (or previous) number's file holds the same mesh: the same cell "
        "count and fields (a .pvd's or an Exodus file's time steps are always one per frame)",
        default=False,
        options={"SKIP_SAVE"},  # never the last import's choice: each file's default comes from its neighbours
    )
    # The file whose neighbours set the dialog's Sequence default (see check).
    sequence_checked_for: StringProperty(options={"HIDDEN", "SKIP_SAVE"})
    cgns_base: StringProperty(**READ_SETTINGS["cgns_base"])
    cgns_solution: StringProperty(**READ_SETTINGS["cgns_solution"])
    vtm_blocks: EnumProperty(
        name="Blocks",
        description="What a VTK multiblock (.vtm) file becomes",
        items=[
            ("OBJECTS", "One Object per Block", "Each block holding cells becomes an object, named after it"),
            ("MERGED", "Merged", "Every block in one volume object"),
        ],
        default="OBJECTS",
    )
    relative_path: BoolProperty(
        name="Relative Path",
        description="Store the file's path relative to the .blend file",
        default=True,
    )
    faithful_colours: EnumProperty(
        name="Faithful Colours",
        description="Make the picture show the colour maps' own colours (Blender's default AgX view transform "
        "shifts them)",
        items=[
            (
                "AUTOMATIC",
                "Automatic",
                "Volumes Only when the volume is composited over the scene's surfaces (their view transform "
                "kept), else Whole Scene (Standard)",
            ),
            *colour_management.FAITHFUL_SCOPES,
            ("NONE", "Off", "Leave the scene's colour management as it is"),
        ],
        default="AUTOMATIC",
    )

    set_frame_range: BoolProperty(
        name="Set Frame Range",
        description="Make the scene's frame range span a time series' steps (a sequence's files, a .pvd's or an "
        "Exodus file's time steps), from its start frame",
        default=True,
    )
    frames_per_time_unit: FloatProperty(
        name="Frames per Time Unit",
        description="Place a file's time steps by their time values: this many frames per unit of time from the "
        "first step; 0: one step per frame",
        default=0.0,
        min=0.0,
        soft_max=1000.0,
    )

    frame_camera: BoolProperty(
        name="Frame Camera",
        description="Aim the scene's camera at the volume, keeping its orientation, when it does not see it "
        "whole or shows it over less than 60% of the frame's width and height (it then fills 85%), "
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

    # Options by what they concern, foldable as Blender's importers show theirs (layout.panel,
    # Blender 4.1+); a format's own options only while one of its files is chosen.
    # Check boxes take the full width, their label beside them (split, a label as long as
    # "Composite over Surfaces" is cut in the file browser's side bar); the others are split.
    _SECTION_OPTIONS = {
        "Volume": (
            ("use_sequence", None),
            ("frames_per_time_unit", None),
            ("split_tets", None),
            ("relative_path", None),
        ),
        "CGNS": (("cgns_base", "Base"), ("cgns_solution", "Solution")),
        "Blocks": (("vtm_blocks", "Blocks"),),
        "PLOT3D": (("q_filepath", None),),
        "Scene": (
            ("set_frame_range", None),
            ("frame_camera", None),
            ("faithful_colours", None),
            ("composite_surfaces", None),
        ),
    }

    def draw(self, context):
        path = self._paths()[0]
        for section in dialog_sections(path):
            header, body = self.layout.panel(f"CELLCAST_import_{section.lower()}")
            header.label(text=section)
            if body is None:  # folded
                continue
            body.use_property_decorate = False
            for name, text in self._SECTION_OPTIONS[section]:
                row = body.row()
                row.use_property_split = not isinstance(getattr(self, name), bool)
                row.prop(self, name, **({"text": text} if text else {}))
            if section == "PLOT3D" and not self.q_filepath and os.path.isfile(path):
                body.label(text=found_q_file(path), icon="INFO")

    def _paths(self):
        path = os.path.abspath(bpy.path.abspath(self.filepath))
        return path, os.path.abspath(bpy.path.abspath(self.q_filepath)) if self.q_filepath else None

    def _read(self, path, q_path, block=None):
        cgns = {"base": self.cgns_base or None, "solution": self.cgns_solution or None}
        return read_volume(path, tets=self.split_tets, q_path=q_path, block=block, **cgns)

    def _blocks(self, path, q_path):
        """([(block name or None, volume)] the import makes objects of, notes of what it skipped)."""
        if os.path.isfile(path) and has_blocks(path) and self.vtm_blocks == "OBJECTS":
            return read_vtm_blocks(path, tets=self.split_tets)
        return [(None, self._read(path, q_path))], []

    def _is_run(self, path, q_path, block, volume):
        return is_run_of_one_mesh(path, volume, lambda file: self._read(file, q_path, block))

    def check(self, context):
        # The file browser calls this when the chosen file changes: Sequence follows the new
        # file's neighbours (the user's tick stands until another file is chosen).
        changed = super().check(context)
        path, q_path = self._paths()
        if path == self.sequence_checked_for:
            return changed
        self.sequence_checked_for = path
        try:
            block, volume = self._blocks(path, q_path)[0][0] if frame_sequence(path) else (None, None)
            self.use_sequence = volume is not None and self._is_run(path, q_path, block, volume)
        except (ReaderError, OSError):
            self.use_sequence = False  # the import itself will say what is wrong with the file
        return True

    def execute(self, context):
        path, q_path = self._paths()
        chosen_q = q_path
        stem = os.path.splitext(os.path.basename(path))[0]  # the file chosen names the object (a Q file too)
        # Read everything before creating anything, so that a failure leaves the scene unchanged.
        try:
            found_q = None
            if q_path is None and reader_of(path) == "plot3d":
                # The pair the reader finds, recorded as if chosen (a chosen Q file's grid as
                # the File): the files travel to a render farm only when the object holds both.
                grid, solution = plot3d_files(path)
                found_q = str(solution) if solution and str(solution) != path else None
                path, q_path = str(grid), str(solution) if solution else None
            named, notes = self._blocks(path, q_path)
            steps = time_steps(path)
            if self.properties.is_property_set("use_sequence"):
                wanted = self.use_sequence
            else:  # not chosen (a script, or a dialog that never checked): the file's neighbours decide
                wanted = self._is_run(path, q_path, *named[0])
        except ReaderError as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        for warning in notes + [w for _, volume in named for w in volume.warnings]:
            self.report({"WARNING"}, warning)
        sequence = frame_sequence(path) if wanted else None
        if sequence:  # each frame's grid finds its own Q file when it is read
            q_path, found_q = chosen_q, None
        if not sequence and is_sequence(path):
            # The object keeps a sequence as its '#' pattern (volume_files.py), so a file of its own
            # whose name has a '#' would be read as one: refused rather than rendering another file.
            self.report(
                {"ERROR"},
                f"{path}: its name has a '#', which Cellcast reads as a frame sequence's "
                f"number; rename the file to import it alone",
            )
            return {"CANCELLED"}
        if sequence:
            self.report(
                {"INFO"},
                f"{os.path.basename(sequence[0])}: a sequence of {len(frame_files(sequence[0]))} files, one per frame",
            )
        elif frame_sequence(path):
            self.report(
                {"INFO"},
                f"{os.path.basename(path)} read alone (tick Sequence to read its numbered neighbours one per frame)",
            )
        if found_q:
            self.report({"INFO"}, f"Q File: {os.path.basename(found_q)}, found beside the grid")

        def configure(settings, block):
            settings.source = "FILE"
            if sequence:
                pattern, first_number = sequence
                settings.filepath = _stored_path(pattern, self.relative_path)
                settings.frame_offset = first_number - context.scene.frame_start
            else:
                settings.filepath = _stored_path(path, self.relative_path)
                if steps:  # step 0 at the scene's start frame
                    settings.frame_offset = -context.scene.frame_start
                    settings.frames_per_time_unit = self.frames_per_time_unit
            settings.q_filepath = _stored_path(q_path, self.relative_path) if q_path else ""
            settings.split_tets = self.split_tets
            settings.block = block or ""
            settings.cgns_base, settings.cgns_solution = self.cgns_base, self.cgns_solution

        objects = []
        for block, volume in named:
            name = f"{stem} {block}" if block else stem
            objects.append(new_volume_object(context, name, volume, lambda settings: configure(settings, block)))
            self.report(
                {"INFO"},
                f"Imported {name}: {volume.n_cells:,} cells, fields: {', '.join(volume.field_names) or 'none'}",
            )
        frames = _frames_spanned(sequence, steps, self.frames_per_time_unit)
        if self.set_frame_range and frames > 1:
            scene = context.scene
            scene.frame_end = scene.frame_start + frames - 1
            self.report(
                {"INFO"}, f"Scene frames {scene.frame_start}-{scene.frame_end}: the time series' {frames} frames"
            )
        framed = framing.frame_volumes(context, objects) if self.frame_camera else None  # a .vtm's blocks together
        if framed:
            self.report({"INFO"}, framed)
        if self.composite_surfaces:
            self._composite_if_surfaces_meet(context, objects)
        scope = self.faithful_colours
        if scope == "AUTOMATIC":
            scope = "SCENE" if context.scene.cellcast.surface_scene is None else "VOLUMES"
        if scope != "NONE":
            colour_management.set_faithful_colours(context.scene, scope)
        if scope == "VOLUMES" and colour_management.colour_map_alterations(context.scene):
            self.report(
                {"INFO"},
                f"Exact Colour Maps: the surfaces keep the {context.scene.view_settings.view_transform} view "
                f"transform, the volumes get the colours it shows as the colour map's (Render Properties > Cellcast)",
            )
        return {"FINISHED"}

    def _composite_if_surfaces_meet(self, context, objects):
        scene = context.scene
        if scene.cellcast.surface_scene is None and any(
            surface_composite.surfaces_meet_volume(context, obj) for obj in objects
        ):
            surfaces = surface_composite.composite_over_surfaces(scene, "CYCLES")
            self.report(
                {"INFO"},
                f"The volume meets the scene's surfaces: they render with Cycles in scene "
                f"{surfaces.name!r}, composited under the volume (Render Properties > Cellcast)",
            )


class CELLCAST_OT_reload_fields(bpy.types.Operator):
    """Re-read the volume's file (the current frame's) and list the fields and cells it has"""

    bl_idname = "cellcast.reload_fields"
    bl_label = "Reload Fields"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        obj = active_volume(context)
        return obj is not None and obj.cellcast.source == "FILE"

    def execute(self, context):
        obj = context.object
        try:
            volume = read_object_volume(obj, context.scene.frame_current)
        except SceneError as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        for warning in volume.warnings:
            self.report({"WARNING"}, warning)
        describe_volume(obj.cellcast, volume)
        if obj.library is None:  # a collection edited since: its pieces' holders follow
            volume_files.store_pieces(obj.cellcast)
        return {"FINISHED"}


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
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        size = byte_size(sum(entry.mesh.info()["bytes"].values()))
        self.report({"INFO"}, f"Loaded {context.object.name!r}: {size} in the core")
        return {"FINISHED"}


def menu_import(self, _context):
    self.layout.operator(CELLCAST_OT_import_volume.bl_idname, text=MENU_LABEL)
