"""What a volume object's Object Data tab shows: its file, its cells by kind, its fields, and
the memory of its core mesh once a render (or the Load button) has built it. Rows of text:
the panel only lays them out, and the tests read the same rows."""

import os

from ..export.volume_meshes import build_failure, loaded_mesh
from ..messages import SceneError, byte_size, short_message
from ..volume_data.frame_sequences import is_sequence
from ..volume_object.frame_reads import source_file


# The core mesh's structures (mesh.info()["bytes"], named as in the paper) as a user reads them.
STRUCTURE_NAMES = {
    "points_vec": "Points",
    "cells_vec": "Cells",
    "scalars": "Field values",
    "boundary_faces": "Boundary faces",
    "use_set": "Vertex use sets",
    "face_neighbors": "Face neighbours",
}


def structure_name(key):
    return STRUCTURE_NAMES.get(key, key.replace("_", " ").capitalize())


def _file_rows(obj, frame):
    settings = obj.cellcast
    if settings.source == "DEMO":
        return [("Source", f"Demo dataset, resolution {settings.demo_resolution}", "NONE")]
    try:
        path = source_file(obj, frame)
    except SceneError as error:
        return [("File", str(error), "ERROR")]
    try:
        rows = [("File", f"{os.path.basename(path)}, {byte_size(os.path.getsize(path))}", "FILE")]
    except OSError:
        return [("File", f"{os.path.basename(path)} not found", "ERROR")]
    if is_sequence(settings.filepath):
        rows.append(("Frame", f"file number {frame + settings.frame_offset} of a '#' sequence", "NONE"))
    return rows


def _memory_rows(obj, frame):
    entry = loaded_mesh(obj, frame)
    failure = build_failure(obj, frame) if entry is None else None
    if failure is not None:  # what the viewport's status and F12's report said (paths as file names)
        return [("Memory", f"not built: {short_message(failure, limit=1000)}", "ERROR")]
    if entry is None:
        return [("Memory", "not loaded: a render or Load builds it", "INFO")]
    info = entry.mesh.info()
    rows = [("Memory", f"{byte_size(sum(info['bytes'].values()))} in the core", "NONE")]
    rows += [("", f"{structure_name(name)}: {byte_size(size)}", "NONE") for name, size in info["bytes"].items()]
    # What the core changed or kept of the cells: the numbers say whether the file is sound.
    for key, text in (
        ("flat_cells", "zero-volume cells kept"),
        ("non_manifold_faces", "faces shared by more than two cells"),
    ):
        if info[key]:
            rows.append(("", f"{info[key]:,} {text}", "INFO"))
    # Cells ordered the other way round from VTK's convention are information, not a fault:
    # some writers order every cell so, and the core mirrors them as it loads.
    if info["inverted_cells"]:
        cells = "every cell" if info["inverted_cells"] == info["cells"] else f"{info['inverted_cells']:,} cells"
        rows.append(("", f"{cells} ordered the other way round from VTK's convention: mirrored on load", "INFO"))
    if info["folded_cells"]:  # a fault: cells that overlap, no picture of them is right
        text = f"{info['folded_cells']:,} cells fold over their neighbours: rays through them are marked failed"
        rows.append(("", text, "ERROR"))
    return rows


def volume_summary(obj, frame):
    """[(label, text, icon)] of `obj`'s volume at scene frame `frame`, from what the import or
    Reload Fields recorded and what the mesh cache holds: nothing is read or built here, as
    the panel redraws often."""
    settings = obj.cellcast
    rows = _file_rows(obj, frame)
    rows.append(("Points", f"{settings.point_count:,}", "NONE"))
    rows.append(("Cells", f"{sum(kind.count for kind in settings.cell_counts):,}", "NONE"))
    rows += [(f"  {kind.name.capitalize()}", f"{kind.count:,}", "NONE") for kind in settings.cell_counts]
    for i, field in enumerate(settings.fields):
        low, high = field.value_range
        chosen = (
            " (rendered)" if field.name == settings.field and field.association == settings.field_association else ""
        )
        rows.append(
            (
                "Fields" if i == 0 else "",
                f"{field.name}: {field.association.lower()}, {low:.4g} to {high:.4g}{chosen}",
                "NONE",
            )
        )
    if not settings.fields:
        rows.append(("Fields", "none", "ERROR"))
    return rows + _memory_rows(obj, frame)
