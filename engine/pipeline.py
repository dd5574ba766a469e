"""Rendering a scene snapshot through a view: the one function final renders and the
viewport preview both call. Plain data in, passes out; no bpy, so it runs on the
preview's worker thread too.

Every volume goes into one core render (cellcast_core.render_scene): a ray crosses all the
volumes it meets, integrated together in depth order, so overlapping volumes mix exactly
(extinction adds, emission mixes). The scene's surfaces end the rays: their depth at each
pixel centre (cellcast_core.surface_depth, the same rays) is the render's stop depth.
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


def render_snapshot(snapshot, view, progress=None, render_scene=cellcast_core.render_scene):
    """RenderedView of the snapshot's volumes seen through `view`, cut at its surfaces,
    premultiplied over the snapshot's background (opaque; still premultiplied alone with
    transparent film): the one place where F12 and the viewport preview get their film.

    progress(fraction) returning False cancels; `render_scene` is the core's (a caller may
    wrap it, to watch or slow it).
    """
    started = time.perf_counter()
    result = None
    if snapshot.volumes:
        camera = view.core_camera()
        stop_depth = None
        if not snapshot.surfaces.empty:
            stop_depth = cellcast_core.surface_depth(snapshot.surfaces.points, snapshot.surfaces.triangles, camera)
        volumes = [(v.mesh, v.transfer_function, v.object_to_world) for v in snapshot.volumes]
        result = render_scene(volumes, camera, stop_depth=stop_depth, progress=progress, **snapshot.options)
        passes = compositing.passes(result, view)
    else:
        width, height = view.region_size
        passes = compositing.empty_passes(height, width)
    compositing.over_background(passes["Combined"], snapshot.background)
    cancelled = result is not None and result.stats["cancelled"]
    return RenderedView(passes, result, cancelled, time.perf_counter() - started)
