"""Camera matrices for the core's tests, in Blender's convention (looking down local -Z)."""

import numpy as np


def look_at(eye, target, up=(0.0, 0.0, 1.0)):
    """cam_to_world of a camera at `eye` whose -Z axis points at `target`."""
    eye = np.asarray(eye, dtype=np.float64)
    forward = np.asarray(target, dtype=np.float64) - eye
    forward /= np.linalg.norm(forward)
    up = np.asarray(up, dtype=np.float64)
    if abs(np.dot(up, forward)) > 0.999:
        up = np.array([0.0, 1.0, 0.0]) if abs(forward[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    right = np.cross(forward, up)
    right /= np.linalg.norm(right)
    true_up = np.cross(right, forward)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = right, true_up, -forward, eye
    return m


def axis_view(axis, sign, distance, centre):
    """An exact axis-aligned cam_to_world: the camera sits at `centre` + sign*distance along
    `axis` and looks back along it. Its Y is the next-but-one world axis and its X the
    next one (negated when sign < 0, to stay right-handed), so pixel centres at exact frame
    coordinates land on exact world coordinates."""
    x, y = np.zeros(3), np.zeros(3)
    x[(axis + 1) % 3] = sign
    y[(axis + 2) % 3] = 1.0
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2] = x, y, np.cross(x, y)
    m[:3, 3] = np.asarray(centre, dtype=np.float64) + distance * m[:3, 2]
    return m


def pixel_rays(cam_to_world, projection, width, height, frame):
    """Origins and unit camera-space directions (mapped to world) of every pixel centre,
    computed independently of the core: (H, W, 3) arrays."""
    left, right, bottom, top = frame
    cols = left + (np.arange(width) + 0.5) * (right - left) / width
    rows = top - (np.arange(height) + 0.5) * (top - bottom) / height
    x, y = np.meshgrid(cols, rows)
    rot, eye = cam_to_world[:3, :3], cam_to_world[:3, 3]
    if projection == "perspective":
        d = np.stack([x, y, -np.ones_like(x)], axis=-1)
        d /= np.linalg.norm(d, axis=-1, keepdims=True)
        return np.broadcast_to(eye, d.shape), d @ rot.T
    o = np.stack([x, y, np.zeros_like(x)], axis=-1) @ rot.T + eye
    return o, np.broadcast_to(-rot[:, 2], o.shape)
