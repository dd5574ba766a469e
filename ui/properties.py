"""Cellcast's settings: per volume object, per scene (render settings) and per view layer (passes).

The .blend stores a reference to the volume file and these settings, never a copy of the cells.
"""

import bpy
import cellcast_core
import numpy as np
from bpy.props import (
    BoolProperty,
    CollectionProperty,
    EnumProperty,
    FloatProperty,
    FloatVectorProperty,
    IntProperty,
    PointerProperty,
    StringProperty,
)

from ..export.volume_meshes import sequence_range
from ..legend import bar as legend
from ..messages import SceneError
from ..volume_object import opacity_curves, shared_maps, transfer_function, volume_files
from ..volume_object.frame_reads import is_frame_sequence
from ..volume_object.read_settings import READ_SETTINGS

# A fresh import's density (relative): neither blank nor opaque on real data (docs/MANUAL.md, issue 15);
# the room fire's picture of the 6 across its bounding-box diagonal, 3.9 times its mean chord.
DEFAULT_RELATIVE_DENSITY = 1.5

ASSOCIATIONS = [
    ("POINT", "Point", "One value per vertex, interpolated inside the cells"),
    ("CELL", "Cell", "One value per cell, constant inside it"),
]


class CellcastFieldItem(bpy.types.PropertyGroup):
    """One scalar field found in the volume's file (name is the field's name)."""

    association: EnumProperty(name="Association", items=ASSOCIATIONS)
    value_range: FloatVectorProperty(
        name="Range",
        size=2,
        options={"HIDDEN"},
        description="The field's finite minimum and maximum in the file, as last read",
    )


class CellcastCellCount(bpy.types.PropertyGroup):
    """How many cells of one kind the volume's file has (name is the kind: "hexahedra"...)."""

    count: IntProperty(name="Cells", min=0)


class CellcastPieceHolder(bpy.types.PropertyGroup):
    """The holder of one folder of the pieces a collection or parallel file names
    (volume_object/volume_files.py)."""

    folder: StringProperty(
        name="Folder",
        options={"HIDDEN"},
        description="The folder of the pieces as the volume file names it, relative to the file's folder",
    )
    holder: PointerProperty(
        name="Holder",
        type=bpy.types.Volume,
        options={"HIDDEN"},
        description="The Volume data-block holding the folder the pieces are in (the piece, or a glob of them)",
    )


def _tag_object(settings, _context):
    # Renders and the viewport read these settings from the evaluated object (where
    # keyframes and drivers show); a change made from Python or the panel reaches the
    # evaluated copy only once the object is tagged for the depsgraph.
    settings.id_data.update_tag()


def _block_changed(settings, context):
    volume_files.store_pieces(settings)  # another block, other pieces
    _tag_object(settings, context)


def _field_changed(settings, context):
    # A field name found in the file tells where it lives; point data wins a name clash,
    # as the readers decide too. The range follows the field: the previous field's
    # minimum and maximum would mean nothing for this one.
    matches = [f for f in settings.fields if f.name == settings.field]
    if matches:
        item = next((f for f in matches if f.association == "POINT"), matches[0])
        settings.field_association = item.association
        settings.range_min, settings.range_max = item.value_range
        _show_sequence_range(settings)
    _share_changed(settings, context)


def _show_sequence_range(settings):
    """Minimum and Maximum show the range the render maps: a sequence's automatic range spans
    every frame (read once and kept for the renders); a file or a frame, its field's range."""
    obj = settings.id_data
    if not (settings.use_auto_range and settings.range_scope == "SEQUENCE" and is_frame_sequence(obj)):
        return
    try:
        (finite, _), _ = sequence_range(obj, (None, None))
    except SceneError:
        return  # the render says what is wrong with the files
    if finite is not None:
        settings.range_min, settings.range_max = finite


def _range_scope_changed(settings, context):
    _field_changed(settings, context)  # the field's range of this frame's file, or the sequence's


def _share_changed(settings, context):
    # Another field, or sharing turned on or off: the colour map of the field's sharers, or one of its own.
    if settings.transfer_function is not None:
        shared_maps.assign_transfer_function(settings.id_data)
    _tag_object(settings, context)


_SCALE_LABELS = {"log": "Logarithmic"}  # the core's scale names, as the menu spells them


class CellcastVolumeSettings(bpy.types.PropertyGroup):
    """The volume attached to an object: where its cells come from and how they look."""

    is_volume: BoolProperty(
        name="Volume",
        description="The object carries a Cellcast volume; its mesh is only the volume's boundary",
        default=False,
    )
    source: EnumProperty(
        name="Source",
        items=[
            ("FILE", "File", "Cells read from a volume mesh file"),
            ("DEMO", "Demo", "The generated demonstration dataset"),
        ],
        default="FILE",
        update=_tag_object,
    )
    # The paths live in Volume data-blocks, which Blender remaps and render-farm packers
    # (BAT) copy and rewrite; these two read and write them (volume_object/volume_files.py).
    filepath: StringProperty(
        name="File",
        description="Volume mesh file; '//' is relative to the .blend, a run of '#' is the frame number",
        subtype="FILE_PATH",
        options=volume_files.PATH_OPTIONS,
        get=lambda settings: volume_files.stored_path(settings, "filepath")[0],
        set=lambda settings, path: volume_files.store_path(settings, "filepath", path),
        update=_tag_object,
    )
    q_filepath: StringProperty(
        name="Q File",
        description="PLOT3D solution file holding the scalars of a PLOT3D grid",
        subtype="FILE_PATH",
        options=volume_files.PATH_OPTIONS,
        get=lambda settings: volume_files.stored_path(settings, "q_filepath")[0],
        set=lambda settings, path: volume_files.store_path(settings, "q_filepath", path),
        update=_tag_object,
    )
    file_holder: PointerProperty(
        name="File Holder",
        type=bpy.types.Volume,
        options={"HIDDEN"},
        description="The Volume data-block holding the path of the volume file (a sequence's frame file)",
    )
    file_pattern_name: StringProperty(
        name="Sequence Name",
        options={"HIDDEN"},
        description="A frame sequence's file name with '#' for the number, in the file holder's folder",
    )
    q_file_holder: PointerProperty(
        name="Q File Holder",
        type=bpy.types.Volume,
        options={"HIDDEN"},
        description="The Volume data-block holding the path of the PLOT3D solution file",
    )
    piece_holders: CollectionProperty(type=CellcastPieceHolder, options={"HIDDEN"})
    split_tets: BoolProperty(**READ_SETTINGS["split_tets"], update=_tag_object)
    block: StringProperty(
        name="Block",
        description="The block of a VTK multiblock (.vtm) file this object shows, by its path of names "
        "('solid/wall'); empty: every block merged into one volume",
        update=_block_changed,
    )
    cgns_base: StringProperty(**READ_SETTINGS["cgns_base"], update=_tag_object)
    cgns_solution: StringProperty(**READ_SETTINGS["cgns_solution"], update=_tag_object)
    frame_offset: IntProperty(
        name="Frame Offset",
        description="Number added to the scene frame to get the file number of a '#' sequence, "
        "or the time step of a file holding several (a .pvd)",
        default=0,
        update=_tag_object,
    )
    frames_per_time_unit: FloatProperty(
        name="Frames per Time Unit",
        description="Place a file's time steps (a .pvd's, an Exodus file's) by their time values: this many frames "
        "per unit of time from the first step, each frame showing the last step at or before its "
        "time; 0: one step per frame",
        default=0.0,
        min=0.0,
        soft_max=1000.0,
        update=_tag_object,
    )
    demo_resolution: IntProperty(
        name="Resolution",
        description="Hexahedra along each side of the demo dataset's grid",
        default=16,
        min=2,
        max=128,
        update=_tag_object,
    )
    fields: CollectionProperty(type=CellcastFieldItem)
    # What the file held when it was last read (import, Reload Fields), for the Object Data
    # tab: shown without reading the file again.
    point_count: IntProperty(name="Points", min=0)
    cell_counts: CollectionProperty(type=CellcastCellCount)
    field: StringProperty(
        name="Field",
        description="Scalar field the transfer function maps to colour and opacity",
        update=_field_changed,
    )
    field_association: EnumProperty(name="Association", items=ASSOCIATIONS, default="POINT", update=_share_changed)
    scale: EnumProperty(
        name="Scale",
        description="How the range is spread over the ramp: evenly in the field's value, or in its logarithm "
        "(every decade alike, for fields spanning several; values not positive take the ramp's left end)",
        items=[(name.upper(), _SCALE_LABELS.get(name, name.title()), "") for name in cellcast_core.SCALES],
        default="LINEAR",
        update=_tag_object,
    )
    share_colour_map: BoolProperty(
        name="Share Colour Map",
        description="Share one colour map (colours, opacity) and one automatic range with every volume object "
        "showing this field, as ParaView shares a lookup table per array (a .vtm's blocks too); "
        "off: a copy of its own",
        default=True,
        update=_share_changed,
    )
    use_auto_range: BoolProperty(
        name="Automatic Range",
        description="Map the field's minimum and maximum (of the frame rendered) to the ends of the ramp",
        default=True,
        update=_tag_object,
    )
    range_scope: EnumProperty(
        name="Range Over",
        description="What the automatic range spans for a frame sequence",
        items=[
            (
                "SEQUENCE",
                "Whole Sequence",
                "The field's minimum and maximum over every frame file: frames compare (read once and kept)",
            ),
            ("FRAME", "Each Frame", "Each frame's own minimum and maximum: every frame uses the whole ramp"),
        ],
        default="SEQUENCE",
        update=_range_scope_changed,
    )
    range_min: FloatProperty(
        name="Minimum", description="Scalar mapped to the ramp's left end", default=0.0, update=_tag_object
    )
    range_max: FloatProperty(
        name="Maximum", description="Scalar mapped to the ramp's right end", default=1.0, update=_tag_object
    )
    density_mode: EnumProperty(
        name="Density Mode",
        items=[
            (
                "RELATIVE",
                "Relative",
                "Density is the optical depth across the volume's mean chord (4 x volume / "
                "surface area) at full ramp opacity: the same picture at any size of the data "
                "and object scale, and slabs and pipes read like cubes",
            ),
            (
                "ABSOLUTE",
                "Absolute",
                "Density is the extinction per world unit at full ramp opacity: a larger object is more opaque",
            ),
        ],
        default="RELATIVE",
        update=_tag_object,
    )
    density: FloatProperty(
        name="Density",
        description="Relative: optical depth across the volume's mean chord, 4 x volume / boundary area (in world "
        "units, under the object's scale), at full ramp opacity. Absolute: extinction per world unit at "
        "full ramp opacity",
        default=DEFAULT_RELATIVE_DENSITY,
        min=0.0,
        soft_max=100.0,
        update=_tag_object,
    )
    clip_object: PointerProperty(
        name="Clip",
        description="An Empty that cuts this volume exactly: a Cube Empty keeps what lies inside its cube, any other "
        "keeps the side of its local XY plane away from its local Z axis (what a Single Arrow points "
        "away from)",
        type=bpy.types.Object,
        poll=lambda _settings, obj: obj.type == "EMPTY",
        update=_tag_object,
    )
    clip_shade_cut_face: BoolProperty(
        name="Shade Cut Face",
        description="Draw the faces the Clip Empty cuts through the volume as an opaque surface coloured by the "
        "colour map at the field there (as ParaView's Clip filter shows its cut), hiding the volume behind them",
        default=False,
        update=_tag_object,
    )
    # On for every volume: a picture of a field whose colours nobody can read is not a
    # result, and a scientist publishing it needs the legend far more often than not.
    show_legend: BoolProperty(
        name="Legend",
        description="Draw a colour legend (the colour map with its opacity, the field's name, its range and "
        "ticks) into final renders, the viewport's Rendered shading (in the camera frame in camera view) "
        "and the view layer's Legend pass",
        default=True,
        update=_tag_object,
    )
    legend_corner: EnumProperty(
        name="Placement",
        description="Where in the image the legend lies: in a corner (legends sharing one stack), or anywhere, "
        "at its Position",
        items=[(name, name.replace("_", " ").title(), "") for name in legend.PLACEMENTS],
        default="BOTTOM_RIGHT",
        update=_tag_object,
    )
    legend_position: FloatVectorProperty(
        name="Position",
        description="Where the legend lies when placed Anywhere: from 0 to 1, left to right and bottom to top "
        "(the whole legend stays inside the image)",
        size=2,
        default=(0.5, 0.0),
        min=0.0,
        max=1.0,
        subtype="XYZ",
        update=_tag_object,
    )
    show_time: BoolProperty(
        name="Time Label",
        description="Draw the time of the step shown (a .pvd's or an Exodus file's time value, \"t = 0.5\") at "
        "the image's top left, as tall as the legend's text, into final renders and the Legend pass",
        default=False,
        update=_tag_object,
    )
    legend_title: StringProperty(
        name="Title",
        description="The scalar bar's title; empty: the field's name (without the units the name carries)",
        update=_tag_object,
    )
    legend_units: StringProperty(
        name="Units",
        description="The units after the title, in brackets; empty: those the field's name carries in the file "
        "('temperature [K]', 'p (Pa)'), if any",
        update=_tag_object,
    )
    legend_orientation: EnumProperty(
        name="Orientation",
        description="Which way the colour bar runs: across, its labels under it, or up, its labels on its right",
        items=[(name, name.title(), "") for name in legend.ORIENTATIONS],
        default="HORIZONTAL",
        update=_tag_object,
    )
    legend_format: StringProperty(
        name="Label Format",
        description="printf-style format of the tick labels (%.4g, %.1f, %.2e...); the default %.4g writes "
        "exponents as powers of ten (1.5×10⁵)",
        default=legend.DEFAULT_FORMAT,
        update=_tag_object,
    )
    legend_size: FloatProperty(
        name="Size",
        description="The legend's height as a fraction of the image height (its text scales in whole pixels)",
        default=0.15,
        min=0.02,
        max=1.0,
        subtype="FACTOR",
        update=_tag_object,
    )
    transfer_function: PointerProperty(
        name="Transfer Function",
        description="Node group hosting the colour ramp and the opacity curve",
        type=bpy.types.NodeTree,
        update=_tag_object,
    )

    @property
    def color_ramp(self):
        return transfer_function.color_ramp_of(self.transfer_function)

    def transfer_function_table(self, samples=256):
        """(samples, 4) float32 RGBA of the colour ramp, its opacity times the opacity curve's,
        evenly spaced over the scalar range."""
        ramp = self.color_ramp
        if ramp is None:
            return None
        colours = np.array([ramp.evaluate(i / (samples - 1)) for i in range(samples)], dtype=np.float32)
        opacity = transfer_function.opacity_table(self.transfer_function, samples)
        return colours if opacity is None else opacity_curves.with_opacity(colours, opacity)


def _passes_changed(settings, _context):
    # Adding or removing a pass re-registers the passes, so the compositor's sockets follow.
    for view_layer in settings.id_data.view_layers:
        view_layer.update_render_passes()


class CellcastViewLayerSettings(bpy.types.PropertyGroup):
    """Cellcast's diagnostic passes of a view layer (Combined and Z are Blender's own)."""

    use_pass_cells: BoolProperty(
        name="Cells",
        description="Cells traversed per pixel: a heat map of the render's cost",
        default=False,
        update=_passes_changed,
    )
    use_pass_failed: BoolProperty(
        name="Failed",
        description="1 where a ray lost its way before leaving the volume, or crossed cells that fold over each other",
        default=False,
        update=_passes_changed,
    )
    use_pass_legend: BoolProperty(
        name="Legend",
        description="The volumes' colour legends alone over transparency (RGBA, premultiplied), to place by hand",
        default=False,
        update=_passes_changed,
    )


# What the menus say of the core's methods and integration rules. Their items are the core's
# names (cellcast_core.METHODS, INTEGRATIONS) in capitals, which is how a .blend stores the
# choice; a method without text here (the slow "reference") is not offered.
METHOD_TEXT = {
    "eme": (
        "EME-Raycast",
        "Enhanced Memory Efficient Ray-casting, the default: the fastest robust method and the "
        "least memory; every cell type",
    ),
    "me": (
        "ME-Raycast",
        "Memory Efficient Ray-casting: as robust as EME, with the face array EME drops (more "
        "memory, still far less than Bunyk et al.'s); for comparing with the paper's ME",
    ),
    "bunyk": (
        "Bunyk et al. (baseline)",
        "The ray caster the paper improves, for comparison only: tetrahedra only, all faces in single "
        "precision (the most memory), may lose rays through vertices and edges (Failed pass)",
    ),
    "zsweep": (
        "ZSweep (baseline)",
        "The projective baseline, for comparison only: a depth sweep with per-pixel lists, its memory "
        "grows with the image",
    ),
}
INTEGRATION_TEXT = {
    "average": (
        "Average",
        "The paper's rule, the fastest: colours err where the colour map changes within a "
        "cell (coarse meshes, sharp ramps)",
    ),
    "preintegrated": (
        "Pre-integrated",
        "A table of exact segment integrals, built once per colour map: about as fast as Average, "
        "close to exact; the choice for sharp ramps",
    ),
    "exact": (
        "Exact",
        "Integrates the colour map exactly along each segment: the slowest, the reference to check the others against",
    ),
}


DEFAULT_METHOD = "EME"


def _core_items(names, text):
    return [(name.upper(), *text[name]) for name in names if name in text]


class CellcastRenderSettings(bpy.types.PropertyGroup):
    """The ray caster's settings of a scene."""

    method: EnumProperty(
        name="Method",
        description="The ray caster: EME-Raycast unless comparing with the paper's others",
        items=_core_items(cellcast_core.METHODS, METHOD_TEXT),
        default=DEFAULT_METHOD,
    )
    integration: EnumProperty(
        name="Integration",
        description="How each segment between two cell faces is integrated",
        items=_core_items(cellcast_core.INTEGRATIONS, INTEGRATION_TEXT),
        default=cellcast_core.DEFAULT_INTEGRATION.upper(),
    )
    interpolation: EnumProperty(
        name="Interpolation",
        description="How the field varies inside hexahedra, wedges and pyramids (tetrahedra are linear either way; "
        "ZSweep and Bunyk et al. always interpolate between faces)",
        items=[
            (
                "FACES",
                "Faces",
                "The paper's: linear between the faces' triangle-split values; a little faster, "
                "several 8-bit levels off where the field bends inside a cell (for comparing with "
                "the paper)",
            ),
            (
                "CELL",
                "Cell",
                "The default: each cell's own interpolation (trilinear in hexahedra), followed along the "
                "ray within 1/255 of the reference",
            ),
        ],
        # The core's default for the default method (Method::capabilities); a method that
        # does not take the one chosen uses its own (export/render_options.py).
        default=cellcast_core.METHOD_CAPABILITIES[DEFAULT_METHOD.lower()]["default_interpolation"].upper(),
    )
    opacity_threshold: FloatProperty(
        name="Opacity Threshold",
        description="Stop a ray once its accumulated opacity reaches this (early ray termination; 1 disables it)",
        default=0.99,
        min=0.01,
        max=1.0,
    )
    samples: IntProperty(
        name="Samples",
        description="Rays per pixel of a final render under the pixel filter (Film > Filter Size), and through the "
        "camera's lens when it has depth of field; 1 (the default, the fastest) casts one ray through each "
        "pixel centre. With adaptive sampling only the pixels at edges take them (the viewport casts one)",
        default=1,
        min=1,
        max=4096,
        soft_max=256,
    )
    use_adaptive_sampling: BoolProperty(
        name="Adaptive Sampling",
        description="Cast the samples only where a first ray per pixel shows edges (silhouettes, steep gradients, "
        "where surfaces cut the volume); elsewhere one ray per pixel. Depth of field samples every pixel",
        default=True,
    )
    exact_colour_maps: BoolProperty(
        name="Exact Colour Maps",
        description="Give the volumes the colours that the scene's view transform (AgX, Filmic, with its look, "
        "exposure, gamma and curves) shows as the colour map's own, measured through Blender's colour "
        "management: the surfaces keep the view transform. Exact where the view transform can show the "
        "colour (AgX cannot show bright saturated ones: the render warns) and for opaque volume pixels",
        default=False,
    )
    # Set by the "Composite over Surfaces" operator (ops/surface_composite.py), and what it
    # changed, so that its undo operator restores the scene as it was.
    surface_scene: PointerProperty(
        name="Surface Scene",
        description="The scene whose engine renders this scene's surfaces, composited under the volumes",
        type=bpy.types.Scene,
    )
    composite_saved_film_transparent: BoolProperty(options={"HIDDEN"})
    composite_saved_compositor: PointerProperty(type=bpy.types.NodeTree, options={"HIDDEN"})
    composite_saved_use_nodes: BoolProperty(options={"HIDDEN"})
    composite_saved_link: StringProperty(options={"HIDDEN"})
    composite_nodes: StringProperty(options={"HIDDEN"})


classes = (
    CellcastPieceHolder,
    CellcastFieldItem,
    CellcastCellCount,
    CellcastVolumeSettings,
    CellcastViewLayerSettings,
    CellcastRenderSettings,
)


def register():
    for cls in classes:
        bpy.utils.register_class(cls)
    bpy.types.Object.cellcast = PointerProperty(type=CellcastVolumeSettings)
    bpy.types.ViewLayer.cellcast = PointerProperty(type=CellcastViewLayerSettings)
    bpy.types.Scene.cellcast = PointerProperty(type=CellcastRenderSettings)


def unregister():
    del bpy.types.Scene.cellcast
    del bpy.types.ViewLayer.cellcast
    del bpy.types.Object.cellcast
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
