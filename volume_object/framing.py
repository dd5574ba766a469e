"""Framing a new volume: the scene's camera aimed at it when it does not show it whole or shows
it small, a camera added when the scene has none. A volume imported into Blender's startup scene
(its camera looks at the origin from 11 units away) would otherwise run off the picture, or be a
few pixels (a 7 cm antenna at 11 m).

The volume is measured by its boundary points (the object's mesh vertices) projected through
the camera, not by a bounding sphere, so that long thin volumes fill the frame too. Aiming keeps
the camera's orientation (a new camera gets NEW_CAMERA_DIRECTION) and moves it, or sets an
orthographic camera's scale, so that the projection fills FILL of the frame's width or height,
whichever it reaches first, centred."""

import bpy
import numpy as np
from mathutils import Vector

# The share of the frame's width or height a framed volume fills (the other side less).
FILL = 0.85
# Below this share of the frame's width and height alike, a volume the camera sees is re-framed.
MIN_SHARE = 0.6
# Where a new camera looks from, relative to the volume's centre: front, right and above it.
NEW_CAMERA_DIRECTION = Vector((0.55, -0.7, 0.45)).normalized()


def _boundary_points(obj):
    """(N, 3) world coordinates of the object's mesh vertices (the volume's boundary)."""
    bpy.context.view_layer.update()  # the new objects' world matrices
    mesh = obj.data
    points = np.empty(len(mesh.vertices) * 3, dtype=np.float64)
    mesh.vertices.foreach_get("co", points)
    matrix = np.array(obj.matrix_world)
    return points.reshape(-1, 3) @ matrix[:3, :3].T + matrix[:3, 3]


def _frame_bounds(scene, data):
    """((left, right), (bottom, top)) of the camera's frame in camera space: at unit distance
    for a perspective camera (tangents), in world units for an orthographic one. Blender's
    view_frame takes the sensor fit, the aspect and the shift into account."""
    corners = [Vector(c) for c in data.view_frame(scene=scene)]
    depth = 1.0 if data.type == "ORTHO" else -corners[0].z
    xs, ys = [c.x / depth for c in corners], [c.y / depth for c in corners]
    return (min(xs), max(xs)), (min(ys), max(ys))


def _camera_space(camera, points):
    """(N, 3) points in the camera's axes: x right, y up, -z forward."""
    matrix = np.array(camera.matrix_world.inverted())
    return points @ matrix[:3, :3].T + matrix[:3, 3]


def frame_share(scene, camera, points):
    """(x span, y span) of the points' projection as fractions of the frame's width and
    height, or None when a point lies outside the frame or the clip range."""
    data = camera.data
    local = _camera_space(camera, points)
    depth = -local[:, 2]
    if not ((depth >= data.clip_start) & (depth <= data.clip_end)).all():
        return None
    scale = np.ones_like(depth) if data.type == "ORTHO" else depth
    spans = []
    for axis, (low, high) in enumerate(_frame_bounds(scene, data)):
        u = (local[:, axis] / scale - low) / (high - low)
        if u.min() < 0.0 or u.max() > 1.0:
            return None
        spans.append(float(u.max() - u.min()))
    return tuple(spans)


def _centred(offsets, widths):
    """t with max((offsets - t) / widths) == max((t - offsets) / widths): the shift that centres
    the projections offsets / widths of a perspective view (widths > 0), by bisection (the two
    sides are monotone in t)."""
    low, high = float(offsets.min()), float(offsets.max())
    for _ in range(60):
        t = 0.5 * (low + high)
        if np.max((offsets - t) / widths) > np.max((t - offsets) / widths):
            low = t
        else:
            high = t
    return 0.5 * (low + high)


def _aim_perspective(scene, data, local):
    """(camera position in the camera-aligned axes of `local`, nearest and farthest depth).

    A point at (x, y, z) seen from (tx, ty, d) lies at (x - tx) / (d - z) across; with the
    frame's half-width h at unit distance and its centre c (the shift), it is inside FILL of
    the frame when |x + c z - (tx + c d)| <= FILL h (d - z). The smallest d meeting that for
    every point is max(A - t/k, B + t/k) minimised over t = tx + c d, with k = FILL h,
    A = max(z + x'/k), B = max(z - x'/k), x' = x + c z: d = (A + B) / 2 at t = k (A - B) / 2.
    The axis needing the larger d sets it; the other is then centred."""
    bounds = _frame_bounds(scene, data)
    z = local[:, 2]
    shifted = [local[:, axis] + 0.5 * (low + high) * z for axis, (low, high) in enumerate(bounds)]
    needed = []
    for x, (low, high) in zip(shifted, bounds):
        k = FILL * 0.5 * (high - low)
        needed.append(0.5 * (np.max(z + x / k) + np.max(z - x / k)))
    # Never inside the volume: in front of its nearest point by a little at least.
    distance = max(*needed, float(z.max()) + 1e-3 * float(np.ptp(local, axis=0).max()))
    position = [_centred(x, distance - z) - 0.5 * (low + high) * distance for x, (low, high) in zip(shifted, bounds)]
    return Vector((*position, distance)), float((distance - z).min()), float((distance - z).max())


def _aim_orthographic(scene, data, local):
    """As _aim_perspective for an orthographic camera: its scale set so that the points' box
    fills FILL of the frame's width or height, the frame centred on the box."""
    low, high = local.min(axis=0), local.max(axis=0)
    # The frame at ortho scale 1: its extent and its centre (the shift) both scale with it.
    unit = [(a / data.ortho_scale, b / data.ortho_scale) for a, b in _frame_bounds(scene, data)]
    data.ortho_scale = max(max((high[axis] - low[axis]) / (b - a) for axis, (a, b) in enumerate(unit)), 1e-9) / FILL
    position = [0.5 * (low[axis] + high[axis]) - 0.5 * (a + b) * data.ortho_scale for axis, (a, b) in enumerate(unit)]
    distance = float(high[2]) + 2.0 * data.clip_start
    return Vector((*position, distance)), distance - float(high[2]), distance - float(low[2])


def aim_camera(scene, camera, points):
    """Move the camera, its orientation kept, so that the points' projection fills FILL of the
    frame's width or height and is centred; widen its clip range to hold them."""
    bpy.context.view_layer.update()
    rotation = camera.matrix_world.to_3x3().normalized()
    local = points @ np.array(rotation)  # the points in the camera's axes (rows of p . axis)
    data = camera.data
    aim = _aim_orthographic if data.type == "ORTHO" else _aim_perspective
    position, nearest, farthest = aim(scene, data, local)
    matrix = camera.matrix_world.copy()
    matrix.translation = rotation @ position
    camera.matrix_world = matrix  # a parented camera's location is worked out by Blender
    data.clip_start = min(data.clip_start, 0.5 * nearest)
    data.clip_end = max(data.clip_end, 1.01 * farthest)


def frame_volumes(context, objects):
    """Make the scene's camera show the `objects` together whole over a useful share of the
    frame; a sentence saying what was done, or None."""
    scene = context.scene
    camera = scene.camera
    points = np.concatenate([_boundary_points(obj) for obj in objects])
    if len(points) == 0:
        return None
    if camera is None:
        camera = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
        scene.collection.objects.link(camera)
        scene.camera = camera
        camera.rotation_euler = (-NEW_CAMERA_DIRECTION).to_track_quat("-Z", "Y").to_euler()
        aim_camera(scene, camera, points)
        return "Added a camera framing the volume"
    if camera.data.type == "PANO":
        return None
    share = frame_share(scene, camera, points)
    if share is not None and max(share) >= MIN_SHARE:
        return None
    aim_camera(scene, camera, points)
    return f"Aimed the camera {camera.name!r} at the volume"
