"""Rendering a scene snapshot through a view: the one function final renders and the
viewport preview both call. Plain data in, passes out; no bpy, so it runs on the
preview's worker thread too.

Every volume goes into one core render (cellcast_core.render_scene): a ray crosses all the
volumes it meets, integrated together in depth order, so overlapping volumes mix exactly
(extinction adds, emission mixes). The scene's surfaces end the rays: their depth at each
pixel centre (cellcast_core.surface_depth, the same rays) is the render's stop depth; the
core finds it again along each sample's rays when a final render takes several per pixel
(anti-aliasing, depth of field: `sampling`, export/render_options.sampling_options).

A holdout volume (as in Cycles) emits nothing, hides what lies behind it and leaves zero
alpha where it is opaque: along a ray with transmittance T(s) through every volume, the
Combined pass is (integral of T kappa c over the other volumes, alpha - H), where H, the
integral of T kappa over the holdouts, is the colour of a second render in which the
holdouts are white and the others black (extinction unchanged, so T is the same).
"""

import dataclasses
import time

import cellcast_core

from . import compositing


@dataclasses.dataclass
class RenderedView:
    passes: dict  # {pass name: (h, w[, 4]) float32}, see compositing.passes
    result: object  # the core's result (stats["volumes"]: each volume's), None without volumes
    cancelled: bool  # progress returned False: `passes` are unfinished
    seconds: float


def render_snapshot(snapshot, view, progress=None, render_scene=cellcast_core.render_scene, sampling=None):
    """RenderedView of the snapshot's volumes seen through `view`, cut at its surfaces,
    premultiplied over the snapshot's background (opaque, but where holdout volumes cut it;
    still premultiplied alone with transparent film), the volumes' colours through the
    view transform's inverse with Exact Colour Maps: the one place where F12 and the
    viewport preview get their film.

    progress(fraction) returning False cancels; `render_scene` is the core's (a caller may
    wrap it, to watch or slow it); `sampling`, keyword arguments of it (samples,
    filter_size, adaptive, lens), takes several rays per pixel (None: one, at its centre).
    """
    started = time.perf_counter()
    options = dict(snapshot.options, **(sampling or {}))
    passes, result, cancelled = _render_volumes(snapshot, view, progress, render_scene, options)
    # Before the background: the World's colour and the surfaces keep the view transform.
    compositing.through_view_inverse(passes["Combined"], snapshot.colour_inverse)
    compositing.over_background(passes["Combined"], snapshot.background, passes.get("Holdout"))
    return RenderedView(passes, result, cancelled, time.perf_counter() - started)


def _render_volumes(snapshot, view, progress, render_scene, options):
    """(passes, the core's result or None, cancelled) of the volumes alone, premultiplied."""
    if not snapshot.volumes:
        width, height = view.region_size
        return compositing.empty_passes(height, width), None, False
    camera = view.core_camera()
    surfaces = None
    if not snapshot.surfaces.empty:
        surfaces = (snapshot.surfaces.points, snapshot.surfaces.triangles)
    volumes = [_core_volume(v, v.transfer_function) for v in snapshot.volumes]
    masks = [_core_volume(v, v.holdout_mask) for v in snapshot.volumes if v.holdout_mask is not None]
    if not masks:
        result = render_scene(volumes, camera, surfaces=surfaces, progress=progress, **options)
        return compositing.passes(result, view), result, result.stats["cancelled"]
    # Holdout volumes: the same rays twice, the volumes' colours (holdouts black), then the
    # holdouts' share of the opacity (holdouts white, the others black), cut out of the alpha.
    # (Adaptive sampling refines each render where its own image has edges: the holdouts'
    # edges are the second's.)
    result = render_scene(volumes, camera, surfaces=surfaces, progress=_part(progress, 0.0, 0.5), **options)
    passes = compositing.passes(result, view)
    cancelled = result.stats["cancelled"]
    if not cancelled:
        holdout = render_scene(masks, camera, surfaces=surfaces, progress=_part(progress, 0.5, 1.0), **options)
        compositing.cut_holdout(passes, holdout)
        cancelled = holdout.stats["cancelled"]
    return passes, result, cancelled


def _core_volume(volume, transfer_function):
    """The snapshot's volume as cellcast_core.render_scene lists it, through `transfer_function`,
    with its clip planes if it has any (and whether the faces they cut are shaded)."""
    if volume.clip_planes is None:
        return (volume.mesh, transfer_function, volume.object_to_world)
    return (volume.mesh, transfer_function, volume.object_to_world, volume.clip_planes, volume.shade_cut_face)


def _part(progress, start, end):
    """progress(fraction) for a render that is the span start..end of the whole."""
    if progress is None:
        return None
    return lambda fraction: progress(start + (end - start) * fraction)
