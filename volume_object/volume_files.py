"""Where a volume object keeps the paths of its files: in Blender Volume data-blocks.

A Cellcast volume's file (and a PLOT3D grid's solution file) is held by a Volume data-block
of its own (a "file holder", never shown as a volume: no object uses it as its data). Blender
knows Volume paths, so they are remapped by Save As and File > External Data (Make Paths
Relative/Absolute, Report and Find Missing Files), and Blender Asset Tracer (BAT), the packer
of Flamenco, follows them: it copies the file, and for a frame sequence (`is_sequence`, the
path naming one frame file) every file of the name's stem with a number, and rewrites the
path when the file moves. BAT keeps file names, so a sequence's '#' name is kept in the
object's settings (`file_pattern_name`) and its folder is the holder's.

Before each save, a sequence holder naming a frame file that is gone is pointed at the
lowest-numbered one on disk (`refresh_sequence_holders`), so BAT still finds the sequence.

One rule, `stored_path`: the holder's path when the object has a holder, else the path an
older .blend stored in the object's own string property (read as it is until `migrate`,
run when a file loads and before Pack for Render Farm, moves it into a holder).
"""

import os

import bpy

from ..volume_data.frame_sequences import frame_file, frame_files, is_sequence

# The settings' path property -> the pointer to its holder.
HOLDERS = {"filepath": "file_holder", "q_filepath": "q_file_holder"}

# The options of a path property that may start with '//': newer Blender (5.0 here) warns
# ("does not support blend relative "//" prefix") on every assignment of such a path to a
# FILE_PATH property without PATH_SUPPORTS_BLEND_RELATIVE; 4.2 rejects that option (its
# properties have no is_path_supports_blend_relative), and accepts '//' paths without it.
# ANIMATABLE is what a property has when given no options.
PATH_OPTIONS = {'ANIMATABLE'} | ({'PATH_SUPPORTS_BLEND_RELATIVE'}
                                 if "is_path_supports_blend_relative" in bpy.types.Property.bl_rna.properties else set())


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


def store_path(settings, key, path):
    """Keep `path` as the settings' `key` (see stored_path), in the object's own holder."""
    if key in settings:
        del settings[key]  # an older .blend's value: the holder supersedes it
    sequence = key == "filepath" and is_sequence(path)
    if key == "filepath":
        settings.file_pattern_name = _split(path)[1] if sequence else ""
    if not path:
        setattr(settings, HOLDERS[key], None)
        return
    holder = getattr(settings, HOLDERS[key])
    if holder is None or holder.users > 1 or holder.library is not None:
        # A duplicated object shares its original's holder: it gets one of its own.
        holder = bpy.data.volumes.new(f"{_split(path)[1]} (Cellcast)")
        setattr(settings, HOLDERS[key], holder)
    holder.filepath = holder_file(path) if sequence else path
    holder.is_sequence = sequence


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


def refresh_sequence_holders():
    """Point each sequence holder whose frame file is gone (a sequence trimmed at its start)
    at the lowest-numbered file of its sequence on disk: BAT packs nothing of a sequence whose
    holder names a missing file."""
    for obj in bpy.data.objects:
        settings = obj.cellcast
        holder = settings.file_holder if obj.library is None and settings.is_volume else None
        if holder is None or holder.library is not None or not settings.file_pattern_name:
            continue
        path = bpy.path.abspath(holder.filepath)
        if "*" not in os.path.basename(path) and not os.path.exists(path):
            refreshed = holder_file(stored_path(settings, "filepath")[0])
            if refreshed != holder.filepath:
                holder.filepath = refreshed


@bpy.app.handlers.persistent
def migrate_on_load(_file):
    migrate_all()


@bpy.app.handlers.persistent
def refresh_on_save(_file):
    refresh_sequence_holders()
