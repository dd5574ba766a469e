"""Where a volume object keeps the paths of its files: in Blender Volume data-blocks.

A Cellcast volume's file (and a PLOT3D grid's solution file) is held by a Volume data-block
of its own (a "file holder", never shown as a volume: no object uses it as its data). Blender
knows Volume paths, so they are remapped by Save As and File > External Data (Make Paths
Relative/Absolute, Report and Find Missing Files), and Blender Asset Tracer (BAT), the packer
of Flamenco, follows them: it copies the file, and for a frame sequence (`is_sequence`, the
path naming one frame file) every file of the name's stem with a number, and rewrites the
path when the file moves. BAT keeps file names, so a sequence's '#' name is kept in the
object's settings (`file_pattern_name`) and its folder is the holder's.

The pieces a collection (.pvd, .vtm) or a parallel file (.pvtu...) names have holders too
(`piece_holders`): one per folder of pieces, named after the file and the folder, holding
the one piece there, or with *Sequence* on a glob of their names (`fire/fire_*.vtu`, the
names' common start and end) that BAT expands to every piece. The holder's key is the folder
as the file names it (relative to the file's folder); a render reads the pieces of that
folder from the holder's folder (`piece_folders`), so they are found where BAT put them even
when it moved them away from the file (pieces outside its project). A .pvd of 100 time
steps x 4 parts in one folder has one holder: one per piece would list hundreds of
data-blocks, one per step would depend on how each step's files are named.

Before each save, a sequence holder naming a frame file that is gone is pointed at the
lowest-numbered one on disk, and the piece holders follow the files as they are now
(`refresh_holders`): a folder of pieces added or gone, a piece renamed.

One rule, `stored_path`: the holder's path when the object has a holder, else the path an
older .blend stored in the object's own string property (read as it is until `migrate`,
run when a file loads and before Pack for Render Farm, moves it into a holder).
"""

import glob
import os

import bpy

from ..volume_data import ReaderError
from ..volume_data.frame_sequences import frame_file, frame_files, is_sequence
from ..volume_data.readers import files_read, time_steps

# The settings' path property -> the pointer to its holder.
HOLDERS = {"filepath": "file_holder", "q_filepath": "q_file_holder"}

# The options of a path property that may start with '//': newer Blender (5.0 here) warns
# ("does not support blend relative "//" prefix") on every assignment of such a path to a
# FILE_PATH property without PATH_SUPPORTS_BLEND_RELATIVE; 4.2 rejects that option (its
# properties have no is_path_supports_blend_relative), and accepts '//' paths without it.
# ANIMATABLE is what a property has when given no options.
PATH_OPTIONS = {"ANIMATABLE"} | (
    {"PATH_SUPPORTS_BLEND_RELATIVE"}
    if "is_path_supports_blend_relative" in bpy.types.Property.bl_rna.properties
    else set()
)


def _split(path):
    """(folder part with its trailing separator, file name) of a stored path, '//' kept."""
    cut = max(path.rfind("/"), path.rfind("\\")) + 1
    return path[:cut], path[cut:]


def stored_path(settings, key):
    """(the path as stored, the library it is relative to) of the settings' `key`
    ('filepath', where a run of '#' is the frame number, or 'q_filepath'); '' when unset."""
    holder = getattr(settings, HOLDERS[key])
    if holder is not None:
        path = holder.filepath
        if key == "filepath" and settings.file_pattern_name:
            path = _split(path)[0] + settings.file_pattern_name
        return path, holder.original.library
    legacy = settings.get(key)  # what a .blend saved before the holders stored
    return (legacy if isinstance(legacy, str) else ""), settings.id_data.original.library


def _bat_sequence_name(pattern_name, number):
    """The name a sequence's holder stores: a frame file's, which BAT expands to every file
    of its stem without the digits (flow_0001.vtu: flow_*.vtu); where the number is not
    last before the extension (flow_####_a.vtu), a glob BAT expands instead (flow_*_a.vtu)."""
    end = pattern_name.rfind("#") + 1
    start = end
    while start > 0 and pattern_name[start - 1] == "#":
        start -= 1
    if pattern_name[end:] == os.path.splitext(pattern_name)[1]:
        return frame_file(pattern_name, number)
    return pattern_name[:start] + "*" + pattern_name[end:]


def holder_file(pattern):
    """The path a sequence's holder stores for `pattern`: its lowest-numbered frame file on
    disk (the first when none is there yet), in the pattern's folder as written."""
    folder, name = _split(pattern)
    try:
        files = frame_files(os.path.normpath(bpy.path.abspath(pattern)))
    except OSError:  # the folder is missing
        files = []
    return folder + _bat_sequence_name(name, files[0][0] if files else 1)


def _own_holder(holder, name):
    """`holder`, or a new holder named `name` when there is none or it is not the object's own."""
    if holder is None or holder.users > 1 or holder.library is not None:
        # A duplicated object shares its original's holders: it gets its own.
        return bpy.data.volumes.new(f"{name} (Cellcast)")
    return holder


def _hold(holder, path, sequence):
    # Set only when changed: a save (refresh_holders) leaves unchanged holders untouched.
    if holder.filepath != path:
        holder.filepath = path
    if holder.is_sequence != sequence:
        holder.is_sequence = sequence


def store_path(settings, key, path):
    """Keep `path` as the settings' `key` (see stored_path), in the object's own holder."""
    if key in settings:
        del settings[key]  # an older .blend's value: the holder supersedes it
    sequence = key == "filepath" and is_sequence(path)
    if key == "filepath":
        settings.file_pattern_name = _split(path)[1] if sequence else ""
    if not path:
        setattr(settings, HOLDERS[key], None)
    else:
        holder = _own_holder(getattr(settings, HOLDERS[key]), _split(path)[1])
        setattr(settings, HOLDERS[key], holder)
        _hold(holder, holder_file(path) if sequence else path, sequence)
    if key == "filepath":
        store_pieces(settings)


def _glob(names):
    """One piece's name, or a glob of several: their common start, '*', their common end."""
    if len(names) == 1:
        return names[0]
    start = os.path.commonprefix(names)
    end = os.path.commonprefix([name[::-1] for name in names])[::-1]
    end = end[len(end) - min(len(end), min(map(len, names)) - len(start)) :]  # no overlap with the start
    return glob.escape(start) + "*" + glob.escape(end)  # a '[' in a name matches itself


def _named_pieces(settings):
    """{folder of pieces as named, relative to the volume file's folder: their names} of every
    file the object's reads name (each frame file of a sequence, each time step, its block),
    or None when its file is missing or cannot be parsed (the holders then stay as they are)."""
    pattern, library = stored_path(settings, "filepath")
    path = os.path.normpath(bpy.path.abspath(pattern, library=library)) if pattern else ""
    folders = {}
    try:
        files = [file for _, file in frame_files(path)] if is_sequence(path) else [path]
        if not files or not all(os.path.isfile(file) for file in files):
            return None
        for file in files:
            steps = time_steps(file)
            for step in range(len(steps)) if steps else [None]:
                for piece in files_read(file, step, settings.block or None)[1:]:
                    folder = os.path.relpath(os.path.dirname(piece), os.path.dirname(file)).replace(os.sep, "/")
                    folders.setdefault(folder, set()).add(os.path.basename(piece))
    except (ReaderError, OSError):  # a sequence's folder missing, a collection unreadable
        return None
    return folders


def store_pieces(settings):
    """Give each folder of pieces the object's file names a holder (see the module's docstring);
    a folder's holder keeps its folder (where BAT or the user put the pieces) and follows
    their names."""
    folders = _named_pieces(settings) if settings.file_holder is not None else {}
    if folders is None:
        return
    items = settings.piece_holders
    for index in reversed(range(len(items))):
        if items[index].folder not in folders:
            items.remove(index)
    kept = {item.folder: item for item in items}
    file_folder, file_name = _split(stored_path(settings, "filepath")[0])
    for folder, names in sorted(folders.items()):
        item = kept.get(folder)
        if item is None:
            item = items.add()
            item.folder = folder
        name = _glob(sorted(names))
        if item.holder is not None:
            where = _split(item.holder.filepath)[0]
        else:
            where = file_folder if folder == "." else f"{file_folder}{folder}/"
        label = f"{file_name}: {'' if folder == '.' else folder + '/'}{name}"
        holder = _own_holder(item.holder, label)
        if item.holder != holder:
            item.holder = holder
        if holder.filepath != where + name:
            holder.name = f"{label} (Cellcast)"  # its name in Blender File > Volumes follows the pieces
        _hold(holder, where + name, len(names) > 1)


def piece_folders(settings):
    """((folder of pieces as named, the absolute folder its holder names), ...): where a render
    reads the pieces the object's file names (read_volume's `piece_folders`)."""
    return tuple(
        (
            item.folder,
            os.path.dirname(
                os.path.normpath(bpy.path.abspath(item.holder.filepath, library=item.holder.original.library))
            ),
        )
        for item in settings.piece_holders
        if item.holder is not None
    )


def migrate(settings):
    """Move the paths an older .blend kept in the settings' string properties into holders."""
    for key, holder_key in HOLDERS.items():
        legacy = settings.get(key)
        if key not in settings:
            continue
        if getattr(settings, holder_key) is None and isinstance(legacy, str):
            store_path(settings, key, legacy)
        else:
            del settings[key]


def migrate_all():
    """migrate() every volume object of the open file that is its own (not linked)."""
    for obj in bpy.data.objects:
        if obj.library is None and obj.cellcast.is_volume:
            migrate(obj.cellcast)


def refresh_holders():
    """Point each sequence holder whose frame file is gone (a sequence trimmed at its start)
    at the lowest-numbered file of its sequence on disk (BAT packs nothing of a sequence whose
    holder names a missing file), and the piece holders at the pieces named now."""
    for obj in bpy.data.objects:
        settings = obj.cellcast
        holder = settings.file_holder if obj.library is None and settings.is_volume else None
        if holder is None or holder.library is not None:
            continue
        path = bpy.path.abspath(holder.filepath)
        if settings.file_pattern_name and "*" not in os.path.basename(path) and not os.path.exists(path):
            refreshed = holder_file(stored_path(settings, "filepath")[0])
            if refreshed != holder.filepath:
                holder.filepath = refreshed
        store_pieces(settings)


@bpy.app.handlers.persistent
def migrate_on_load(_file):
    migrate_all()


@bpy.app.handlers.persistent
def refresh_on_save(_file):
    refresh_holders()
