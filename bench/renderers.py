"""One interface over our methods and VTK's mappers, for the benchmarks that compare
images: build once for a mesh and a transfer function, then render views.

    renderer = Renderer("vtk-raycast", points, cells, point_scalars, tf_kwargs)
    rgba, failed, quantum = renderer.render((cam_to_world, projection, width, height, frame))

rgba is premultiplied (H, W, 4) with rows top to bottom; failed marks lost traversals
(VTK reports none); quantum is the step of the image's values (VTK's are 8-bit).

The methods by name: RAY_CASTERS (the core's, as cellcast_core.METHODS lists them, less
its slow independent reference) and VTK's MAPPERS.
"""

from __future__ import annotations

import cellcast_core
import numpy as np

from bench import vtk_peer
from bench.vtk_peer import MAPPERS, QUANTUM

RAY_CASTERS = tuple(m for m in cellcast_core.METHODS if m != "reference")
ALL_METHODS = RAY_CASTERS + tuple(MAPPERS)


class Renderer:
    def __init__(self, method: str, points, cells, scalars, tf: dict, cell_types=None, offsets=None, **mesh_options):
        self.method = method
        if method in MAPPERS:
            vtk = vtk_peer.import_vtk()
            self.peer = vtk_peer.Peer(method)
            grid = vtk_peer.unstructured_grid(vtk, points, cells, cell_types, offsets, point_scalars=scalars)
            self.peer.set_data(grid, vtk_peer.volume_property(vtk, **tf))
        else:
            self.mesh = cellcast_core.Mesh(points, cells, cell_types, offsets, point_scalars=scalars, **mesh_options)
            self.tf = cellcast_core.TransferFunction(**tf)

    def render(self, view) -> tuple[np.ndarray, np.ndarray, float]:
        if self.method in MAPPERS:
            rgba = self.peer.render(*view)[0]
            return rgba, np.zeros(rgba.shape[:2], bool), QUANTUM
        # Opacity threshold 1: the comparisons want the whole chord, not an early stop.
        result = cellcast_core.render(
            self.mesh, cellcast_core.Camera(*view), self.tf, method=self.method, opacity_threshold=1.0
        )
        return result.rgba, result.failed, 0.0
