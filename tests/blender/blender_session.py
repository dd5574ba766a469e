"""One Blender session of a test, run as `<venv python> blender_session.py SCENARIO JSON_ARGS`.

bpy renders one scene setup per process reliably, so each test scenario runs in a fresh
process; conftest.py starts it with BLENDER_USER_RESOURCES pointing at a sandbox where the
extension zip was installed. The scenario's result is printed as one JSON line after
RESULT_MARKER. This file only uses bpy and the extension's public surface (operators,
properties), as a user's script would, except where a test checks the mesh cache.
"""

import json
import os
import sys
import traceback
import types

import bpy  # first: it puts Blender's own modules (addon_utils...) on the path

import addon_utils
from bpy_extras.object_utils import world_to_camera_view
from mathutils import Euler, Vector

RESULT_MARKER = "CELLCAST_RESULT "
ADDON = "bl_ext.user_default.cellcast"
ENGINE = "CELLCAST"


# --- scene building ---------------------------------------------------------------------------

def empty_scene(width, height, percentage=100):
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    scene.render.engine = ENGINE
    scene.render.resolution_x, scene.render.resolution_y = width, height
    scene.render.resolution_percentage = percentage
    scene.render.film_transparent = True
    return scene


def add_camera(scene, location, rotation=(0.0, 0.0, 0.0), ortho_scale=None, lens=50.0,
               shift=(0.0, 0.0), sensor_fit='AUTO', kind=None):
    data = bpy.data.cameras.new("Camera")
    data.type = kind or ('ORTHO' if ortho_scale else 'PERSP')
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


def import_volume(path, **options):
    bpy.ops.cellcast.import_volume(filepath=path, **options)
    return bpy.context.object


def constant_transfer_function(obj, opacity, density, color=(1.0, 1.0, 1.0)):
    """Every scalar maps to `color` with `opacity`: extinction = opacity * density per world unit."""
    settings = obj.cellcast
    ramp = settings.color_ramp
    for element in ramp.elements:
        element.color = (*color, opacity)
    settings.use_auto_range = False
    settings.range_min, settings.range_max = 0.0, 1.0
    settings.density = density


def write_multilayer_exr(scene, path):
    settings = scene.render.image_settings
    if bpy.app.version >= (5, 0, 0):
        settings.media_type = 'MULTI_LAYER_IMAGE'  # 5.0+: chosen before the file format
    settings.file_format = 'OPEN_EXR_MULTILAYER'
    settings.color_depth = '32'
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)
    return path + ".exr"  # a still's file is the path and the format's extension


def enable_passes(scene):
    view_layer = scene.view_layers[0]
    view_layer.use_pass_z = True
    view_layer.cellcast.use_pass_cells = True
    view_layer.cellcast.use_pass_failed = True


def render_layers_node(scene):
    """A Render Layers node in the scene's compositor (a node group from 5.0 on)."""
    if bpy.app.version >= (5, 0, 0):
        tree = bpy.data.node_groups.new("Compositor", "CompositorNodeTree")
        scene.compositing_node_group = tree
    else:
        scene.use_nodes = True
        tree = scene.node_tree
    return tree.nodes.new("CompositorNodeRLayers")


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


def mesh_builds():
    return sys.modules[ADDON + ".engine.mesh_cache"].mesh_cache.builds


# --- scenarios --------------------------------------------------------------------------------

def install(zip_path):
    bpy.ops.extensions.package_install_files(filepath=zip_path, repo="user_default", enable_on_install=True)
    bpy.ops.wm.save_userpref()
    return {
        "enabled": ADDON in bpy.context.preferences.addons,
        "selectable": engine_selectable(),
        "engines": render_engines(),
        "module": sys.modules[ADDON].__file__,
    }


def registration():
    """What registering put into Blender, and that unregistering takes it all out again."""
    lens_panel = bpy.types.DATA_PT_lens
    state = {
        "engines": render_engines(),
        "lens_panel": ENGINE in lens_panel.COMPAT_ENGINES,
        "freestyle_panel": ENGINE in bpy.types.RENDER_PT_freestyle.COMPAT_ENGINES,
        "import_operator": hasattr(bpy.ops.cellcast, "import_volume"),
        "object_settings": hasattr(bpy.types.Object, "cellcast"),
    }
    addon_utils.disable(ADDON, default_set=True)
    state["after_unregister"] = {
        "selectable": engine_selectable(),
        "lens_panel": ENGINE in lens_panel.COMPAT_ENGINES,
        "object_settings": hasattr(bpy.types.Object, "cellcast"),
    }
    return state


def compositor_sockets(cube_path):
    """The Render Layers node's sockets with Cellcast's passes off, then on."""
    scene = empty_scene(8, 8)
    import_volume(cube_path)
    node = render_layers_node(scene)
    found = {"off": [s.name for s in node.outputs if s.enabled]}
    enable_passes(scene)
    found["on"] = [s.name for s in node.outputs if s.enabled]
    return found


def render_cube(cube_path, out_path, scale, location, opacity, density, width=64, height=48, clip=None,
                integration='AVERAGE'):
    """A constant-field cube under an orthographic camera looking down -Z, all passes on;
    `clip` is the camera's (clip_start, clip_end)."""
    scene = empty_scene(width, height)
    scene.cellcast.integration = integration
    camera = add_camera(scene, location=(0.0, 0.0, 10.0), ortho_scale=4.0)
    if clip:
        camera.data.clip_start, camera.data.clip_end = clip
    obj = import_volume(cube_path)
    obj.scale = scale
    obj.location = location
    constant_transfer_function(obj, opacity, density)
    enable_passes(scene)
    return {"exr": write_multilayer_exr(scene, out_path), "view_layer": scene.view_layers[0].name}


def two_cubes(cube_path, out_path, opacity, density):
    """Two cubes one behind the other along the view axis (composited front to back)."""
    scene = empty_scene(32, 32)
    add_camera(scene, location=(0.0, 0.0, 10.0), ortho_scale=6.0)
    for z, color in ((2.0, (1.0, 0.0, 0.0)), (-2.0, (0.0, 0.0, 1.0))):
        obj = import_volume(cube_path)
        obj.location = (0.0, 0.0, z)
        constant_transfer_function(obj, opacity, density, color)
    return {"exr": write_multilayer_exr(scene, out_path)}


def world_point(cube_path, out_path, point, camera, width, height, percentage=100):
    """A small cube centred on a world point; where world_to_camera_view says it must land."""
    scene = empty_scene(width, height, percentage)
    camera_object = add_camera(scene, **camera)
    obj = import_volume(cube_path)
    obj.location = point
    obj.scale = (0.04, 0.04, 0.04)
    obj.rotation_euler = (0.3, 0.2, 0.1)
    constant_transfer_function(obj, 1.0, 200.0)
    ndc = world_to_camera_view(scene, camera_object, Vector(point))
    exr = write_multilayer_exr(scene, out_path)
    size = (scene.render.resolution_x * percentage // 100, scene.render.resolution_y * percentage // 100)
    return {"exr": exr, "ndc": list(ndc), "size": size}


def border(cube_path, out_dir, crop):
    """The same scene rendered whole and with a border (cropped to it or not)."""
    scene = empty_scene(100, 80, percentage=50)
    add_camera(scene, location=(0.3, -0.2, 6.0), lens=35.0)
    obj = import_volume(cube_path)
    obj.rotation_euler = (0.5, 0.4, 0.0)
    constant_transfer_function(obj, 1.0, 0.7)
    full = write_multilayer_exr(scene, os.path.join(out_dir, "full"))
    scene.render.use_border = True
    scene.render.use_crop_to_border = crop
    scene.render.border_min_x, scene.render.border_max_x = 0.25, 0.75
    scene.render.border_min_y, scene.render.border_max_y = 0.2, 0.6
    bordered = write_multilayer_exr(scene, os.path.join(out_dir, "border"))
    return {"full": full, "border": bordered}


def errors(cube_path, missing_path, bad_field_path, bad_cells_path):
    """Renders that must fail with a clear error."""
    found = {}
    scene = empty_scene(16, 16)
    found["no_camera"] = render_error(scene)
    add_camera(scene, location=(0.0, 0.0, 10.0), kind='PANO')
    import_volume(cube_path)
    found["panoramic"] = render_error(scene)
    scene.camera.data.type = 'PERSP'
    found["ok"] = render_error(scene)
    obj = bpy.context.object
    obj.cellcast.filepath = missing_path
    found["missing_file"] = render_error(scene)
    obj.cellcast.filepath = bad_field_path
    obj.cellcast.field = "no_such_field"
    found["unknown_field"] = render_error(scene)
    obj.cellcast.filepath = bad_cells_path
    obj.cellcast.field = "density"
    found["bad_cells"] = render_error(scene)
    return found


def mesh_cache(cube_path, hidden_missing_path):
    """What is rebuilt between renders: only a changed file, field or frame rebuilds the mesh."""
    scene = empty_scene(16, 16)
    camera = add_camera(scene, location=(0.0, 0.0, 10.0), ortho_scale=4.0)
    obj = import_volume(cube_path)
    hidden = import_volume(cube_path)
    hidden.cellcast.filepath = hidden_missing_path
    hidden.hide_render = True  # a hidden object's (missing) file must never be read
    builds = {}
    errors = [render_error(scene)]
    builds["first"] = mesh_builds()
    camera.location.x = 0.5
    obj.cellcast.color_ramp.elements[0].color = (1.0, 0.0, 0.0, 0.5)
    obj.location.y = 0.3
    errors.append(render_error(scene))
    builds["camera_ramp_transform"] = mesh_builds()
    obj.cellcast.field = "radius"
    errors.append(render_error(scene))
    builds["other_field"] = mesh_builds()
    return {"builds": builds, "errors": errors}


def transfer_function_reuse(cube_path):
    """Whether renders reuse the core TransferFunction (and so its pre-integration table)."""
    empty_scene(16, 16)
    obj = import_volume(cube_path)
    volumes = sys.modules[ADDON + ".engine.volumes"]

    def current():
        return volumes.scene_volumes(bpy.context.evaluated_depsgraph_get())[0].transfer_function

    first = current()
    obj.location.x = 0.5  # moving the object changes neither mesh nor transfer function
    moved = current()
    obj.cellcast.color_ramp.elements[0].color = (1.0, 0.0, 0.0, 0.5)
    recoloured = current()
    obj.cellcast.color_ramp.elements[0].color = (0.0, 0.0, 0.0, 0.0)
    obj.cellcast.color_ramp.elements[0].color = (1.0, 0.0, 0.0, 0.5)
    back = current()
    return {"moved_reuses": moved is first, "recoloured_is_new": recoloured is not first,
            "same_ramp_again_reuses": back is recoloured}


def projection_frames(cameras, width, height):
    """The engine's view rectangle of each camera, from the camera's settings and from the
    projection matrix Blender computes for it (what the viewport preview converts)."""
    scene = empty_scene(width, height)
    conversion = sys.modules[ADDON + ".engine.camera"]
    depsgraph = bpy.context.evaluated_depsgraph_get()
    found = []
    for settings in cameras:
        camera = add_camera(scene, location=(0.0, 0.0, 0.0), **settings)
        matrix = camera.calc_matrix_camera(depsgraph, x=width, y=height)
        found.append({
            "from_settings": conversion.view_frame(camera.data, scene.render, width, height),
            "from_projection": conversion.frame_from_projection(matrix, camera.data.type != 'ORTHO'),
        })
    return found


def viewport_preview(cube_path, out_path, camera):
    """The viewport preview's rendering, for a viewport in camera view, next to the F12 render.

    Drawing needs a GPU context (none in background mode), so this stops at the pixels:
    region_3d stands in for a viewport looking through the scene camera.
    """
    width, height = 40, 30
    scene = empty_scene(width, height)
    camera_object = add_camera(scene, **camera)
    obj = import_volume(cube_path)
    obj.rotation_euler = (0.4, 0.2, 0.0)
    constant_transfer_function(obj, 1.0, 0.6)
    exr = write_multilayer_exr(scene, out_path)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    region_3d = types.SimpleNamespace(
        view_matrix=camera_object.matrix_world.inverted(),
        window_matrix=camera_object.calc_matrix_camera(depsgraph, x=width, y=height),
        is_perspective=camera_object.data.type != 'ORTHO',
    )
    engine = sys.modules[ADDON + ".engine.render_engine"]
    view = sys.modules[ADDON + ".engine.camera"].viewport_view(region_3d, width, height)
    passes = engine.render_view(depsgraph, view)
    return {"exr": exr, "alpha": passes["Combined"][..., 3].tolist()}


class CheckingLayout:
    """Stands in for a panel's UILayout (none exists in background mode): every property a
    panel draws must exist, every operator and menu it names must be registered."""

    def __init__(self, drawn):
        self.drawn = drawn

    def _sub_layout(self, *args, **kwargs):
        return self

    row = column = box = split = _sub_layout

    def prop(self, data, name, **kwargs):
        assert name in data.bl_rna.properties, f"{data} has no property {name!r}"
        self.drawn.append(name)

    def prop_search(self, data, name, search_data, search_name, **kwargs):
        self.prop(data, name)
        self.prop(search_data, search_name)

    def template_color_ramp(self, data, name, **kwargs):
        assert getattr(data, name) is not None
        self.drawn.append(name)

    def operator(self, idname, **kwargs):
        module, name = idname.split(".")
        assert hasattr(getattr(bpy.ops, module), name), idname
        self.drawn.append(idname)

    def operator_enum(self, idname, property_name):
        self.operator(idname)
        module, name = idname.split(".")
        assert property_name in getattr(getattr(bpy.ops, module), name).get_rna_type().properties

    def menu(self, idname, **kwargs):
        assert hasattr(bpy.types, idname), idname
        self.drawn.append(idname)

    def label(self, **kwargs):
        self.drawn.append(kwargs.get("text", ""))


def panels_draw(cube_path):
    """Every Cellcast panel draws (as far as can be checked without a UI) for a volume object."""
    scene = empty_scene(8, 8)
    obj = import_volume(cube_path)
    context = types.SimpleNamespace(object=obj, scene=scene, view_layer=scene.view_layers[0], engine=ENGINE)
    found = {}
    for panel in (bpy.types.CELLCAST_PT_render, bpy.types.CELLCAST_PT_passes, bpy.types.CELLCAST_PT_volume,
                  bpy.types.CELLCAST_PT_transfer_function, bpy.types.CELLCAST_MT_transfer_function_presets):
        drawn = []
        assert not hasattr(panel, "poll") or panel.poll(context), panel.__name__
        panel.draw(types.SimpleNamespace(layout=CheckingLayout(drawn)), context)
        found[panel.__name__] = drawn
    return found


def import_files(paths):
    """Import each file into an empty scene; failures leave the scene unchanged."""
    found = {}
    for path in paths:
        empty_scene(8, 8)
        before = (len(bpy.data.objects), len(bpy.data.meshes), len(bpy.data.node_groups))
        try:
            bpy.ops.cellcast.import_volume(filepath=path)
        except RuntimeError as error:
            after = (len(bpy.data.objects), len(bpy.data.meshes), len(bpy.data.node_groups))
            found[path] = {"error": str(error), "unchanged": before == after}
            continue
        obj = bpy.context.object
        settings = obj.cellcast
        found[path] = {
            "name": obj.name,
            "faces": len(obj.data.polygons),
            "vertices": len(obj.data.vertices),
            "fields": {f.name: f.association for f in settings.fields},
            "field": settings.field,
            "association": settings.field_association,
            "filepath": settings.filepath,
            "frame_offset": settings.frame_offset,
            "range": [settings.range_min, settings.range_max],
        }
    return found


def reload_fields(first_path, second_path):
    """Pointing a volume object at another file and reloading lists that file's fields."""
    empty_scene(8, 8)
    obj = import_volume(first_path)
    before = [f.name for f in obj.cellcast.fields]
    obj.cellcast.filepath = second_path
    bpy.ops.cellcast.reload_fields()
    return {"before": before, "after": [f.name for f in obj.cellcast.fields], "field": obj.cellcast.field}


def demo_and_presets():
    """Add > Volume Mesh renders out of the box; presets and inversion edit the ramp."""
    scene = empty_scene(24, 24)
    add_camera(scene, location=(4.0, -4.0, 3.0), rotation=(1.1, 0.0, 0.78))
    bpy.ops.cellcast.add_demo_volume(resolution=6)
    obj = bpy.context.object
    ramp = obj.cellcast.color_ramp
    alpha_before = [ramp.evaluate(t / 4)[3] for t in range(5)]
    bpy.ops.cellcast.transfer_function_preset(preset='MAGMA')
    magma = [list(ramp.evaluate(t / 4)) for t in range(5)]
    bpy.ops.cellcast.transfer_function_invert()
    inverted = [list(ramp.evaluate(t / 4)) for t in range(5)]
    error = render_error(scene)
    return {
        "error": error,
        "fields": {f.name: f.association for f in obj.cellcast.fields},
        "alpha_before": alpha_before,
        "magma": magma,
        "inverted": inverted,
        "faces": len(obj.data.polygons),
    }


def save_animation(sequence_pattern, blend_path, frames):
    """A .blend rendering a two-frame file sequence to //out/frame_####.png, saved before the
    import so that the volume's path is stored relative to it."""
    scene = empty_scene(16, 16)
    bpy.ops.wm.save_as_mainfile(filepath=blend_path)
    add_camera(scene, location=(0.0, 0.0, 10.0), ortho_scale=4.0)
    obj = import_volume(sequence_pattern.replace("####", "0001"))
    constant_transfer_function(obj, 1.0, 0.5)
    scene.frame_start, scene.frame_end = frames
    scene.render.image_settings.file_format = 'PNG'
    scene.render.filepath = "//out/frame_####"
    bpy.ops.wm.save_as_mainfile(filepath=blend_path)
    return {"filepath": obj.cellcast.filepath, "frame_offset": obj.cellcast.frame_offset}


def render_animation(blend_path):
    """What `blender -b scene.blend -a` does, with the extension enabled explicitly as on
    --factory-startup workers."""
    bpy.ops.wm.open_mainfile(filepath=blend_path)
    try:
        bpy.ops.render.render(animation=True)
    except RuntimeError as error:
        return {"error": str(error), "builds": mesh_builds()}
    return {"error": None, "builds": mesh_builds()}


def readme_walkthrough(path, out_path):
    """The README's steps on a real result: import, pick the field, apply a preset, turn
    on the passes, render (F12's operator) to a multilayer EXR."""
    scene = empty_scene(96, 72)
    obj = import_volume(path)
    # Frame the volume: look at its bounding box's centre from a corner direction.
    corners = [Vector(c) for c in obj.bound_box]
    centre = sum(corners, Vector()) / 8
    size = max((c - centre).length for c in corners)
    location = centre + Vector((1.0, -1.2, 0.8)).normalized() * 3.0 * size
    camera = add_camera(scene, location=location, lens=35.0)
    camera.rotation_euler = (centre - location).to_track_quat('-Z', 'Y').to_euler()
    obj.cellcast.field = "t"
    bpy.ops.cellcast.transfer_function_preset(preset='INFERNO')
    enable_passes(scene)
    return {"exr": write_multilayer_exr(scene, out_path), "association": obj.cellcast.field_association,
            "range": [obj.cellcast.range_min, obj.cellcast.range_max]}


SCENARIOS = {f.__name__: f for f in (
    install, registration, panels_draw, compositor_sockets, projection_frames, viewport_preview, render_cube, two_cubes, world_point, border, errors, mesh_cache,
    transfer_function_reuse,
    import_files, reload_fields, demo_and_presets, save_animation, render_animation, readme_walkthrough,
)}


def main():
    name, args = sys.argv[1], json.loads(sys.argv[2])
    if name != "install":
        addon_utils.enable(ADDON, default_set=True)
    try:
        result = SCENARIOS[name](**args)
    except Exception:
        traceback.print_exc()
        sys.exit(1)
    finally:
        # Leave Blender as a quit would: everything the add-on registered taken out again.
        if ADDON in bpy.context.preferences.addons:
            addon_utils.disable(ADDON, default_set=True)
    print(RESULT_MARKER + json.dumps(result), flush=True)
    if bpy.app.version < (4, 3, 0):
        # The bpy 4.2 module segfaults in interpreter finalization once a PropertyGroup class
        # with Python functions (methods, update callbacks) was registered, even after
        # unregistering it; the session's work is done and reported, so skip finalization.
        sys.stderr.flush()
        os._exit(0)


# --- viewport preview (engine/preview.py) -----------------------------------------------------
# A viewport needs a window (none in background mode): a camera's matrices stand in for the
# RegionView3D, as in viewport_preview above. The preview's worker, the core and the bpy data
# are the real ones.

def _preview_module():
    return sys.modules[ADDON + ".engine.preview"]


def _camera_region_3d(camera_object, width, height):
    """What a 3D viewport looking through `camera_object` at width x height gives view_draw."""
    depsgraph = bpy.context.evaluated_depsgraph_get()
    return types.SimpleNamespace(
        view_matrix=camera_object.matrix_world.inverted(),
        window_matrix=camera_object.calc_matrix_camera(depsgraph, x=width, y=height),
        is_perspective=camera_object.data.type != 'ORTHO',
    )


def _preview_scene(cube_path, width, height, camera):
    scene = empty_scene(width, height)
    camera_object = add_camera(scene, **camera)
    obj = import_volume(cube_path)
    obj.rotation_euler = (0.4, 0.2, 0.0)
    constant_transfer_function(obj, 1.0, 0.6)
    return scene, camera_object, obj


def _events(preview, request=None):
    return [list(e[:5]) + [e[5] if not isinstance(e[5], dict) else {"cancelled": e[5]["cancelled"]}]
            for e in preview.event_log() if request is None or e[1] == request]


def preview_progressive(cube_path, out_path, camera):
    """One preview request: its steps, coarse first, the last one equal to F12's image; then
    redraws and re-renders when nothing (or only something unseen) changed."""
    width, height = 96, 72
    scene, camera_object, obj = _preview_scene(cube_path, width, height, camera)
    exr = write_multilayer_exr(scene, out_path)
    found = {"exr": exr}
    preview = _preview_module().ViewportPreview()
    shown_at_final_step = []

    def hook(request, step, fraction):
        if fraction is None and step == 3:
            image = preview.image()
            shown_at_final_step.append(image and [image.width, image.height, image.step])

    preview.progress_hook = hook
    depsgraph = bpy.context.evaluated_depsgraph_get()
    region_3d = _camera_region_3d(camera_object, width, height)
    found["scene_alone_submits"] = preview.update_scene(depsgraph)
    found["view_submits"] = preview.update_view(region_3d, width, height)
    found["idle"] = preview.wait_idle(60)
    found["events"] = _events(preview)
    found["shown_at_final_step"] = shown_at_final_step
    image = preview.image()
    found["final"] = {"size": [image.width, image.height], "step": image.step, "steps": image.steps,
                      "alpha": image.rgba[..., 3].tolist()}
    found["redraw_polls"] = [preview.poll_redraw(), preview.poll_redraw()]
    found["builds_first"] = mesh_builds()
    counts = (preview.requests, preview.renders)
    # Nothing changed: Blender calls view_update and view_draw again (another editor redrew).
    again = [preview.update_scene(bpy.context.evaluated_depsgraph_get()),
             preview.update_view(_camera_region_3d(camera_object, width, height), width, height)]
    # Only what the preview does not see changed: another object added, moved and selected.
    empty = bpy.data.objects.new("Empty", None)
    scene.collection.objects.link(empty)
    empty.location = (3.0, 0.0, 0.0)
    empty.select_set(True)
    again.append(preview.update_scene(bpy.context.evaluated_depsgraph_get()))
    found["unchanged_submits"] = again
    found["unchanged_counts"] = [[preview.requests, preview.renders], list(counts)]
    found["unchanged_redraw"] = preview.poll_redraw()
    found["unchanged_image"] = preview.image().serial == image.serial
    # Moving the camera and editing the ramp re-render with the same mesh.
    camera_object.location.x += 0.3
    obj.cellcast.color_ramp.elements[0].color = (1.0, 0.2, 0.2, 0.9)
    found["moved_submits"] = [preview.update_scene(bpy.context.evaluated_depsgraph_get()),
                              preview.update_view(_camera_region_3d(camera_object, width, height), width, height)]
    preview.wait_idle(60)
    found["builds_after_view_and_ramp"] = mesh_builds()
    found["after_move_image"] = [preview.image().request, preview.image().final]
    found["closed"] = preview.close()
    found["threads_left"] = len(_preview_module().preview_threads())
    return found


def _apply_change(change, preview, scene, camera_object, obj, width, height):
    """Make one kind of change and tell the preview what view_update / view_draw would."""
    if change == "camera":
        camera_object.location.x += 0.2
    elif change == "ramp":
        obj.cellcast.color_ramp.elements[0].color = (0.2, 0.4, 1.0, 0.7)
    elif change == "density":
        obj.cellcast.density *= 1.5
    elif change == "field":
        obj.cellcast.field = "radius"
    else:
        raise ValueError(change)
    return [preview.update_scene(bpy.context.evaluated_depsgraph_get()),
            preview.update_view(_camera_region_3d(camera_object, width, height), width, height)]


def preview_cancel(cube_path, changes):
    """For each change: a request held in its full-resolution core render (inside the
    progress callback) while the change is made; the core must return cancelled and the new
    request run to its end. The mesh is rebuilt for a new field only."""
    width, height = 640, 480
    scene, camera_object, obj = _preview_scene(
        cube_path, width, height, dict(location=[0.3, -4.5, 1.2], rotation=[1.35, 0.0, 0.05], lens=35.0))
    scene.cellcast.threads = 1  # the full step's render then lasts as long on any machine
    import threading
    found = {}
    for change in changes:
        preview = _preview_module().ViewportPreview()
        in_flight, proceed = threading.Event(), threading.Event()

        def hook(request, step, fraction, in_flight=in_flight, proceed=proceed):
            if request == 1 and step == 3 and fraction is not None and not in_flight.is_set():
                in_flight.set()
                proceed.wait(30)

        preview.progress_hook = hook
        preview.update_scene(bpy.context.evaluated_depsgraph_get())
        preview.update_view(_camera_region_3d(camera_object, width, height), width, height)
        held = in_flight.wait(60)
        builds_before = mesh_builds()
        submitted = _apply_change(change, preview, scene, camera_object, obj, width, height)
        proceed.set()
        idle = preview.wait_idle(120)
        found[change] = {
            "held": held, "idle": idle, "submitted": submitted,
            "builds": [builds_before, mesh_builds()],
            "first": _events(preview, 1), "second": _events(preview, 2),
            "requests": preview.requests, "error": preview.error,
            "image": [preview.image().request, preview.image().final],
            "closed": preview.close(),
        }
    found["threads_left"] = len(_preview_module().preview_threads())
    return found


def preview_engine_lifecycle(cube_path):
    """The engine's own view_update / view_draw / __del__ on a stand-in for the RenderEngine
    Blender makes (Python cannot make one; drawing needs a GPU, so it is recorded): the
    redraw timer, no redraw or upload when nothing changed, and freeing the engine (the
    viewport closed, the engine switched) or disabling the add-on with a render in flight
    stops the worker."""
    import gc
    import threading
    import weakref

    width, height = 640, 480
    scene, camera_object, obj = _preview_scene(
        cube_path, width, height, dict(location=[0.3, -4.5, 1.2], rotation=[1.35, 0.0, 0.05], lens=35.0))
    scene.cellcast.threads = 1  # the full step's render then lasts as long on any machine
    module = _preview_module()
    engine_class = sys.modules[ADDON + ".engine.render_engine"].CellcastRenderEngine
    viewport_draw = sys.modules[ADDON + ".engine.viewport_draw"]

    class StandInEngine:
        view_update = engine_class.view_update
        view_draw = engine_class.view_draw
        _viewport_preview = engine_class._viewport_preview
        _show_preview_status = engine_class._show_preview_status
        free_viewport_preview = engine_class.free_viewport_preview
        __del__ = engine_class.__del__

        def __init__(self):
            self.redraws, self.stats, self.drawn = 0, [], []

        def tag_redraw(self):
            self.redraws += 1

        def update_stats(self, stats, info):
            self.stats.append(info)

        def _draw_preview(self, scene, width, height, image):
            self.drawn.append([image.serial, image.width, image.height])

    def context():
        return types.SimpleNamespace(region=types.SimpleNamespace(width=width, height=height),
                                     region_data=_camera_region_3d(camera_object, width, height))

    found = {}
    engine = StandInEngine()
    depsgraph = bpy.context.evaluated_depsgraph_get()
    engine.view_update(context(), depsgraph)
    engine.view_draw(context(), depsgraph)
    tick = engine._redraw_timer.tick
    found["timer_registered"] = bpy.app.timers.is_registered(tick)
    found["idle"] = engine._viewport.wait_idle(60)
    # Timers do not run in background mode: tick as Blender's event loop would.
    found["ticks"] = [tick(), engine.redraws, tick(), engine.redraws]
    engine.view_draw(context(), depsgraph)
    engine.view_draw(context(), depsgraph)  # nothing changed
    engine.view_update(context(), bpy.context.evaluated_depsgraph_get())
    found["drawn"] = list(engine.drawn)
    found["requests"] = engine._viewport.requests
    found["stats"] = list(engine.stats)
    # The texture of an image already uploaded is reused without touching gpu.
    cache = viewport_draw.DrawCache()
    cache.texture, cache.serial = "texture", engine._viewport.image().serial
    found["texture_reused"] = [cache.texture_for(engine._viewport.image()) == "texture", cache.uploads]
    # An error (the field is gone) takes the image down and says why.
    obj.cellcast.field = "no_such_field"
    engine.view_update(context(), bpy.context.evaluated_depsgraph_get())
    found["error"] = [engine._viewport.error, engine._viewport.image() is None, engine.stats[-1]]
    obj.cellcast.field = "density"
    engine.view_update(context(), bpy.context.evaluated_depsgraph_get())
    engine._viewport.wait_idle(60)
    found["recovered"] = [engine._viewport.error, engine._viewport.image() is not None]

    # Free the engine while a full-resolution render runs.
    in_flight = threading.Event()
    viewport = engine._viewport
    viewport.progress_hook = lambda request, step, fraction: fraction is not None and step == 3 and in_flight.set()
    camera_object.location.x += 0.2
    viewport.seconds_per_pixel = None  # all four steps again
    engine.view_draw(context(), depsgraph)
    found["in_flight"] = in_flight.wait(60)
    thread = viewport.thread
    request = viewport.requests
    engine_ref = weakref.ref(engine)
    del engine, viewport
    gc.collect()
    found["engine_gone"] = engine_ref() is None
    found["worker_alive"] = thread.is_alive()
    found["timer_after_free"] = bpy.app.timers.is_registered(tick)
    found["tick_after_free"] = tick()
    found["threads_left"] = len(module.preview_threads())

    # Disabling the add-on closes a preview whose engine is still alive.
    in_flight.clear()
    orphan = module.ViewportPreview()
    orphan.progress_hook = lambda request, step, fraction: fraction is not None and in_flight.set()
    orphan.seconds_per_pixel = 1.0  # estimate: so slow that the first step is already 1/32
    orphan.first_step_budget_s = 1e9  # ... then so fast that it is full resolution at once
    orphan.update_scene(bpy.context.evaluated_depsgraph_get())
    orphan.update_view(_camera_region_3d(camera_object, width, height), width, height)
    found["orphan_in_flight"] = in_flight.wait(60)
    orphan_thread = orphan.thread
    addon_utils.disable(ADDON, default_set=True)
    found["orphan_closed"] = [orphan.closed, orphan_thread.is_alive()]
    found["threads_after_disable"] = len([t for t in threading.enumerate() if t.name == "cellcast-preview"])
    found["freed_request"] = request
    return found


def preview_steps(sizes, seconds_per_pixel, budget_s):
    """resolution_steps for each region size, without and with a measured speed."""
    steps = _preview_module().resolution_steps
    return [[steps(w, h), steps(w, h, seconds_per_pixel, budget_s)] for w, h in sizes]


def preview_orthographic_viewport(cube_path):
    """An orthographic viewport (not a camera) sees on both sides of its view point: its
    window matrix puts the near plane behind it. A cube centred 3 units behind the view
    point, inside the clip range [-10, 10], must show; one outside it must not."""
    import numpy as np
    from mathutils import Matrix

    scene = empty_scene(8, 8)
    obj = import_volume(cube_path)
    constant_transfer_function(obj, 1.0, 0.6)
    left, right, bottom, top, near, far = -2.0, 2.0, -1.5, 1.5, -10.0, 10.0
    window = Matrix((
        (2 / (right - left), 0, 0, -(right + left) / (right - left)),
        (0, 2 / (top - bottom), 0, -(top + bottom) / (top - bottom)),
        (0, 0, -2 / (far - near), -(far + near) / (far - near)),
        (0, 0, 0, 1),
    ))
    found = {}
    for name, z in (("behind", 3.0), ("beyond_near", 12.0)):
        obj.location = (0.0, 0.0, z)  # the view looks down -Z from the origin
        preview = _preview_module().ViewportPreview()
        region_3d = types.SimpleNamespace(view_matrix=Matrix.Identity(4), window_matrix=window, is_perspective=False)
        preview.update_scene(bpy.context.evaluated_depsgraph_get())
        preview.update_view(region_3d, 40, 30)
        preview.wait_idle(60)
        alpha = preview.image().rgba[..., 3]
        found[name] = {"max_alpha": float(alpha.max()), "centre": float(alpha[15, 20]), "error": preview.error}
        preview.close()
    return found


SCENARIOS.update({f.__name__: f for f in (
    preview_progressive, preview_cancel, preview_engine_lifecycle, preview_steps, preview_orthographic_viewport,
)})


# --- bad input (test_bad_input_in_blender.py) -------------------------------------------------

def _data_blocks():
    """{collection: sorted names} of every data-block collection in bpy.data, minus Blender's
    own Render Result image (a render makes it whether or not it succeeds)."""
    found = {}
    for name in dir(bpy.data):
        collection = getattr(bpy.data, name, None)
        if isinstance(collection, bpy.types.bpy_prop_collection):
            found[name] = sorted(item.name for item in collection
                                 if not (isinstance(item, bpy.types.Image) and item.type == 'RENDER_RESULT'))
    return found


def _printed_by(action):
    """(the RuntimeError's message or None, what Blender printed to stdout meanwhile) of
    action(): in background mode the reports of operators and render engines (warnings,
    info) are printed there, the errors raised as RuntimeError."""
    import ctypes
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


def _file_digest(path):
    import hashlib

    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


def _replace_file(path, content_path, mtime_ns):
    """`path` now holds `content_path`'s bytes (or is gone, for None), with a new mtime so
    that no cached mesh of the old content is taken for it."""
    if content_path is None:
        os.remove(path)
        return
    with open(content_path, "rb") as source, open(path, "wb") as target:
        target.write(source.read())
    os.utime(path, ns=(mtime_ns, mtime_ns))


def bad_input(volume_path, imports, renders, nan_path, blend_path, exr_path):
    """Bad files in a saved scene that renders `volume_path` (a good file):
    - `imports` {case: path}: each import must fail with an ERROR report and no new data;
    - `renders` {case: path or None}: each is copied over `volume_path` (None deletes it)
      and the scene rendered: each render must fail with the message, changing nothing;
    - afterwards the .blend on disk is unchanged and reopens with the same data;
    - `nan_path` (a field with NaN values) imports and renders with warnings."""
    scene = empty_scene(32, 32)
    add_camera(scene, location=(0.0, 0.0, 10.0), ortho_scale=4.0)
    obj = import_volume(volume_path)
    constant_transfer_function(obj, 1.0, 0.5)
    bpy.ops.wm.save_as_mainfile(filepath=blend_path)
    saved = {"digest": _file_digest(blend_path), "data": _data_blocks(),
             "settings": [obj.name, obj.cellcast.filepath, obj.cellcast.field]}
    found = {"good_render": render_error(scene), "imports": {}, "renders": {}}

    for case, path in imports.items():
        before = _data_blocks()
        error, printed = _printed_by(lambda: bpy.ops.cellcast.import_volume(filepath=path))
        found["imports"][case] = {"error": error, "unchanged": _data_blocks() == before}

    good_content = volume_path + ".good"
    os.rename(volume_path, good_content)
    mtime_ns = os.stat(good_content).st_mtime_ns
    for case, path in renders.items():
        mtime_ns += 10**9
        _replace_file(volume_path, path, mtime_ns)
        before = _data_blocks()
        error, printed = _printed_by(bpy.ops.render.render)
        found["renders"][case] = {"error": error, "unchanged": _data_blocks() == before}
    _replace_file(volume_path, good_content, mtime_ns + 10**9)

    found["blend_unchanged"] = _file_digest(blend_path) == saved["digest"]
    bpy.ops.wm.open_mainfile(filepath=blend_path)
    reopened = bpy.data.objects[saved["settings"][0]]
    found["reopened_same"] = (_data_blocks() == saved["data"]
                              and [reopened.name, reopened.cellcast.filepath, reopened.cellcast.field] == saved["settings"])

    scene = empty_scene(32, 32)
    add_camera(scene, location=(0.0, 0.0, 10.0), ortho_scale=4.0)
    error, printed = _printed_by(lambda: bpy.ops.cellcast.import_volume(filepath=nan_path))
    found["nan_import"] = {"error": error, "printed": printed}
    obj = bpy.context.object
    constant_transfer_function(obj, 1.0, 0.5)
    error, printed = _printed_by(lambda: write_multilayer_exr(scene, exr_path))
    found["nan_render"] = {"error": error, "printed": printed, "exr": exr_path + ".exr", "object": obj.name}
    return found


def batch_render_sequence(sequence_pattern, blend_path):
    """A render farm's job: the .blend of save_animation, opened and rendered as
    `blender -b scene.blend -a` would, nothing caught: a failing frame ends the process
    with a non-zero exit (main() exits 1 on the uncaught error)."""
    save_animation(sequence_pattern, blend_path, frames=[1, 2])
    bpy.ops.wm.open_mainfile(filepath=blend_path)
    bpy.ops.render.render(animation=True)
    return {"finished": True}


SCENARIOS.update({f.__name__: f for f in (bad_input, batch_render_sequence)})


if __name__ == "__main__":
    main()
