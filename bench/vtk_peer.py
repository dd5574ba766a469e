"""VTK's unstructured-grid volume mappers as peers, on our grid, camera and transfer function.

The peers are vtkUnstructuredGridVolumeRayCastMapper (VTK's Bunyk et al.) and
vtkUnstructuredGridVolumeZSweepMapper, from the `vtk` wheel (tools/requirements-bench.txt,
never a dependency of the extension), rendered off-screen through EGL or OSMesa.

How our inputs map onto VTK's (checked on a constant-density cube by beer_lambert.py):

* Camera. cam_to_world's columns are right, up, backward and the eye: VTK's camera gets
  Position = eye, FocalPoint = eye - backward, ViewUp = up. Our frame (left, right,
  bottom, top) at distance 1 (perspective) or in camera units (orthographic) becomes
  ViewAngle = 2 atan((top - bottom) / 2) or ParallelScale = (top - bottom) / 2, with
  WindowCenter shifting an off-centre frame; VTK's pixels are square, so the frame must
  have the image's aspect. The clipping range is VTK's own fit to the volume's bounds.
* Transfer function. Ours is an RGBA table over scalar_range whose alpha times density is
  the extinction per unit length, emitting its RGB. VTK's default integrators for point
  scalars (vtkUnstructuredGridPreIntegration; the homogeneous one for cell scalars) take
  the scalar opacity divided by ScalarOpacityUnitDistance as the extinction per unit
  length and emit the colour, the same emission-absorption model. So the colour function
  gets the table's RGB points, the opacity function alpha / max(alpha), and the unit
  distance is 1 / (max(alpha) * density): opacities stay in [0, 1] and opacity / unit
  distance = alpha * density exactly.
* Pixels. VTK does not sample where we do, and then resamples what it displays; to count
  its wrong pixels fairly the answer is computed the way VTK forms the image
  (`expected_as_displayed`): both mappers place ray j at image coordinate j (the corner of
  our pixel j, half a pixel left of and below its centre: vtkUnstructuredGridBunykRayCast-
  Function::TransformPoints and the ZSweep scan conversion), composite into an 8-bit
  image, and vtkOpenGLRayCastImageDisplayHelper stretches that image over the viewport
  from texel centre 0 to texel centre W-1 with linear filtering, so displayed pixel k
  blends samples floor(t) and floor(t)+1 at t = (k + 1/2)(W - 1)/W. The 8-bit image
  truncates, so VTK's pixels get QUANTUM more tolerance than ours.
* Cells. The ray-cast mapper takes tetrahedra only; other grids are split by
  vtkDataSetTriangleFilter first (outside the timing), as a VTK user would. ZSweep takes
  every linear cell.

    .venv/bin/python -m bench.vtk_peer --probe    # which off-screen window works here
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from bench.datasets import DATASETS
from bench.measure import peak_rss_mb, reset_peak_rss, spread
from bench.scene import oblique_camera, semi_transparent_tf
from fixtures.cameras import pixel_rays

MAPPERS = {
    "vtk-raycast": "vtkUnstructuredGridVolumeRayCastMapper",
    "vtk-zsweep": "vtkUnstructuredGridVolumeZSweepMapper",
}
# Off-screen render windows of the vtk wheel, tried in this order; the choice travels to
# child processes in VTK's own environment variable.
WINDOW_ENV = "VTK_DEFAULT_OPENGL_WINDOW"
OFFSCREEN_WINDOWS = ("vtkEGLRenderWindow", "vtkOSOpenGLRenderWindow")
QUANTUM = 1.0 / 255.0  # VTK composites into an 8-bit image and truncates


def import_vtk():
    """The vtk module, with warnings off (they go to stderr per render and say nothing the
    counts do not) and the off-screen window chosen by offscreen_window()."""
    os.environ.setdefault(WINDOW_ENV, OFFSCREEN_WINDOWS[0])
    import vtk

    vtk.vtkObject.GlobalWarningDisplayOff()
    vtk.vtkLogger.SetStderrVerbosity(vtk.vtkLogger.VERBOSITY_ERROR)
    return vtk


_PROBE = "import vtk; w = vtk.vtkRenderWindow(); w.SetOffScreenRendering(1); w.SetSize(8, 8); w.Render(); print(w.GetClassName())"


def offscreen_window() -> str | None:
    """The first off-screen window class that renders here (tried in child processes,
    since a missing library can abort), also exported for later children; None if none."""
    if os.environ.get(WINDOW_ENV):
        candidates = (os.environ[WINDOW_ENV],)
    else:
        candidates = OFFSCREEN_WINDOWS
    for window in candidates:
        env = dict(os.environ, **{WINDOW_ENV: window})
        done = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True, timeout=120)
        if done.returncode == 0 and window in done.stdout:
            os.environ[WINDOW_ENV] = window
            return window
    return None


# --- our inputs as VTK's ---


def unstructured_grid(vtk, points, cells, cell_types=None, offsets=None, point_scalars=None, cell_scalars=None):
    """A vtkUnstructuredGrid owning copies of the arrays `cellcast_core.Mesh` takes."""
    from vtk.util import numpy_support

    grid = vtk.vtkUnstructuredGrid()
    vtk_points = vtk.vtkPoints()
    vtk_points.SetData(numpy_support.numpy_to_vtk(np.ascontiguousarray(points, dtype=np.float64), deep=1))
    grid.SetPoints(vtk_points)
    cells = np.asarray(cells, dtype=np.int64)
    if cell_types is None:
        count, width = cells.shape
        offsets = np.arange(0, count * width + 1, width, dtype=np.int64)
        cell_types = np.full(count, {4: vtk.VTK_TETRA, 8: vtk.VTK_HEXAHEDRON}[width], dtype=np.uint8)
    connectivity = vtk.vtkCellArray()
    connectivity.SetData(
        numpy_support.numpy_to_vtkIdTypeArray(np.asarray(offsets, dtype=np.int64), deep=1),
        numpy_support.numpy_to_vtkIdTypeArray(np.ascontiguousarray(cells.ravel()), deep=1),
    )
    grid.SetCells(numpy_support.numpy_to_vtk(np.asarray(cell_types, dtype=np.uint8), deep=1), connectivity)
    for scalars, data in ((point_scalars, grid.GetPointData()), (cell_scalars, grid.GetCellData())):
        if scalars is not None:
            array = numpy_support.numpy_to_vtk(np.ascontiguousarray(scalars, dtype=np.float64), deep=1)
            array.SetName("scalars")
            data.SetScalars(array)
    return grid


def tetrahedra_only(vtk, grid):
    """The grid itself if it holds only tetrahedra, else vtkDataSetTriangleFilter's split."""
    types = vtk.vtkCellTypes()
    grid.GetCellTypes(types)
    if all(types.GetCellType(i) == vtk.VTK_TETRA for i in range(types.GetNumberOfTypes())):
        return grid
    split = vtk.vtkDataSetTriangleFilter()
    split.SetInputData(grid)
    split.TetrahedraOnlyOn()
    split.Update()
    return split.GetOutput()


def volume_property(vtk, table, scalar_range, density=1.0):
    """VTK's colour, scalar opacity and unit distance for our TransferFunction arguments."""
    table = np.asarray(table, dtype=np.float64)
    lo, hi = scalar_range
    xs = np.linspace(lo, hi, len(table)) if len(table) > 1 else np.array([lo])
    peak = float(table[:, 3].max())
    colour, opacity = vtk.vtkColorTransferFunction(), vtk.vtkPiecewiseFunction()
    for x, (r, g, b, a) in zip(xs, table):
        colour.AddRGBPoint(x, r, g, b)
        opacity.AddPoint(x, a / peak if peak > 0 else 0.0)
    prop = vtk.vtkVolumeProperty()
    prop.SetColor(colour)
    prop.SetScalarOpacity(opacity)
    prop.SetScalarOpacityUnitDistance(1.0 / (peak * density) if peak > 0 and density > 0 else 1.0)
    prop.ShadeOff()
    prop.SetInterpolationTypeToLinear()
    return prop


def set_camera(camera, cam_to_world, projection, width, height, frame):
    """Point VTK's camera like ours (see the module docstring)."""
    left, right, bottom, top = frame
    if not math.isclose((right - left) * height, (top - bottom) * width, rel_tol=1e-9):
        raise ValueError("VTK's pixels are square: the frame must have the image's aspect")
    cam_to_world = np.asarray(cam_to_world, dtype=np.float64)
    eye, up, backward = cam_to_world[:3, 3], cam_to_world[:3, 1], cam_to_world[:3, 2]
    camera.SetPosition(*eye)
    camera.SetFocalPoint(*(eye - backward))
    camera.SetViewUp(*up)
    camera.SetWindowCenter((left + right) / (right - left), (bottom + top) / (top - bottom))
    if projection == "orthographic":
        camera.ParallelProjectionOn()
        camera.SetParallelScale((top - bottom) / 2)
    else:
        camera.ParallelProjectionOff()
        camera.SetViewAngle(math.degrees(2 * math.atan((top - bottom) / 2)))


class Peer:
    """One VTK mapper in an off-screen window, kept across renders as a VTK application
    would keep it (view-independent structures are built on the first render)."""

    def __init__(self, method: str, threads: int = 0):
        vtk = self.vtk = import_vtk()
        self.method = method
        self.window = vtk.vtkRenderWindow()
        self.window.SetOffScreenRendering(1)
        self.window.SetAlphaBitPlanes(1)
        self.window.SetMultiSamples(0)
        self.renderer = vtk.vtkRenderer()
        self.renderer.SetBackground(0.0, 0.0, 0.0)
        self.renderer.SetBackgroundAlpha(0.0)
        self.window.AddRenderer(self.renderer)
        self.mapper = getattr(vtk, MAPPERS[method])()
        self.mapper.AutoAdjustSampleDistancesOff()  # else it coarsens the image to meet a frame rate
        self.mapper.SetImageSampleDistance(1.0)
        if method == "vtk-raycast":
            self.mapper.SetNumberOfThreads(threads or os.cpu_count())
        self.threads = self.mapper.GetNumberOfThreads() if method == "vtk-raycast" else 1  # ZSweep is serial
        self.volume = vtk.vtkVolume()
        self.volume.SetMapper(self.mapper)

    def set_data(self, grid, prop) -> None:
        self.mapper.SetInputData(tetrahedra_only(self.vtk, grid) if self.method == "vtk-raycast" else grid)
        self.volume.SetProperty(prop)
        self.renderer.AddVolume(self.volume)

    def open_window(self, width: int, height: int) -> None:
        """Size the window and render a single tetrahedron through the mapper (call before
        set_data): the GL context, frame buffers, shaders and the mapper's fixed buffers
        exist afterwards, so that what set_data and render add is the data's own cost."""
        tet = unstructured_grid(self.vtk, np.eye(4, 3), np.array([[0, 1, 2, 3]]), point_scalars=np.arange(4.0))
        self.window.SetSize(width, height)
        self.set_data(tet, volume_property(self.vtk, [[1.0, 1.0, 1.0, 1.0]] * 2, (0.0, 3.0)))
        self.renderer.ResetCamera()
        self.window.Render()
        self.renderer.RemoveVolume(self.volume)

    def render(self, cam_to_world, projection, width, height, frame) -> tuple[np.ndarray, float]:
        """(premultiplied RGBA float32 (H, W, 4), rows top to bottom as ours, seconds)."""
        from vtk.util import numpy_support

        self.window.SetSize(width, height)
        set_camera(self.renderer.GetActiveCamera(), cam_to_world, projection, width, height, frame)
        self.renderer.ResetCameraClippingRange()
        start = time.perf_counter()
        self.window.Render()
        seconds = time.perf_counter() - start
        pixels = self.vtk.vtkFloatArray()
        self.window.GetRGBAPixelData(0, 0, width - 1, height - 1, 0, pixels)
        return numpy_support.vtk_to_numpy(pixels).reshape(height, width, 4)[::-1].copy(), seconds


# --- what VTK should display ---


def _display_taps(count: int):
    """Samples and weights of displayed pixels 0..count-1 (see the module docstring)."""
    t = (np.arange(count) + 0.5) * (count - 1) / count
    first = np.floor(t).astype(int)
    return first, np.minimum(first + 1, count - 1), t - first


def as_displayed(samples: np.ndarray) -> np.ndarray:
    """VTK's (H, W) sample image as its display helper shows it."""
    height, width = samples.shape[:2]
    a, b, f = _display_taps(width)
    rows = samples[:, a] * (1 - f) + samples[:, b] * f
    a, b, f = _display_taps(height)
    return rows[a] * (1 - f)[:, None] + rows[b] * f[:, None]


def sample_rays(cam_to_world, projection, width, height, frame):
    """Origins and directions of VTK's rays: our pixel corners, as pixel_rays arrays."""
    left, right, bottom, top = frame
    dx, dy = (right - left) / width / 2, (top - bottom) / height / 2
    return pixel_rays(cam_to_world, projection, width, height, (left - dx, right - dx, bottom - dy, top - dy))


def expected_as_displayed(answer, view):
    """(alpha, ambiguous) that VTK should display for `view` = (cam_to_world, projection,
    width, height, frame), from `answer(origins, dirs, projection) -> (alpha, ambiguous)`:
    a displayed pixel is ambiguous where any sample it blends is."""
    alpha, ambiguous = answer(*sample_rays(*view), view[1])
    return as_displayed(alpha), as_displayed(ambiguous.astype(np.float64)) > 0


# --- one benchmark case, as paper_bench.run_case measures ours ---


def run_case(dataset: str, method: str, size: int, repeat: int, threads: int, data_dir: str) -> dict:
    """Load, convert, render once cold (VTK builds its structures inside the first render)
    and `repeat` times warm; runs in a child process (measure.run_isolated)."""
    spec = DATASETS[dataset]
    volume = spec.load(Path(data_dir))
    scalars, where = volume.field(spec.field)
    view = oblique_camera(volume.points, size)
    vtk = import_vtk()
    peer = Peer(method, threads)
    peer.open_window(size, size)  # VTK's fixed overhead, not its data structures
    rss_loaded = reset_peak_rss()
    start = time.perf_counter()
    grid = unstructured_grid(vtk, **volume.core_mesh_args(spec.field))
    convert_s = time.perf_counter() - start
    peer.set_data(grid, volume_property(vtk, **semi_transparent_tf(volume.points, scalars)))
    image, cold_s = peer.render(view["cam_to_world"], view["projection"], size, size, view["frame"])
    warm = [peer.render(view["cam_to_world"], view["projection"], size, size, view["frame"])[1] for _ in range(repeat)]
    render_s = spread(warm)
    return dict(
        dataset=dataset,
        title=spec.title,
        method=method,
        size=size,
        repeat=repeat,
        threads=peer.threads,
        vertices=volume.n_points,
        cells=volume.n_cells,
        flat_cells=None,
        mesh_s=convert_s,
        build_s=max(cold_s - render_s["median"], 0.0),
        cold_render_s=cold_s,
        render_s=render_s,
        wall_s=render_s["median"],
        rays=size * size,
        cell_steps=None,
        cell_steps_per_s=None,
        bytes=None,
        bytes_total=None,
        failed_pixels=None,
        degenerate_events=None,
        covered_pixels=int((image[..., 3] > 0).sum()),
        rss_after_load_mb=rss_loaded,
        peak_rss_mb=peak_rss_mb(),
        render_rss_mb=peak_rss_mb() - rss_loaded,
        load_average_1min=os.getloadavg()[0],
        scalars_on=where,
    )


def main(argv=None) -> int:
    import argparse

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--probe", action="store_true", help="print the off-screen window that works, exit 1 if none")
    args = parser.parse_args(argv)
    if args.probe:
        try:
            import vtk  # noqa: F401
        except ImportError as exc:
            print(f"vtk_peer: the vtk package cannot be imported ({exc})", file=sys.stderr)
            return 2
        window = offscreen_window()
        print(window or "none")
        return 0 if window else 1
    parser.print_help()
    return 0


if __name__ == "__main__":
    sys.exit(main())
