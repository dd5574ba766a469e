"""Framing a new volume: the scene's camera aimed at it when it does not see it whole, a
camera added when the scene has none. A volume imported into Blender's startup scene (its
camera looks at the origin from 10 units away) would otherwise run off the picture."""

import math

import bpy
from bpy_extras.object_utils import world_to_camera_view
from mathutils import Vector

# Room left around the volume: its bounding sphere fills this fraction of the narrower view.
FILL = 0.85
# Where a new camera looks from, relative to the volume's centre: front, right and above it.
NEW_CAMERA_DIRECTION = Vector((0.55, -0.7, 0.45)).normalized()


def _world_corners(obj):
    return [obj.matrix_world @ Vector(corner) for corner in obj.bound_box]


def sees_whole(scene, camera, obj):
    """Whether every corner of the object's bounding box is inside the camera's picture,
    between its clip start and end."""
    bpy.context.view_layer.update()  # the new object's world matrix
    for corner in _world_corners(obj):
        x, y, depth = world_to_camera_view(scene, camera, corner)
        if not (0.0 <= x <= 1.0 and 0.0 <= y <= 1.0 and camera.data.clip_start <= depth <= camera.data.clip_end):
            return False
    return True


def _narrow_half_angle(scene, data):
    """Half the camera's field of view across the picture's narrower side (perspective)."""
    width = scene.render.resolution_x * scene.render.pixel_aspect_x
    height = scene.render.resolution_y * scene.render.pixel_aspect_y
    wide = data.sensor_fit == 'HORIZONTAL' or (data.sensor_fit == 'AUTO' and width >= height)
    sensor = data.sensor_height if data.sensor_fit == 'VERTICAL' else data.sensor_width
    half_fitted = math.atan(0.5 * sensor / data.lens)
    fitted, other = (width, height) if wide else (height, width)
    half_other = math.atan(math.tan(half_fitted) * other / fitted)
    return min(half_fitted, half_other), max(width, height) / min(width, height)


def aim_camera(scene, camera, obj):
    """Put the camera on its current line of sight (or the default one) through the volume's
    centre, far enough for the whole bounding sphere to show."""
    corners = _world_corners(obj)
    centre = sum(corners, Vector()) / len(corners)
    radius = max((c - centre).length for c in corners)
    offset = camera.matrix_world.translation - centre
    direction = offset.normalized() if offset.length > 1e-9 else NEW_CAMERA_DIRECTION
    data = camera.data
    if data.type == 'ORTHO':
        _, aspect = _narrow_half_angle(scene, data)
        data.ortho_scale = 2.0 * radius / FILL * aspect
        distance = 2.0 * radius + data.clip_start
    else:
        half_angle, _ = _narrow_half_angle(scene, data)
        distance = radius / (FILL * math.sin(half_angle))
    camera.location = centre + direction * distance
    camera.rotation_euler = (-direction).to_track_quat('-Z', 'Y').to_euler()
    data.clip_end = max(data.clip_end, distance + 2.0 * radius)


def frame_volume(context, obj):
    """Make the scene's camera see `obj` whole; a sentence saying what was done, or None."""
    scene = context.scene
    camera = scene.camera
    if camera is None:
        camera = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
        scene.collection.objects.link(camera)
        scene.camera = camera
        aim_camera(scene, camera, obj)
        return "Added a camera framing the volume"
    if camera.data.type == 'PANO' or sees_whole(scene, camera, obj):
        return None
    aim_camera(scene, camera, obj)
    return f"Aimed the camera {camera.name!r} at the volume"
