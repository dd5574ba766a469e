"""Rendering a scene snapshot through a view: the one function final renders and the
viewport preview both call. Plain data in, passes out; no bpy, so it runs on the
preview's worker thread too.
"""

import dataclasses
import time

import cellcast_core

from . import compositing


@dataclasses.dataclass
class RenderedView:
    passes: dict  # {pass name: (h, w[, 4]) float32}, see compositing.composite
    results: list  # the core's result of each volume rendered, in the snapshot's order
    cancelled: bool  # progress returned False: `passes` are unfinished
    seconds: float


def render_snapshot(snapshot, view, progress=None, render=cellcast_core.render):
    """RenderedView of the snapshot's volumes seen through `view`, composited (premultiplied,
    before any background).

    progress(index, count, fraction) returning False cancels; `render` is the core's render
    (a caller may wrap it, to watch or slow it).
    """
    started = time.perf_counter()
    count = len(snapshot.volumes)
    results, cancelled = [], False
    for index, volume in enumerate(snapshot.volumes):
        def volume_progress(fraction, index=index):
            return progress is None or progress(index, count, fraction)

        result = render(volume.mesh, view.core_camera(volume.world_to_object), volume.transfer_function,
                        progress=volume_progress, **snapshot.options)
        results.append(result)
        if result.stats["cancelled"]:
            cancelled = True
            break
    width, height = view.region_size
    if results:
        passes = compositing.composite(results, view.region, view.width, view.height)
    else:
        passes = compositing.empty_passes(height, width)
    return RenderedView(passes, results, cancelled, time.perf_counter() - started)
