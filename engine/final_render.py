"""Final renders (F12, Render Animation, `blender -b ... -f/-a`): the scene camera's view of
the snapshot, written into Blender's render result as passes."""

import cellcast_core
import numpy as np

from ..export import render_options, views
from ..export.snapshot import blender_volume_objects, snapshot_scene, visible_volume_objects
from ..legend import bar as legend
from ..messages import SceneError
from . import compositing, tiles
from .pipeline import render_snapshot


def render_passes(view_layer):
    """[(name, channels, channel ids, type)] of the passes `view_layer` asks for."""
    passes = [("Combined", 4, "RGBA", "COLOR")]
    if view_layer.use_pass_z:
        passes.append(("Depth", 1, "Z", "VALUE"))
    if view_layer.cellcast.use_pass_cells:
        passes.append(("Cells", 1, "X", "VALUE"))
    if view_layer.cellcast.use_pass_failed:
        passes.append(("Failed", 1, "X", "VALUE"))
    if view_layer.cellcast.use_pass_legend:
        passes.append(("Legend", 4, "RGBA", "COLOR"))
    return passes


def render(engine, depsgraph):
    """Render `depsgraph` into `engine`'s result. Raises SceneError for what the user must fix."""
    scene = depsgraph.scene
    camera_object = engine.camera_override or scene.camera
    if camera_object is None:
        raise SceneError("The scene has no camera")
    # resolution_x/y already include the resolution percentage.
    view = views.scene_camera_view(
        camera_object.evaluated_get(depsgraph), scene.render, engine.resolution_x, engine.resolution_y
    )
    # A farm worker's tile (`-- --cellcast-tile K/N`): its rows of the frame, culled to them,
    # drawn where the whole render draws them in a result of the whole frame's size.
    # Its rows are whole blocks of the file's (its codec's), so that the assembly copies them.
    offset = (0, 0)
    try:
        tile = tiles.requested_tile()
        if tile is not None:
            view = tiles.tile_view(view, tile, tiles.block_rows(scene.render.image_settings))
            offset = (0, view.height - view.region[3])
    except tiles.EmptyTile as empty:
        engine.report({"INFO"}, f"Cellcast: {empty}")
        # A result of the frame's size with nothing set: Blender writes it empty (a render
        # that never begins a result leaves the passes unallocated, and 5.2 crashes writing PIZ).
        _write_result(engine, depsgraph.view_layer, (0, 0), view.width, view.height, {})
        return
    except tiles.TileError as error:
        raise SceneError(str(error)) from None
    engine.update_stats("", "Cellcast: loading volumes")
    camera = camera_object.evaluated_get(depsgraph)
    sampling = render_options.sampling_options(scene, camera)
    snapshot = snapshot_scene(depsgraph, cull_view=cull_view(engine, depsgraph, camera_object, view, tile, sampling))

    def progress(fraction):
        engine.update_progress(fraction)
        # Returning False cancels the core's render (Esc in the UI).
        return not engine.test_break()

    rendered = render_snapshot(snapshot, view, progress, sampling=sampling)
    unrendered_lens = render_options.depth_of_field_warning(camera)
    if unrendered_lens:
        engine.report({"WARNING"}, unrendered_lens)
    if rendered.result is not None:
        _report(engine, snapshot, rendered.result.stats)
    unrendered = blender_volume_objects(depsgraph)
    if unrendered:
        engine.report({"WARNING"}, blender_volumes_warning(unrendered, scene.cellcast.surface_scene))
    # The legends (and time labels) lie over the background (render_snapshot's) too (in the PNG as in the EXR),
    # and alone in their pass.
    legends = snapshot.overlays
    rendered.passes["Legend"] = legend.legend_layer(legends, view.width, view.height, view.region)
    compositing.through_view_inverse(rendered.passes["Legend"], snapshot.colour_inverse)  # the bar as the volume
    if legends:
        legend.over(rendered.passes["Combined"], rendered.passes["Legend"])
    _write_result(engine, depsgraph.view_layer, offset, *view.region_size, rendered.passes)


def cull_view(engine, depsgraph, camera_object, view, tile, sampling):
    """The (view, sampling) the render's meshes are culled to (None: whole meshes): the
    cells no ray of the view's samples reaches are left out (`sampling`:
    render_options.sampling_options', the samples' spread over Filter Size and the lens
    included). Every frame's own, but where an animation's camera or a volume moves: one
    whole mesh then serves every frame, where culling to each frame's view would read and
    build it again each frame. A tile always culls: it is a farm worker's band. (The
    viewport never culls: each orbit or zoom would rebuild its meshes.)"""
    if (
        tile is None
        and engine.is_animation
        and (
            views.is_animated(camera_object)
            or any(views.is_animated(obj.original) for obj, _ in visible_volume_objects(depsgraph))
        )
    ):
        return None
    return view, sampling


def _report(engine, snapshot, stats):
    """The render's statistics in Blender's status line, the volumes' warnings, a warning per
    volume whose field has NaN or infinite values or whose mesh folds over itself, and one
    for the pixels marked failed."""
    cells = given = 0
    for volume in snapshot.volumes:
        for warning in volume.warnings:
            engine.report({"WARNING"}, warning)
        info = volume.mesh.info()
        cells += info["cells"]
        given += info["cells_given"]
        if info["nonfinite_scalars"]:
            # Not an error: the core renders them transparent, but the image may not be what
            # the user expects (a solver's NaN, a blanked region).
            engine.report({"WARNING"}, nonfinite_warning(volume, info["nonfinite_scalars"]))
        if info["folded_cells"]:
            engine.report({"WARNING"}, folded_warning(volume, info["folded_cells"], stats["method"]))
    if stats["failed_pixels"]:
        engine.report({"WARNING"}, failed_warning(stats["failed_pixels"]))
    used_mb = stats["bytes_total"] / 2**20
    names = ", ".join(v.name for v in snapshot.volumes)
    # With view culling, the cells built of those the files hold.
    kept = f"{cells:,} cells" if cells == given else f"{cells:,} of {given:,} cells in view"
    engine.update_stats(
        "", f"Cellcast | {names} | {stats['method'].upper()} | {kept} | {used_mb:.1f} MiB | {stats['render_s']:.2f} s"
    )
    engine.update_memory_stats(memory_used=used_mb, memory_peak=used_mb)


def blender_volumes_warning(names, surface_scene):
    """What a render says of the Blender Volume objects `names` in the scene."""
    listed = ", ".join(repr(name) for name in names)
    if surface_scene is None:
        return (
            f"Volume objects {listed} are not rendered by Cellcast; Composite over Surfaces "
            f"(Render Properties > Cellcast) renders them with Cycles or EEVEE"
        )
    return (
        f"Volume objects {listed} are not rendered by Cellcast but by the Surfaces scene "
        f"{surface_scene.name!r}, under the Cellcast volumes"
    )


def nonfinite_warning(volume, count):
    """What a render says about a volume whose field has `count` NaN or infinite values."""
    return (
        f"Object {volume.name!r}: field {volume.field!r} has {count:,} NaN or infinite values; they render transparent"
    )


def folded_warning(volume, count, method):
    """What a render by `method` says about a volume whose mesh has `count` cells folded over a
    neighbour: where it marks their pixels, or that it does not."""
    capabilities = cellcast_core.METHOD_CAPABILITIES
    markers = ", ".join(name.upper() for name, can in capabilities.items() if can["marks_folds"])
    marked = (
        "the pixels whose rays cross them are marked failed"
        if capabilities[method]["marks_folds"]
        else f"{method.upper()} does not mark the pixels whose rays cross them ({markers} mark them failed)"
    )
    return (
        f"Object {volume.name!r}: {count:,} cells of its mesh fold over their neighbours "
        f"(cells that overlap, turned over); {marked}"
    )


def failed_warning(count):
    """What a render says about its `count` pixels marked failed: a wrong pixel is never silent."""
    return (
        f"{count:,} pixels could not be traced right and are marked failed "
        f"(the Failed Traversal pass, View Layer Properties > Passes, shows where)"
    )


def _write_result(engine, view_layer, offset, width, height, passes):
    # With a render border the result is clamped to it: (0, 0) is its bottom-left pixel; a
    # tile is placed at `offset` (x, y from the bottom) in the whole frame's.
    result = engine.begin_result(*offset, width, height, layer=view_layer.name)
    for render_pass in result.layers[0].passes:
        pixels = passes.get(render_pass.name)
        if pixels is not None:
            render_pass.rect.foreach_set(bottom_row_first(pixels))
    engine.end_result(result)


def bottom_row_first(pixels):
    """Flat float32 pixels, rows bottom to top as Blender stores them (the core's run top down)."""
    return np.ascontiguousarray(pixels[::-1], dtype=np.float32).ravel()
