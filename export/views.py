"""Blender's views (the scene camera, a 3D viewport) as plain data: `View`.

The conversion reads bpy on the main thread; a View holds only numbers (numpy), so the
viewport's worker thread can turn it into the core's `Camera` for each object without
touching Blender. Nothing here imports bpy or mathutils: it reads the attributes of the
objects it is given, and the tests use View outside Blender.
"""

import dataclasses

import cellcast_core
import numpy as np

from . import scene_error


@dataclasses.dataclass(frozen=True, eq=False)
class View:
    """A view of the scene in the core's terms, before it meets an object."""

    pose: np.ndarray  # (4, 4) camera to world, without scale
    projection: str  # "perspective" | "orthographic"
    width: int
    height: int
    frame: tuple  # (left, right, bottom, top), see view_frame
    region: tuple = None  # (x0, y0, x1, y1), rows from the top; None for the whole image
    clip: tuple = None  # (start, end) camera-space depths seen; None for everything in front

    def core_camera(self):
        """The core camera in world space (each volume is placed by its own matrix). Ray
        lengths are camera units, i.e. world units, as the pose has no scale."""
        return cellcast_core.Camera(
            self.pose, self.projection, self.width, self.height, self.frame, region=self.region, clip=self.clip
        )

    def resized(self, width, height):
        """The same view at another resolution (the viewport preview's coarse steps)."""
        return dataclasses.replace(self, width=int(width), height=int(height))

    @property
    def region_size(self):
        x0, y0, x1, y1 = self.region or (0, 0, self.width, self.height)
        return x1 - x0, y1 - y0

    @property
    def key(self):
        """Equal exactly when two views show the same pixels."""
        return (
            tuple(self.pose.ravel()),
            self.projection,
            self.width,
            self.height,
            tuple(self.frame),
            self.region,
            self.clip,
        )


def view_frame(camera, render, width, height):
    """(left, right, bottom, top) of the camera's view rectangle for a width x height image.

    At distance 1 for a perspective camera, in camera units for an orthographic one. This
    follows Blender's own view plane (BKE_camera_params_compute_viewplane): the sensor fit
    picks the dimension the sensor (or ortho scale) spans, pixel aspect stretches the other,
    and shift is a fraction of the fitted dimension.
    """
    aspect_x = width * render.pixel_aspect_x
    aspect_y = height * render.pixel_aspect_y
    ycor = render.pixel_aspect_y / render.pixel_aspect_x
    fit = camera.sensor_fit
    if fit == "AUTO":
        fit = "HORIZONTAL" if aspect_x >= aspect_y else "VERTICAL"
    if camera.type == "ORTHO":
        extent = camera.ortho_scale
    else:
        # AUTO uses the sensor width for whichever dimension is larger.
        sensor = camera.sensor_height if camera.sensor_fit == "VERTICAL" else camera.sensor_width
        extent = sensor / camera.lens
    viewfac = width if fit == "HORIZONTAL" else ycor * height
    pixel_size = extent / viewfac
    dx = camera.shift_x * viewfac
    dy = camera.shift_y * viewfac
    return (
        (-0.5 * width + dx) * pixel_size,
        (0.5 * width + dx) * pixel_size,
        (-0.5 * ycor * height + dy) * pixel_size,
        (0.5 * ycor * height + dy) * pixel_size,
    )


def projection(camera):
    if camera.type == "PANO":
        raise scene_error("Cellcast cannot render a panoramic camera; use a perspective or orthographic one")
    return "orthographic" if camera.type == "ORTHO" else "perspective"


def camera_pose(matrix_world):
    """(4, 4) a camera's world matrix without scale: Blender ignores a camera's scale when
    rendering, and keeping camera units equal to world units makes ray lengths (density)
    and depth world units. As Matrix.decompose, a mirroring scale is taken as negative on
    every axis, so what remains is a rotation."""
    pose = np.array(matrix_world, dtype=np.float64)
    rotation = pose[:3, :3] / np.linalg.norm(pose[:3, :3], axis=0)
    if np.linalg.det(rotation) < 0:
        rotation = -rotation
    pose[:3, :3] = rotation
    pose[3] = (0.0, 0.0, 0.0, 1.0)
    return pose


def border_region(render, width, height):
    """The render border as the core's region (x0, y0, x1, y1), rows from the top, or None.

    Truncated to whole pixels as Blender does for the border it clamps the result to.
    """
    if not render.use_border:
        return None
    x0 = int(render.border_min_x * width)
    x1 = int(render.border_max_x * width)
    y0 = int(render.border_min_y * height)  # from the bottom, as Blender counts
    y1 = int(render.border_max_y * height)
    if x1 <= x0 or y1 <= y0:
        raise scene_error("The render border is empty")
    return (x0, height - y1, x1, height - y0)


def scene_camera_view(camera_object, render, width, height):
    """The View of a render through the scene's camera (with its border, if any)."""
    camera = camera_object.data
    return View(
        camera_pose(camera_object.matrix_world),
        projection(camera),
        int(width),
        int(height),
        view_frame(camera, render, width, height),
        border_region(render, width, height),
        (camera.clip_start, camera.clip_end),
    )


def frame_from_projection(matrix, perspective):
    """(left, right, bottom, top) of an OpenGL-style projection matrix (the viewport's window
    matrix, or a camera's calc_matrix_camera): where clip space x, y = +-1 lands at distance 1
    (perspective) or in view units (orthographic)."""
    if perspective:
        # x_ndc = (m00 x + m02 z) / -z at z = -1.
        return (
            (-1 + matrix[0][2]) / matrix[0][0],
            (1 + matrix[0][2]) / matrix[0][0],
            (-1 + matrix[1][2]) / matrix[1][1],
            (1 + matrix[1][2]) / matrix[1][1],
        )
    return (
        (-1 - matrix[0][3]) / matrix[0][0],
        (1 - matrix[0][3]) / matrix[0][0],
        (-1 - matrix[1][3]) / matrix[1][1],
        (1 - matrix[1][3]) / matrix[1][1],
    )


def clip_from_projection(matrix, perspective):
    """(near, far) camera-space depths of an OpenGL-style projection matrix: where clip-space
    z = -1 and +1 land. An orthographic viewport's near depth is negative (it sees behind
    its view point)."""
    m22, m23 = matrix[2][2], matrix[2][3]
    if perspective:
        return m23 / (m22 - 1.0), m23 / (m22 + 1.0)
    return (m23 + 1.0) / m22, (m23 - 1.0) / m22


def viewport_view(region_3d, width, height):
    """The View of a 3D viewport (its own view, or the camera's in camera view) at
    width x height pixels, with the viewport's clipping."""
    perspective = region_3d.is_perspective
    window = region_3d.window_matrix
    pose = camera_pose(np.linalg.inv(np.array(region_3d.view_matrix, dtype=np.float64)))
    near, far = clip_from_projection(window, perspective)
    if not perspective:
        # The core sees depths >= 0 only: move the view point back to the near plane
        # (along the view's +Z, its third column).
        pose[:3, 3] -= near * pose[:3, 2]
        near, far = 0.0, far - near
    near = max(near, 0.0)
    if not far > near:
        far = float("inf")
    return View(
        pose,
        "perspective" if perspective else "orthographic",
        int(width),
        int(height),
        frame_from_projection(window, perspective),
        clip=(near, far),
    )


@dataclasses.dataclass(frozen=True, eq=False)
class Culling:
    """What a final render builds a volume's mesh for: the cells no ray of the view reaches
    at any of the mesh's placements (its instances) are left out (the core's view culling,
    Mesh(views=...)), the rays of every sample and lens point the render's `sampling` casts
    (render_options.sampling_options) included. `key` is equal exactly when the views are."""

    views: list  # [(cellcast_core.Camera, (4, 4) object to world, sampling)]
    key: tuple

    @classmethod
    def of(cls, view, sampling, placements):
        camera = view.core_camera()
        placements = [np.asarray(m, dtype=np.float64) for m in placements]
        return cls(
            [(camera, m, sampling) for m in placements],
            (view.key, repr(sorted(sampling.items())), tuple(tuple(m.ravel()) for m in placements)),
        )


def is_animated(obj):
    """Whether an object (a camera, a volume) may move or change over the frames: it, its
    data or a parent has keyframes, drivers or NLA strips, or constraints."""

    def moving(animation_data):
        return animation_data is not None and bool(
            animation_data.action or len(animation_data.drivers) or len(animation_data.nla_tracks)
        )

    while obj is not None:
        if moving(obj.animation_data) or len(obj.constraints) or moving(getattr(obj.data, "animation_data", None)):
            return True
        obj = obj.parent
    return False
