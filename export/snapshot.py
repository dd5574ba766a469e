"""One snapshot of what a render shows, read from Blender once: the export that final
renders (F12, animation, batch) and the viewport preview share.

Blender's Python API is not thread-safe, so `snapshot_scene` reads everything on the main
thread into plain data: the core meshes (from the mesh cache), the core transfer functions,
numpy matrices, the surfaces that end the rays, the render options and the background.
Rendering a snapshot (engine/pipeline.py) needs no bpy, so the viewport renders it on a
worker thread.
"""

import dataclasses

import numpy as np

from ..legend.bar import TextLabel, check_format, format_tick, legend_key
from ..messages import SceneError
from ..volume_data.field_units import split_units
from ..volume_object.colour_management import (
    unmeasured_warning,
    unreached_warning,
    volume_colour_inverse,
    volume_colour_key,
)
from ..volume_object.frame_reads import frame_time
from ..volume_object.shared_maps import share_key
from .clip_planes import clip_planes
from .mesh_cache import mesh_cache
from .render_options import render_options
from .surfaces import NO_SURFACES, Surfaces, scene_surfaces
from .transfer_functions import colour_mapping, transfer_function
from .views import Culling
from .volume_meshes import automatic_range, cached_mesh


@dataclasses.dataclass(frozen=True, eq=False)
class Legend:
    """A volume's colour legend in final renders (legend/bar.py draws it)."""

    title: str  # the user's title, or the field's name without its units
    units: str  # the user's units, or those the field's name carries ("" for none)
    table: np.ndarray  # (n, 4) straight RGBA the render mapped value_range with
    value_range: tuple  # (low, high) the render used
    scale: str  # 'LINEAR' or 'LOG': how the table is spaced over value_range
    orientation: str  # one of legend/bar.py's ORIENTATIONS
    label_format: str  # printf-style, checked (legend/bar.check_format)
    corner: str  # one of legend/bar.py's PLACEMENTS
    position: tuple  # (x, y) from 0 to 1 where an 'ANYWHERE' legend lies
    size: float  # its height, a fraction of the image height


@dataclasses.dataclass(frozen=True, eq=False)
class VolumeSnapshot:
    """One visible volume object (or instance of one)."""

    name: str
    field: str
    object_to_world: np.ndarray  # (4, 4), the object's (or instance's) world matrix
    mesh: object  # cellcast_core.Mesh, from the mesh cache
    transfer_function: object  # cellcast_core.TransferFunction, kept between renders
    legend: Legend = None  # None when its legend is off (final renders only: not in `key`)
    time_label: object = None  # legend/bar.TextLabel of its time step's time, when asked (not in `key`)
    warnings: tuple = ()  # what a final render reports about it (frames left out of its range)
    # The holdout render's transfer function when the scene shows a holdout volume, else None:
    # white (with the volume's opacity) for a holdout volume, black for the others, so that
    # the holdout render's colour is the opacity the holdouts take (engine/pipeline.py).
    holdout_mask: object = None
    # (K, 4) world planes that cut it (its Clip Empty: export/clip_planes.py), or None.
    clip_planes: np.ndarray = None
    # Whether the faces they cut are drawn, opaque, in the colour map's colour of the field there.
    shade_cut_face: bool = False


@dataclasses.dataclass(frozen=True, eq=False)
class SceneSnapshot:
    """What a render shows, apart from the view. `key` compares equal exactly when nothing
    that shows changed (meshes and transfer functions compare by identity: both are kept
    between renders, so an equal one is the same object)."""

    volumes: tuple  # (VolumeSnapshot, ...)
    surfaces: Surfaces  # what ends the rays (none when there is no volume to end)
    options: dict  # keyword arguments of cellcast_core.render besides mesh, camera, tf, progress
    background: tuple  # scene-linear RGB behind the volumes, or None with transparent film
    key: tuple
    # volume_object/view_inverse.ViewInverse the volumes' colours go through (Exact Colour
    # Maps; the legends' too), or None
    colour_inverse: object = None

    @property
    def overlays(self):
        """What is drawn over the image (legend/bar.legend_layer): the volumes' legends and time labels."""
        return tuple(item for v in self.volumes for item in (v.legend, v.time_label) if item is not None)


def visible_volume_objects(depsgraph):
    """[(evaluated object, matrix_world)] of the volume objects this render shows; instances
    included.

    The render depsgraph holds only what is visible for rendering, so hidden objects
    (hide_render, excluded collections) never get here and their files are never read.
    The evaluated object's settings are the frame's: keyframes and drivers on the density,
    the range or the field show there, not on the original.
    """
    found = []
    for instance in depsgraph.object_instances:
        obj = instance.object
        if instance.show_self and obj.type == "MESH" and obj.original.cellcast.is_volume:
            found.append((obj, instance.matrix_world.copy()))
    return found


def blender_volume_objects(depsgraph):
    """Names of the visible Blender Volume objects (OpenVDB grids) of `depsgraph`, sorted:
    Cellcast does not render them (Composite over Surfaces' Cycles or EEVEE does)."""
    return sorted(
        {
            instance.object.original.name
            for instance in depsgraph.object_instances
            if instance.show_self and instance.object.type == "VOLUME"
        }
    )


def world_background(world):
    """The World's surface colour as Cycles and EEVEE show it: the Background node feeding
    the World Output (colour times strength, unless its inputs are linked to something this
    cannot evaluate, then its default values), else the world's viewport colour."""
    output = None
    # use_nodes is gone in Blender 5 (worlds always use nodes there).
    if world.node_tree is not None and getattr(world, "use_nodes", True):
        output = next((n for n in world.node_tree.nodes if n.type == "OUTPUT_WORLD" and n.is_active_output), None)
    surface = output.inputs["Surface"] if output is not None else None
    if surface is not None and surface.is_linked and surface.links[0].from_node.type == "BACKGROUND":
        background = surface.links[0].from_node
        color, strength = background.inputs["Color"].default_value, background.inputs["Strength"].default_value
        return tuple(float(c) * float(strength) for c in color[:3])
    if surface is not None and surface.is_linked:
        return (0.0, 0.0, 0.0)  # a shader this cannot evaluate (an HDRI): composite over Cycles or EEVEE
    return tuple(float(c) for c in world.color[:3])


def _legend(obj, mapping):
    settings = obj.cellcast
    if not settings.show_legend:
        return None
    try:
        check_format(settings.legend_format)
    except ValueError as error:
        raise SceneError(f"Object {obj.name!r}: the legend's {error}") from None
    table, value_range = mapping
    name, units = split_units(settings.field)
    return Legend(
        settings.legend_title or name,
        settings.legend_units or units,
        table,
        value_range,
        settings.scale,
        settings.legend_orientation,
        settings.legend_format,
        settings.legend_corner,
        tuple(settings.legend_position),
        settings.legend_size,
    )


def _time_label(obj, frame):
    """The TextLabel "t = <time>" of the time step `obj` shows at `frame`, at the top left, as
    tall as its legend's text; None when not asked or without time values."""
    time = frame_time(obj, frame) if obj.cellcast.show_time else None
    return None if time is None else TextLabel(f"t = {format_tick(time)}", "TOP_LEFT", obj.cellcast.legend_size)


def _told_apart(volumes):
    """`volumes` with the object's name added to the titles of legends that share a title
    (and units) but not a colour map (legend/bar.legend_key), so that no two bars read alike."""
    maps = {}
    for volume in volumes:
        if volume.legend is not None:
            maps.setdefault((volume.legend.title, volume.legend.units), set()).add(legend_key(volume.legend))
    return [
        volume
        if volume.legend is None or len(maps[(volume.legend.title, volume.legend.units)]) < 2
        else dataclasses.replace(
            volume, legend=dataclasses.replace(volume.legend, title=f"{volume.legend.title} ({volume.name})")
        )
        for volume in volumes
    ]


def _background(scene):
    if scene.render.film_transparent:
        return None
    return world_background(scene.world) if scene.world is not None else (0.0, 0.0, 0.0)


def picture_background(scene):
    """The background of the picture F12 makes of `scene`: with Composite over Surfaces set
    up, the Surfaces scene's (its film and World lie behind the volumes there), else the
    scene's own (scene-linear RGB, or None with transparent film)."""
    surfaces = scene.cellcast.surface_scene
    return _background(surfaces if surfaces is not None else scene)


def _coloured(mapping, rgb):
    """`mapping` with every entry of its table coloured `rgb`, its opacity kept."""
    table, value_range = mapping
    table = table.copy()
    table[:, :3] = rgb
    return table, value_range


def _clip_planes(obj, depsgraph):
    """The world planes of the volume's Clip Empty as this frame places it, or None."""
    empty = obj.original.cellcast.clip_object
    if empty is None:
        return None
    empty = empty.evaluated_get(depsgraph)
    return clip_planes(empty.matrix_world, empty.empty_display_type, empty.empty_display_size)


def _range_key(obj):
    """What volumes sharing one automatic range have in common (volume_object/shared_maps.py),
    or None for one whose range is its own."""
    key = share_key(obj.cellcast)
    return None if key is None or not obj.cellcast.use_auto_range else (*key, obj.cellcast.scale)


def _shared_ranges(ranges):
    """{range key: the union of the automatic ranges} of (object, automatic range) pairs."""
    union = {}
    for obj, auto_range in ranges:
        key = _range_key(obj)
        if key is not None and auto_range is not None:
            low, high = union.get(key, auto_range)
            union[key] = (min(low, auto_range[0]), max(high, auto_range[1]))
    return union


def colour_key(scene):
    """What of `scene` decides its snapshot's colour_inverse (Exact Colour Maps): the
    viewport compares it at each draw, so that a change of the view settings that reaches
    it as a redraw alone (not a depsgraph update, view_update) still takes a new snapshot."""
    return volume_colour_key(scene)


def snapshot_scene(depsgraph, shaded_surfaces=False, cull_view=None):
    """SceneSnapshot of every visible volume of `depsgraph` (main thread: reads bpy); its
    surfaces with their Shading when `shaded_surfaces` (the viewport draws them).

    Meshes come from the mesh cache: only a changed file, field or frame builds one, and
    only the meshes of this render stay in it. With `cull_view` (a final render's View and
    its sampling) a mesh built here leaves out the cells that view's rays reach at none of
    the object's instances (volume_meshes.cached_mesh). Raises SceneError for what the user must fix (a
    missing file, an unknown field, a zero scale...).
    """
    scene = depsgraph.scene
    volumes, made = [], []
    visible = visible_volume_objects(depsgraph)
    inverse = volume_colour_inverse(scene) if visible else None
    placements = {}
    for obj, matrix_world in visible:
        placements.setdefault(obj.original.name_full, []).append(matrix_world)
    mesh_cache.begin_render()
    try:
        found = []
        for obj, matrix_world in visible:
            culling = None if cull_view is None else Culling.of(*cull_view, placements[obj.original.name_full])
            entry = cached_mesh(obj, scene.frame_current, culling)
            object_to_world = np.array(matrix_world, dtype=np.float64)
            if np.linalg.det(object_to_world[:3, :3]) == 0.0:
                raise SceneError(f"Object {obj.name!r} has a zero scale; its volume cannot be rendered")
            found.append((obj, matrix_world, object_to_world, entry, *automatic_range(obj, entry)))
        shared = _shared_ranges((obj, auto_range) for obj, _, _, _, auto_range, _ in found)
        for obj, matrix_world, object_to_world, entry, auto_range, warnings in found:
            mapping = colour_mapping(obj, shared.get(_range_key(obj), auto_range))
            # A holdout volume (Object > Visibility > Holdout, or its collection's) emits
            # nothing and hides what lies behind it; the holdout render cuts its opacity out
            # of the alpha. It draws no legend, nor does a volume without a field (no scale).
            holdout = obj.original.holdout_get(view_layer=depsgraph.view_layer)
            tf = transfer_function(obj, entry, matrix_world, _coloured(mapping, 0.0) if holdout else mapping)
            legend = None if holdout or entry.uniform else _legend(obj, mapping)
            if inverse is not None and not holdout:
                warnings = (*warnings, *_unreached(scene, inverse, obj, mapping))
            elif unmeasured := unmeasured_warning(scene):
                warnings = (*warnings, unmeasured)
            volumes.append(
                VolumeSnapshot(
                    obj.name,
                    obj.cellcast.field,
                    object_to_world,
                    entry.mesh,
                    tf,
                    legend,
                    _time_label(obj, scene.frame_current),
                    warnings,
                    clip_planes=_clip_planes(obj, depsgraph),
                    shade_cut_face=obj.cellcast.clip_shade_cut_face,
                )
            )
            made.append((obj, entry, matrix_world, mapping, holdout))
        if any(holdout for *_, holdout in made):
            volumes = [
                dataclasses.replace(
                    volume,
                    holdout_mask=transfer_function(
                        obj, entry, matrix_world, _coloured(mapping, 1.0 if holdout else 0.0)
                    ),
                )
                for volume, (obj, entry, matrix_world, mapping, holdout) in zip(volumes, made)
            ]
    finally:
        mesh_cache.end_render()
    volumes = _told_apart(volumes)
    # Surfaces matter only where a volume is: without one there is nothing for them to end.
    surfaces = scene_surfaces(depsgraph, shaded_surfaces) if volumes else NO_SURFACES
    options = render_options(scene)
    background = _background(scene)
    key = (
        tuple(
            (
                v.name,
                v.mesh,
                tuple(v.object_to_world.ravel()),
                v.transfer_function,
                v.holdout_mask,
                None if v.clip_planes is None else tuple(v.clip_planes.ravel()),
                v.shade_cut_face,
            )
            for v in volumes
        ),
        surfaces.key,
        tuple(sorted(options.items())),
        background,
        inverse,
    )
    return SceneSnapshot(tuple(volumes), surfaces, options, background, key, inverse)


def _unreached(scene, inverse, obj, mapping):
    """[the warning] when the view transform cannot show `obj`'s visible colours (those of
    its table with some opacity), else ()."""
    table = mapping[0]
    found = unreached_warning(scene, inverse, table[table[:, 3] > 0.0, :3], obj.name)
    return (found,) if found else ()
