"""What the scenarios (the Blender side of each test, in the test_*.py files) share:
building scenes with bpy and the extension's public surface (operators, properties), as a
user's script would, and reaching the add-on's modules by their installed name.

Imported inside Blender only (it imports bpy); the scenarios import it when they run.
"""

import importlib
import types

import bpy
from mathutils import Euler

ADDON = "bl_ext.user_default.cellcast"
ENGINE = "CELLCAST"


def addon_module(name):
    """The installed add-on's module `name` (e.g. "engine.viewport"), as Blender loaded it."""
    return importlib.import_module(f"{ADDON}.{name}")


def mesh_builds():
    """How many core meshes the add-on built in this session."""
    return addon_module("export.mesh_cache").mesh_cache.builds


# --- scene building ---------------------------------------------------------------------------


def empty_scene(width, height, percentage=100):
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    scene.render.engine = ENGINE
    scene.render.resolution_x, scene.render.resolution_y = width, height
    scene.render.resolution_percentage = percentage
    scene.render.film_transparent = True
    return scene


def add_camera(
    scene,
    location,
    rotation=(0.0, 0.0, 0.0),
    ortho_scale=None,
    lens=50.0,
    shift=(0.0, 0.0),
    sensor_fit="AUTO",
    kind=None,
):
    data = bpy.data.cameras.new("Camera")
    data.type = kind or ("ORTHO" if ortho_scale else "PERSP")
    if ortho_scale:
        data.ortho_scale = ortho_scale
    data.lens = lens
    data.shift_x, data.shift_y = shift
    data.sensor_fit = sensor_fit
    camera = bpy.data.objects.new("Camera", data)
    camera.location = location
    camera.rotation_euler = Euler(rotation)
    scene.collection.objects.link(camera)
    scene.camera = camera
    return camera


def import_volume(path, frame_camera=False, legend=False, composite_surfaces=False, **options):
    """Import as File > Import does; the tests' cameras are placed on purpose (some inside or
    beside the volume), so the camera is not framed unless asked, nor are their surfaces composited
    under the volume (Composite over Surfaces) unless asked, and their pixels are the
    volume's alone, so its colour legend is off unless asked."""
    bpy.ops.cellcast.import_volume(
        filepath=path, frame_camera=frame_camera, composite_surfaces=composite_surfaces, **options
    )
    obj = bpy.context.object
    obj.cellcast.show_legend = legend
    return obj


def ramp_alpha_only(settings):
    """The opacity curve flat at 1, so that the colour ramp's alpha alone is the opacity (as a
    test sets it)."""
    transfer_function = addon_module("volume_object.transfer_function")
    flat = addon_module("volume_object.opacity_curves").preset_points("FLAT")
    transfer_function.set_opacity_points(transfer_function.opacity_curve(settings.transfer_function), flat)


def constant_transfer_function(obj, opacity, density, color=(1.0, 1.0, 1.0)):
    """Every scalar maps to `color` with `opacity` (a colour map not shared with other volumes): extinction = opacity * density per world
    unit (absolute density, as analytic answers take it)."""
    settings = obj.cellcast
    settings.share_colour_map = False  # this object's own map, whatever other volumes show the field
    ramp = settings.color_ramp
    for element in ramp.elements:
        element.color = (*color, opacity)
    ramp_alpha_only(settings)
    settings.use_auto_range = False
    settings.range_min, settings.range_max = 0.0, 1.0
    settings.density_mode = "ABSOLUTE"
    settings.density = density


def world_background(scene, color, strength):
    """A new World for the scene whose Background node is `color` x `strength`; the World."""
    world = scene.world = bpy.data.worlds.new("World")
    if bpy.app.version < (5, 0, 0):
        world.use_nodes = True  # 5.0+: a world always uses its nodes
    background = next(node for node in world.node_tree.nodes if node.type == "BACKGROUND")
    background.inputs["Color"].default_value = (*color, 1.0)
    background.inputs["Strength"].default_value = strength
    return world


def enable_passes(scene):
    view_layer = scene.view_layers[0]
    view_layer.use_pass_z = True
    view_layer.cellcast.use_pass_cells = True
    view_layer.cellcast.use_pass_failed = True


def save_animation(sequence_pattern, blend_path, frames):
    """A .blend rendering a file sequence's `frames` (first, last) to //out/frame_####.png,
    saved before the import so that the volume's path is stored relative to it, the
    sequence chosen in the import; the imported object."""
    scene = empty_scene(16, 16)
    bpy.ops.wm.save_as_mainfile(filepath=blend_path)
    add_camera(scene, location=(0.0, 0.0, 10.0), ortho_scale=4.0)
    obj = import_volume(sequence_pattern.replace("####", "0001"), use_sequence=True)  # whatever the files hold
    constant_transfer_function(obj, 1.0, 0.5)
    scene.frame_start, scene.frame_end = frames
    scene.render.image_settings.file_format = "PNG"
    scene.render.filepath = "//out/frame_####"
    bpy.ops.wm.save_as_mainfile(filepath=blend_path)
    return obj


# --- rendering --------------------------------------------------------------------------------


def printed_by(action):
    """(the RuntimeError's message or None, what Blender printed to stdout meanwhile) of
    action(): in background mode the reports of operators and render engines (warnings,
    info) are printed there, the errors raised as RuntimeError."""
    import ctypes
    import os
    import sys
    import tempfile

    libc = ctypes.CDLL(None)
    sys.stdout.flush()
    libc.fflush(None)
    saved = os.dup(1)
    error = None
    with tempfile.TemporaryFile() as capture:
        os.dup2(capture.fileno(), 1)
        try:
            action()
        except RuntimeError as raised:
            error = str(raised)
        finally:
            sys.stdout.flush()
            libc.fflush(None)
            os.dup2(saved, 1)
            os.close(saved)
        capture.seek(0)
        printed = capture.read().decode(errors="replace")
    sys.stdout.write(printed)  # still in the session's log
    return error, printed


def write_multilayer_exr(scene, path):
    settings = scene.render.image_settings
    if bpy.app.version >= (5, 0, 0):
        settings.media_type = "MULTI_LAYER_IMAGE"  # 5.0+: chosen before the file format
    settings.file_format = "OPEN_EXR_MULTILAYER"
    settings.color_depth = "32"
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)
    return path + ".exr"  # a still's file is the path and the format's extension


def render_error(scene):
    """The error message of a render expected to fail, or None when it succeeds."""
    try:
        bpy.ops.render.render()
    except RuntimeError as error:
        return str(error)
    return None


def render_engines():
    """The bl_idname of each Python render engine registered."""
    return [getattr(engine, "bl_idname", engine.__name__) for engine in bpy.types.RenderEngine.__subclasses__()]


def engine_selectable():
    """Whether the scene's Render Engine list offers Cellcast."""
    render = bpy.context.scene.render
    try:
        render.engine = ENGINE
    except TypeError:
        return False
    return render.engine == ENGINE


# --- viewports --------------------------------------------------------------------------------
# A viewport needs a window (none in background mode): a camera's matrices stand in for the
# RegionView3D of a viewport looking through it.


def camera_region_3d(camera_object, width, height):
    """What a 3D viewport looking through `camera_object` at width x height gives view_draw."""
    depsgraph = bpy.context.evaluated_depsgraph_get()
    return types.SimpleNamespace(
        view_matrix=camera_object.matrix_world.inverted(),
        window_matrix=camera_object.calc_matrix_camera(depsgraph, x=width, y=height),
        is_perspective=camera_object.data.type != "ORTHO",
    )


def camera_viewport_view(camera_object, width, height):
    """The add-on's View of a viewport looking through `camera_object` (export.views)."""
    return addon_module("export.views").viewport_view(camera_region_3d(camera_object, width, height), width, height)


def scene_snapshot():
    """The add-on's snapshot of the current scene (export.snapshot), as view_update takes it."""
    return addon_module("export.snapshot").snapshot_scene(bpy.context.evaluated_depsgraph_get())


def preview_scene(cube_path, width, height, camera):
    """(scene, camera, volume) of a cube seen by a camera, as the preview tests use it."""
    scene = empty_scene(width, height)
    camera_object = add_camera(scene, **camera)
    obj = import_volume(cube_path)
    obj.rotation_euler = (0.4, 0.2, 0.0)
    constant_transfer_function(obj, 1.0, 0.6)
    return scene, camera_object, obj


def preview_events(worker, request=None):
    """The worker's events (of one request) as JSON: dicts, stats cut to "cancelled"."""
    found = []
    for event in worker.events():
        if request is None or event.request == request:
            found.append(
                {
                    "kind": event.kind,
                    "request": event.request,
                    "step": event.step,
                    "width": event.width,
                    "height": event.height,
                    "message": event.message,
                    "stats": event.stats and {"cancelled": event.stats["cancelled"]},
                }
            )
    return found
