"""Pack for Render Farm: the .blend and every Cellcast volume file it renders, copied into one
folder with relative paths, for farms and users without Blender Asset Tracer (BAT).

What is copied: each volume object's file, for a '#' sequence the frame file of every frame
of the frame range of each scene the object is in (with its Frame Offset), for a ParaView
collection the pieces it names (a .pvd's of every time step, a .vtm's of the object's
block, a parallel file's), and a PLOT3D grid's solution file; the pieces' holders
(volume_files.py) point at them in the copy. Files in the .blend's folder keep their place
relative to it; files elsewhere go to `volumes/<their folder's name>/`; a collection's
pieces keep their place relative to the collection. A file missing at pack time is an error
naming the object and the file, and nothing is written. The open file is left as it was:
the copy is written with Save As's copy option, the paths changed only while it is written.
"""

import os
import shutil

import bpy
from bpy.props import StringProperty

from ..messages import SceneError
from ..volume_data import ReaderError
from ..volume_object import volume_files
from ..volume_object.frame_reads import frame_read, sequence_reads, solution_file

_MISSING_NAMED = 5  # missing files named in the error; the rest are counted


class PackError(Exception):
    pass


def _scene_frames(obj):
    """The frames the scenes holding `obj` render (each scene's frame range)."""
    frames = set()
    for scene in bpy.data.scenes:
        if scene.objects.get(obj.name) == obj:
            frames.update(range(scene.frame_start, scene.frame_end + 1))
    return sorted(frames)


def _needed_files(obj, frames):
    """{'filepath': [(frame or None, path)], 'q_filepath': [(None, path)]}: the files of `obj`,
    the file its holder names first (a sequence's first frame's), each once."""
    reads = [(frame, frame_read(obj, frame)) for frame in frames]
    if reads[0][1].step is not None:
        # Every time step of a .pvd, not only the frame range's: the automatic range over the
        # sequence reads them all, and must find them on the farm as it does here.
        reads = [(None, read) for read in sequence_reads(obj)]
    volume = {}
    for frame, read in reads:
        try:  # a file missing altogether is named with the others missing, below
            files = read.volume_files() if os.path.isfile(read.path) else [read.path]
        except ReaderError as error:
            raise PackError(f"Object {obj.name!r}: {error}") from None
        for path in files:
            volume.setdefault(path, frame)
    numbered = len({read.path for _, read in reads}) > 1  # a '#' sequence: say which frame lacks its file
    q_path = solution_file(obj)
    return {
        "filepath": [(frame if numbered else None, path) for path, frame in volume.items()],
        "q_filepath": [(None, q_path)] if q_path else [],
    }


def _target_folder(folder, blend_folder, target, taken):
    """Where the files of `folder` go in the pack: the same place relative to the .blend
    when below its folder, else volumes/<folder's name> (numbered when the name is taken)."""
    relative = os.path.relpath(folder, blend_folder)
    if not relative.startswith(os.pardir) and not os.path.isabs(relative):
        return os.path.normpath(os.path.join(target, relative))
    name = os.path.basename(folder) or "root"
    candidate, number = os.path.join(target, "volumes", name), 1
    while candidate in taken:
        number += 1
        candidate = os.path.join(target, "volumes", f"{name}_{number}")
    return candidate


def pack(directory):
    """Pack the open .blend and its volume files into `directory`; the files copied (the
    .blend first). Raises PackError naming what is wrong."""
    if not bpy.data.is_saved:
        raise PackError("Save the .blend first: Pack for Render Farm copies a saved .blend")
    blend = os.path.abspath(bpy.data.filepath)
    blend_folder = os.path.dirname(blend)
    target = os.path.abspath(bpy.path.abspath(directory)) if directory else ""
    if not target:
        raise PackError("Choose the folder to pack into")
    if os.path.normcase(target) == os.path.normcase(blend_folder):
        raise PackError(
            f"Pack into another folder than the .blend's own ({blend_folder}): the packed .blend would replace it"
        )
    volume_files.migrate_all()  # the paths an older .blend kept, into holders (their values unchanged)
    volume_files.refresh_holders()  # the pieces' holders as the files name them now

    volumes = [obj for obj in bpy.data.objects if obj.cellcast.is_volume and obj.cellcast.source == "FILE"]
    plan, missing = [], []  # plan: (obj, key, [(frame, source path)])
    for obj in volumes:
        frames = _scene_frames(obj)
        if not frames:
            continue  # in no scene: it does not render
        if obj.library is not None:
            raise PackError(
                f"Object {obj.name!r} is linked from {obj.library.filepath}: Pack for Render Farm "
                f"packs the volumes of this .blend; pack the library's with BAT"
            )
        try:
            needed = _needed_files(obj, frames)
        except SceneError as error:
            raise PackError(str(error)) from None
        for key, files in needed.items():
            for frame, path in files:
                if not os.path.isfile(path):
                    what = "volume file" if key == "filepath" else "PLOT3D solution file"
                    at = f" (frame {frame})" if frame is not None else ""
                    missing.append(f"Object {obj.name!r}: {what} {path}{at} not found")
            if files:
                plan.append((obj, key, files))
    if missing:
        more = len(missing) - _MISSING_NAMED
        raise PackError("; ".join(missing[:_MISSING_NAMED]) + (f"; and {more} more files" if more > 0 else ""))

    folders, copies, new_paths = {}, {}, []  # new_paths: (holder, its path in the pack)
    for obj, key, files in plan:
        source_folder = os.path.dirname(files[0][1])
        if source_folder not in folders:
            folders[source_folder] = _target_folder(source_folder, blend_folder, target, set(folders.values()))
        packed_folder = folders[source_folder]
        for _, path in files:
            # A collection's pieces where it names them, relative to it (its sub-folders).
            relative = os.path.relpath(path, source_folder)
            if relative.startswith(os.pardir) or os.path.isabs(relative):
                raise PackError(
                    f"Object {obj.name!r}: {files[0][1]} names {path}, outside its folder: Pack for "
                    f"Render Farm keeps a collection's pieces where it names them, below it"
                )
            copies[path] = os.path.join(packed_folder, relative)
        holder = getattr(obj.cellcast, volume_files.HOLDERS[key])
        # A sequence's holder names the first frame file packed (BAT expands it again).
        new_paths.append((holder, copies[files[0][1]]))
        if key == "filepath":  # each folder of pieces' holder, where its pieces are packed
            now = dict(volume_files.piece_folders(obj.cellcast))
            new_paths += [
                (
                    item.holder,
                    os.path.join(
                        packed_folder,
                        os.path.relpath(now[item.folder], source_folder),
                        os.path.basename(item.holder.filepath),
                    ),
                )
                for item in obj.cellcast.piece_holders
                if item.holder is not None
            ]

    target_blend = os.path.join(target, os.path.basename(blend))
    os.makedirs(target, exist_ok=True)
    for source, destination in copies.items():
        try:
            if os.path.exists(destination) and os.path.samefile(source, destination):
                continue  # the pack folder holds the volume's own folder
            os.makedirs(os.path.dirname(destination), exist_ok=True)
            shutil.copy2(source, destination)
        except OSError as error:
            raise PackError(f"Cannot copy {source} to {destination}: {error.strerror or error}") from None

    # Save As remaps the paths relative to the .blend to the copy's folder: each holder
    # names its packed file relative to the open .blend, and ends up relative to the copy.
    saved = [(holder, holder.filepath) for holder, _ in new_paths]
    try:
        for holder, packed in new_paths:
            try:
                holder.filepath = bpy.path.relpath(packed)
            except ValueError:  # another drive (Windows): no relative path exists
                raise PackError(f"Pack onto the drive of the .blend: {packed} has no path relative to it") from None
        bpy.ops.wm.save_as_mainfile(filepath=target_blend, copy=True, relative_remap=True, check_existing=False)
    finally:
        for holder, path in saved:
            holder.filepath = path
    return [target_blend, *copies.values()]


class CELLCAST_OT_pack_render_farm(bpy.types.Operator):
    (
        """Copy the .blend and every Cellcast volume file it renders (each frame file of a sequence's frame range, """
        """PLOT3D solution files) into a folder, with relative paths, to send to a render farm"""
    )

    bl_idname = "cellcast.pack_render_farm"
    bl_label = "Pack for Render Farm"

    directory: StringProperty(name="Folder", description="The folder to pack into", subtype="DIR_PATH")

    def invoke(self, context, _event):
        context.window_manager.fileselect_add(self)
        return {"RUNNING_MODAL"}

    def execute(self, _context):
        try:
            files = pack(self.directory)
        except PackError as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        self.report({"INFO"}, f"Packed {files[0]} and {len(files) - 1} volume files")
        return {"FINISHED"}


def menu_external_data(self, _context):
    self.layout.separator()
    self.layout.operator(CELLCAST_OT_pack_render_farm.bl_idname, icon="PACKAGE")
