"""Volumes inside Blender scenes: surfaces hide and show through volumes, overlapping
volumes mix exactly, and one operator composites the volumes over Cycles.

The scene, seen from above by an orthographic camera: a constant-density cube volume
[-1, 1]^3, an emissive plane behind it, an emissive cube inside it and one in front of it.
Emission shaders with one sample at the pixel centre (a tiny pixel filter, no denoising)
make Cycles exact, so the composite has a closed form per pixel.
"""

import math

import numpy as np
import pytest

from exr_files import read_channels
from fixtures.volume_files import write_cube

WIDTH, HEIGHT, ORTHO_SCALE, CAMERA_Z = 64, 48, 4.0, 10.0
OPACITY, DENSITY = 0.8, 0.75  # extinction 0.6 per world unit
VOLUME_COLOR = (0.9, 0.3, 0.1)
# name: (lowest corner, highest corner, emitted colour)
BOXES = {
    "Behind": ((-3.0, -3.0, -1.7), (3.0, 3.0, -1.5), (0.2, 0.4, 0.8)),
    "Inside": ((0.25, -0.25, -0.25), (0.75, 0.25, 0.25), (1.0, 0.5, 0.0)),
    "Front": ((-0.75, 0.25, 1.35), (-0.25, 0.75, 1.85), (0.0, 1.0, 0.3)),
}
TOLERANCE = 1.0 / 255.0


@pytest.fixture
def cube(tmp_path):
    return write_cube(tmp_path / "cube.vtu")


# --- the Blender side ---------------------------------------------------------------------------

def add_emissive_box(name, low, high, color):
    """A box mesh object with an emission shader of `color` (strength 1)."""
    import bpy

    (x0, y0, z0), (x1, y1, z1) = low, high
    corners = [(x, y, z) for z in (z0, z1) for y in (y0, y1) for x in (x0, x1)]
    faces = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(corners, [], faces)
    material = bpy.data.materials.new(name)
    if material.node_tree is None:  # 4.x: a new material has no nodes until asked
        material.use_nodes = True
    nodes = material.node_tree.nodes
    nodes.clear()
    emission = nodes.new("ShaderNodeEmission")
    emission.inputs["Color"].default_value = (*color, 1.0)
    output = nodes.new("ShaderNodeOutputMaterial")
    material.node_tree.links.new(emission.outputs["Emission"], output.inputs["Surface"])
    mesh.materials.append(material)
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    return obj


def compositor_nodes(scene):
    import bpy

    tree = scene.compositing_node_group if bpy.app.version >= (5, 0, 0) else scene.node_tree
    return tree.nodes


def exact_cycles(scene):
    """One sample per pixel at its centre, nothing random: emission renders exactly."""
    scene.cycles.samples = 1
    scene.cycles.use_denoising = False
    scene.cycles.use_adaptive_sampling = False
    scene.cycles.filter_width = 0.01


def write_exr(scene, path):
    """Write the composite (a plain RGBA EXR): what F12 shows."""
    import bpy

    settings = scene.render.image_settings
    if bpy.app.version >= (5, 0, 0):
        settings.media_type = 'IMAGE'
    settings.file_format = 'OPEN_EXR'
    settings.color_depth = '32'
    settings.color_mode = 'RGBA'
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)
    return path + ".exr"


def composite_scene(cube_path, out_path, blend_path=None, boxes=BOXES):
    """(In Blender) The scene set up by Composite over Surfaces and rendered; saved to
    `blend_path` with an animation of two frames when given. What the set-up made."""
    import bpy
    from scene_helpers import add_camera, constant_transfer_function, empty_scene, enable_passes, import_volume

    scene = empty_scene(WIDTH, HEIGHT)
    scene.render.film_transparent = False
    scene.world = bpy.data.worlds.new("World")
    scene.world.color = (0.0, 0.0, 0.0)
    add_camera(scene, location=(0.0, 0.0, CAMERA_Z), ortho_scale=ORTHO_SCALE)
    volume = import_volume(cube_path)
    constant_transfer_function(volume, OPACITY, DENSITY, color=VOLUME_COLOR)
    enable_passes(scene)
    (first, *later) = boxes.items()
    add_emissive_box(first[0], *first[1])
    assert bpy.ops.cellcast.composite_surfaces(engine='CYCLES') == {'FINISHED'}
    for name, (low, high, color) in later:  # objects added after the set-up are included
        add_emissive_box(name, low, high, color)
    surfaces = scene.cellcast.surface_scene
    exact_cycles(surfaces)
    volumes_layer = next(n for n in compositor_nodes(scene) if n.bl_idname == "CompositorNodeRLayers" and n.scene == scene)
    found = {
        "cellcast_sockets": [o.name for o in volumes_layer.outputs if o.enabled],
        "scenes": sorted(s.name for s in bpy.data.scenes),
        "surface_engine": surfaces.render.engine,
        "volume_visible_to_cycles": volume.visible_camera,
        "volume_display": volume.display_type,
        "exr": write_exr(scene, out_path),
    }
    if blend_path:
        scene.frame_start, scene.frame_end = 1, 2
        scene.render.filepath = "//frame_####"
        bpy.ops.wm.save_as_mainfile(filepath=blend_path)
    return found


def render_saved_animation(blend_path):
    """(In a fresh Blender with factory settings, as a render-farm worker) Open the .blend,
    enable the extension, render its animation; the frames' files."""
    import os

    import addon_utils
    import bpy
    from scene_helpers import ADDON

    bpy.ops.wm.read_factory_settings(use_empty=True)
    addon_utils.enable(ADDON, default_set=True)
    bpy.ops.wm.open_mainfile(filepath=blend_path, load_ui=False)
    scene = bpy.context.scene
    bpy.ops.render.render(animation=True)
    return {"frames": [bpy.path.abspath(scene.render.frame_path(frame=f)) for f in (1, 2)],
            "exist": [os.path.isfile(bpy.path.abspath(scene.render.frame_path(frame=f))) for f in (1, 2)]}


def composite_then_undo(cube_path):
    """(In Blender) Set up the composite, then undo it: the scene as it was."""
    import bpy
    from scene_helpers import add_camera, empty_scene, import_volume

    scene = empty_scene(16, 16)
    scene.render.film_transparent = False
    add_camera(scene, location=(0.0, 0.0, CAMERA_Z), ortho_scale=ORTHO_SCALE)
    import_volume(cube_path)

    def state():
        if bpy.app.version >= (5, 0, 0):
            compositor = scene.compositing_node_group.name if scene.compositing_node_group else None
        else:
            compositor = (scene.use_nodes, sorted(n.bl_idname for n in scene.node_tree.nodes)
                          if scene.node_tree else None)
        return {"scenes": sorted(s.name for s in bpy.data.scenes), "film_transparent": scene.render.film_transparent,
                "compositor": compositor, "node_groups": sorted(g.name for g in bpy.data.node_groups)}

    before = state()
    bpy.ops.cellcast.composite_surfaces(engine='CYCLES')
    during = state()
    bpy.ops.cellcast.composite_surfaces_remove()
    return {"before": before, "during": during, "after": state()}


# --- the closed form ------------------------------------------------------------------------------

def pixel_centres():
    """(x, y) world coordinates of the pixel centres, rows top to bottom (EXR order)."""
    size = ORTHO_SCALE / WIDTH
    xs = (np.arange(WIDTH) + 0.5 - WIDTH / 2) * size
    ys = (HEIGHT / 2 - np.arange(HEIGHT) - 0.5) * size
    return np.meshgrid(xs, ys)


def expected_composite():
    """(H, W, 3) the picture's closed form, and (H, W) True where a pixel centre is within
    a pixel of an edge (where the closed form is not compared)."""
    x, y = pixel_centres()
    margin = ORTHO_SCALE / WIDTH
    top = np.full(x.shape, -np.inf)  # z of the nearest surface seen from above
    color = np.zeros(x.shape + (3,))
    near_edge = np.zeros(x.shape, dtype=bool)
    for low, high, emitted in BOXES.values():
        inside = (x > low[0]) & (x < high[0]) & (y > low[1]) & (y < high[1])
        edge = (np.abs(x - low[0]) < margin) | (np.abs(x - high[0]) < margin) | \
               (np.abs(y - low[1]) < margin) | (np.abs(y - high[1]) < margin)
        near_edge |= edge & (x > low[0] - margin) & (x < high[0] + margin) & \
            (y > low[1] - margin) & (y < high[1] + margin)
        nearer = inside & (high[2] > top)
        top = np.where(nearer, high[2], top)
        color[nearer] = emitted
    in_volume = (np.abs(x) < 1) & (np.abs(y) < 1)
    near_edge |= (np.abs(np.abs(x) - 1) < margin) | (np.abs(np.abs(y) - 1) < margin)
    chord = np.where(in_volume, np.clip(1.0 - np.maximum(top, -1.0), 0.0, 2.0), 0.0)
    alpha = 1.0 - np.exp(-OPACITY * DENSITY * chord)
    return alpha[..., None] * np.array(VOLUME_COLOR) + (1.0 - alpha[..., None]) * color, near_edge


def composite_rgb(exr):
    channels = read_channels(exr)
    names = sorted(channels)
    pick = {c: next(n for n in names if n.endswith(c) and len(n.split(".")[-1]) == 1) for c in "RGBA"}
    return np.stack([channels[pick[c]] for c in "RGB"], axis=-1), channels[pick["A"]]


def assert_matches_closed_form(exr):
    rgb, alpha = composite_rgb(exr)
    expected, near_edge = expected_composite()
    assert rgb.shape == expected.shape
    error = np.abs(rgb - expected).max(axis=-1)
    compared = ~near_edge
    assert compared.sum() > 0.8 * compared.size
    worst = np.unravel_index(np.argmax(np.where(compared, error, 0)), error.shape)
    assert error[compared].max() <= TOLERANCE, (error[compared].max(), worst, rgb[worst], expected[worst])
    assert np.allclose(alpha, 1.0)


# --- the tests -------------------------------------------------------------------------------------

def test_composite_over_cycles_matches_the_closed_form(blender, cube, tmp_path):
    done = blender.run(composite_scene, cube_path=cube, out_path=str(tmp_path / "composite"))
    assert done["scenes"] == ["Scene", "Scene Surfaces"]
    assert done["surface_engine"] == "CYCLES"
    assert done["volume_visible_to_cycles"] is False and done["volume_display"] == "SOLID"
    assert {"Image", "Alpha", "Depth", "Cells", "Failed"} <= set(done["cellcast_sockets"])
    assert_matches_closed_form(done["exr"])


def test_composite_survives_saving_and_a_factory_worker(blender, cube, tmp_path):
    blend = str(tmp_path / "scene.blend")
    blender.run(composite_scene, cube_path=cube, out_path=str(tmp_path / "first"), blend_path=blend)
    done = blender.run(render_saved_animation, blend_path=blend)
    assert done["exist"] == [True, True], done
    for frame in done["frames"]:
        assert_matches_closed_form(frame)


def test_undo_restores_the_scene(blender, cube):
    done = blender.run(composite_then_undo, cube_path=cube)
    assert done["during"]["scenes"] == ["Scene", "Scene Surfaces"]
    assert done["during"]["film_transparent"] is True
    assert done["after"] == done["before"]


def test_composite_smoke_blender_4_2(blender42, cube, tmp_path):
    done = blender42.run(composite_scene, cube_path=cube, out_path=str(tmp_path / "composite"))
    assert_matches_closed_form(done["exr"])
    assert blender42.run(composite_then_undo, cube_path=cube)["after"]["scenes"] == ["Scene"]


def test_volume_alone_stops_at_surfaces(blender, cube, tmp_path):
    """Without the composite, Cellcast's own render is the volume cut at the surfaces:
    in front of the inner cube only the chord above it counts, and nothing shows where the
    front cube hides the volume."""
    done = blender.run(volume_alone, cube_path=cube, out_path=str(tmp_path / "alone"))
    channels = read_channels(done["exr"])
    layer = done["view_layer"]
    alpha, depth = channels[f"{layer}.Combined.A"], channels[f"{layer}.Depth.Z"]
    x, y = pixel_centres()
    margin = ORTHO_SCALE / WIDTH
    over_inner = (x > 0.25 + margin) & (x < 0.75 - margin) & (np.abs(y) < 0.25 - margin)
    under_front = (x > -0.75 + margin) & (x < -0.25 - margin) & (y > 0.25 + margin) & (y < 0.75 - margin)
    open_volume = (np.abs(x + 0.5) < 0.15) & (np.abs(y + 0.5) < 0.15)
    assert np.allclose(alpha[over_inner], 1 - math.exp(-OPACITY * DENSITY * 0.75), atol=1e-4)
    assert np.allclose(alpha[open_volume], 1 - math.exp(-OPACITY * DENSITY * 2.0), atol=1e-4)
    assert np.all(alpha[under_front] == 0.0) and np.all(depth[under_front] >= 1e9)
    assert np.allclose(depth[over_inner], CAMERA_Z - 1.0, atol=1e-4)


def volume_alone(cube_path, out_path):
    """(In Blender) The composite scene's objects rendered by Cellcast alone."""
    import bpy
    from scene_helpers import add_camera, constant_transfer_function, empty_scene, enable_passes, import_volume, \
        write_multilayer_exr

    scene = empty_scene(WIDTH, HEIGHT)
    add_camera(scene, location=(0.0, 0.0, CAMERA_Z), ortho_scale=ORTHO_SCALE)
    volume = import_volume(cube_path)
    constant_transfer_function(volume, OPACITY, DENSITY, color=VOLUME_COLOR)
    for name, (low, high, color) in BOXES.items():
        add_emissive_box(name, low, high, color)
    # What must not stop the rays: a box hidden from renders, one invisible to the camera,
    # objects without triangles (an empty, a light, an edge-only mesh).
    over_open_volume = ((-0.8, -0.8, 1.2), (-0.2, -0.2, 1.4), (1.0, 1.0, 1.0))
    add_emissive_box("Hidden", *over_open_volume).hide_render = True
    add_emissive_box("Unseen", *over_open_volume).visible_camera = False
    scene.collection.objects.link(bpy.data.objects.new("Empty", None))
    scene.collection.objects.link(bpy.data.objects.new("Light", bpy.data.lights.new("Light", 'POINT')))
    edges = bpy.data.meshes.new("Edges")
    edges.from_pydata([(-1, -1, 1.5), (1, 1, 1.5)], [(0, 1)], [])
    scene.collection.objects.link(bpy.data.objects.new("Edges", edges))
    enable_passes(scene)
    return {"exr": write_multilayer_exr(scene, out_path), "view_layer": bpy.context.view_layer.name}


# --- overlapping volumes ---------------------------------------------------------------------------

# (location, scale, rotation about z, colour) of each cube volume; the two overlap.
OVERLAPPING = [((-0.4, 0.0, 0.0), (0.8, 0.8, 1.2), 0.0, (1.0, 0.2, 0.1)),
               ((0.4, 0.1, 0.3), (0.9, 0.7, 0.9), 0.5, (0.1, 0.3, 1.0))]


def overlapping_volumes(cube_path, out_path):
    """(In Blender) Two overlapping cube volumes of different colours and transforms, F12."""
    import bpy
    from scene_helpers import add_camera, constant_transfer_function, empty_scene, enable_passes, import_volume, \
        write_multilayer_exr

    scene = empty_scene(WIDTH, HEIGHT)
    add_camera(scene, location=(0.0, -3.0, 9.5), rotation=(0.3, 0.0, 0.0), ortho_scale=ORTHO_SCALE)  # tilted
    for location, scale, angle, color in OVERLAPPING:
        volume = import_volume(cube_path)
        volume.location, volume.scale, volume.rotation_euler = location, scale, (0.0, 0.0, angle)
        constant_transfer_function(volume, OPACITY, DENSITY, color=color)
    enable_passes(scene)
    camera = scene.camera
    return {"exr": write_multilayer_exr(scene, out_path), "view_layer": bpy.context.view_layer.name,
            "options": {"method": scene.cellcast.method.lower(), "integration": scene.cellcast.integration.lower()},
            "camera": [list(row) for row in camera.matrix_world], "clip": [camera.data.clip_start, camera.data.clip_end],
            "matrices": [[list(row) for row in o.matrix_world] for o in scene.objects if o.cellcast.is_volume]}


def test_overlapping_volumes_in_f12_match_the_cores_render_scene(blender, cube, tmp_path):
    import cellcast_core

    from volume_data import read_volume

    done = blender.run(overlapping_volumes, cube_path=cube, out_path=str(tmp_path / "overlap"))
    channels = read_channels(done["exr"])
    layer = done["view_layer"]
    rgba = np.stack([channels[f"{layer}.Combined.{c}"] for c in "RGBA"], axis=-1)
    volume = read_volume(cube)
    mesh = cellcast_core.Mesh(volume.points, volume.cells, point_scalars=volume.point_fields["density"])
    half_w, half_h = ORTHO_SCALE / 2, ORTHO_SCALE / 2 * HEIGHT / WIDTH
    camera = cellcast_core.Camera(np.array(done["camera"]), "orthographic", WIDTH, HEIGHT,
                                  (-half_w, half_w, -half_h, half_h), clip=tuple(done["clip"]))
    volumes = []
    for (_, _, _, color), matrix in zip(OVERLAPPING, done["matrices"]):
        table = np.tile(np.array([*color, OPACITY], dtype=np.float32), (256, 1))
        volumes.append((mesh, cellcast_core.TransferFunction(table, (0.0, 1.0), density=DENSITY), np.array(matrix)))
    expected = cellcast_core.render_scene(volumes, camera, **done["options"])
    assert np.abs(rgba - expected.rgba).max() < 1e-5
    # They overlap: the picture is neither volume's alone, and both colours show.
    alone = cellcast_core.render_scene(volumes[:1], camera, **done["options"])
    assert np.abs(rgba - alone.rgba).max() > 0.05
    assert rgba[..., 0].max() > 0.2 and rgba[..., 2].max() > 0.2


# --- linked library objects ------------------------------------------------------------------------

def save_library(cube_path, library_path):
    """(In Blender) A library .blend holding a volume (its file stored relative to the
    library, '//') and the emissive box inside it."""
    import bpy
    from scene_helpers import constant_transfer_function, empty_scene, import_volume

    empty_scene(WIDTH, HEIGHT)
    bpy.ops.wm.save_as_mainfile(filepath=library_path)
    volume = import_volume(cube_path)
    constant_transfer_function(volume, OPACITY, DENSITY, color=VOLUME_COLOR)
    add_emissive_box("Inside", *BOXES["Inside"])
    bpy.ops.wm.save_as_mainfile(filepath=library_path)
    return {"filepath": volume.cellcast.filepath}


def render_linked(library_path, out_path):
    """(In Blender) A new scene that links the library's objects and renders them."""
    import bpy
    from scene_helpers import add_camera, empty_scene, enable_passes, write_multilayer_exr

    scene = empty_scene(WIDTH, HEIGHT)
    add_camera(scene, location=(0.0, 0.0, CAMERA_Z), ortho_scale=ORTHO_SCALE)
    with bpy.data.libraries.load(library_path, link=True) as (source, target):
        target.objects = [name for name in source.objects if name != "Camera"]
    for obj in target.objects:
        scene.collection.objects.link(obj)
    enable_passes(scene)
    return {"linked": sorted(o.name for o in scene.objects if o.library is not None),
            "exr": write_multilayer_exr(scene, out_path), "view_layer": bpy.context.view_layer.name}


def test_linked_library_objects_render(blender, tmp_path):
    library = tmp_path / "library"
    library.mkdir()
    cube = write_cube(library / "cube.vtu")
    saved = blender.run(save_library, cube_path=cube, library_path=str(library / "assets.blend"))
    assert saved["filepath"] == "//cube.vtu"
    done = blender.run(render_linked, library_path=str(library / "assets.blend"), out_path=str(tmp_path / "linked"))
    assert done["linked"] == ["Inside", "cube"]
    alpha = read_channels(done["exr"])[f"{done['view_layer']}.Combined.A"]
    x, y = pixel_centres()
    margin = ORTHO_SCALE / WIDTH
    over_inner = (x > 0.25 + margin) & (x < 0.75 - margin) & (np.abs(y) < 0.25 - margin)
    open_volume = (np.abs(x + 0.5) < 0.15) & (np.abs(y + 0.5) < 0.15)
    assert np.allclose(alpha[over_inner], 1 - math.exp(-OPACITY * DENSITY * 0.75), atol=1e-4)
    assert np.allclose(alpha[open_volume], 1 - math.exp(-OPACITY * DENSITY * 2.0), atol=1e-4)
