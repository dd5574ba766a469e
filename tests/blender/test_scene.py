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
from fixtures.data import data_file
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
    """Write the composite (a plain RGBA EXR): what F12 shows (of `scene`, not only the window's)."""
    import bpy

    settings = scene.render.image_settings
    if bpy.app.version >= (5, 0, 0):
        settings.media_type = "IMAGE"
    settings.file_format = "OPEN_EXR"
    settings.color_depth = "32"
    settings.color_mode = "RGBA"
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True, scene=scene.name)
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
    assert bpy.ops.cellcast.composite_surfaces(engine="CYCLES") == {"FINISHED"}
    for name, (low, high, color) in later:  # objects added after the set-up are included
        add_emissive_box(name, low, high, color)
    surfaces = scene.cellcast.surface_scene
    exact_cycles(surfaces)
    volumes_layer = next(
        n for n in compositor_nodes(scene) if n.bl_idname == "CompositorNodeRLayers" and n.scene == scene
    )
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
    return {
        "frames": [bpy.path.abspath(scene.render.frame_path(frame=f)) for f in (1, 2)],
        "exist": [os.path.isfile(bpy.path.abspath(scene.render.frame_path(frame=f))) for f in (1, 2)],
    }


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
            # 4.x: once made, a scene's node tree stays (it is part of the scene; nothing removes
            # it): with use_nodes off it composes nothing, whatever nodes it kept.
            compositor = (
                scene.use_nodes,
                sorted(n.bl_idname for n in scene.node_tree.nodes) if scene.use_nodes else None,
            )
        return {
            "scenes": sorted(s.name for s in bpy.data.scenes),
            "film_transparent": scene.render.film_transparent,
            "compositor": compositor,
            "node_groups": sorted(g.name for g in bpy.data.node_groups),
        }

    before = state()
    bpy.ops.cellcast.composite_surfaces(engine="CYCLES")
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
        edge = (
            (np.abs(x - low[0]) < margin)
            | (np.abs(x - high[0]) < margin)
            | (np.abs(y - low[1]) < margin)
            | (np.abs(y - high[1]) < margin)
        )
        near_edge |= (
            edge & (x > low[0] - margin) & (x < high[0] + margin) & (y > low[1] - margin) & (y < high[1] + margin)
        )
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


@pytest.mark.smoke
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


@pytest.mark.smoke
def test_undo_restores_the_scene(blender, cube):
    done = blender.run(composite_then_undo, cube_path=cube)
    assert done["during"]["scenes"] == ["Scene", "Scene Surfaces"]
    assert done["during"]["film_transparent"] is True
    assert done["after"] == done["before"]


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
    from scene_helpers import (
        add_camera,
        constant_transfer_function,
        empty_scene,
        enable_passes,
        import_volume,
        write_multilayer_exr,
    )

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
    scene.collection.objects.link(bpy.data.objects.new("Light", bpy.data.lights.new("Light", "POINT")))
    edges = bpy.data.meshes.new("Edges")
    edges.from_pydata([(-1, -1, 1.5), (1, 1, 1.5)], [(0, 1)], [])
    scene.collection.objects.link(bpy.data.objects.new("Edges", edges))
    enable_passes(scene)
    return {"exr": write_multilayer_exr(scene, out_path), "view_layer": bpy.context.view_layer.name}


# --- overlapping volumes ---------------------------------------------------------------------------

# (location, scale, rotation about z, colour) of each cube volume; the two overlap.
OVERLAPPING = [
    ((-0.4, 0.0, 0.0), (0.8, 0.8, 1.2), 0.0, (1.0, 0.2, 0.1)),
    ((0.4, 0.1, 0.3), (0.9, 0.7, 0.9), 0.5, (0.1, 0.3, 1.0)),
]


def overlapping_volumes(cube_path, out_path):
    """(In Blender) Two overlapping cube volumes of different colours and transforms, F12."""
    import bpy
    from scene_helpers import (
        add_camera,
        constant_transfer_function,
        empty_scene,
        enable_passes,
        import_volume,
        write_multilayer_exr,
    )

    scene = empty_scene(WIDTH, HEIGHT)
    add_camera(scene, location=(0.0, -3.0, 9.5), rotation=(0.3, 0.0, 0.0), ortho_scale=ORTHO_SCALE)  # tilted
    for location, scale, angle, color in OVERLAPPING:
        volume = import_volume(cube_path)
        volume.location, volume.scale, volume.rotation_euler = location, scale, (0.0, 0.0, angle)
        constant_transfer_function(volume, OPACITY, DENSITY, color=color)
    enable_passes(scene)
    camera = scene.camera
    return {
        "exr": write_multilayer_exr(scene, out_path),
        "view_layer": bpy.context.view_layer.name,
        "options": {"method": scene.cellcast.method.lower(), "integration": scene.cellcast.integration.lower()},
        "camera": [list(row) for row in camera.matrix_world],
        "clip": [camera.data.clip_start, camera.data.clip_end],
        "matrices": [[list(row) for row in o.matrix_world] for o in scene.objects if o.cellcast.is_volume],
    }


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
    camera = cellcast_core.Camera(
        np.array(done["camera"]),
        "orthographic",
        WIDTH,
        HEIGHT,
        (-half_w, half_w, -half_h, half_h),
        clip=tuple(done["clip"]),
    )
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
    return {
        "linked": sorted(o.name for o in scene.objects if o.library is not None),
        "exr": write_multilayer_exr(scene, out_path),
        "view_layer": bpy.context.view_layer.name,
    }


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


# --- holdout volumes ------------------------------------------------------------------------------
# The cube volume A at the origin (extinction 0.6, VOLUME_COLOR) and a holdout copy B moved to
# x in [0, 2], z in [2, 4] (extinction 0.4), seen from above: chords of 2 through each.
HOLDOUT_DENSITY = 0.5
BACKGROUND = (0.2, 0.3, 0.4)


def holdout_scene(cube_path, out_path):
    """(In Blender) A and the holdout B rendered over transparency and over the World's colour."""
    import bpy
    from scene_helpers import add_camera, constant_transfer_function, empty_scene, import_volume, write_multilayer_exr

    scene = empty_scene(WIDTH, HEIGHT)
    add_camera(scene, location=(0.0, 0.0, CAMERA_Z), ortho_scale=ORTHO_SCALE)
    constant_transfer_function(import_volume(cube_path), OPACITY, DENSITY, color=VOLUME_COLOR)
    holdout = import_volume(cube_path)
    constant_transfer_function(holdout, OPACITY, HOLDOUT_DENSITY, color=(0.0, 1.0, 0.0))
    holdout.location = (1.0, 0.0, 3.0)
    holdout.is_holdout = True
    transparent = write_multilayer_exr(scene, out_path + "_transparent")
    scene.render.film_transparent = False
    scene.world = bpy.data.worlds.new("World")
    scene.world.color = BACKGROUND  # no nodes in 4.x; 5.x: the Background node's default
    scene.world.use_nodes = False if bpy.app.version < (5, 0, 0) else True
    if bpy.app.version >= (5, 0, 0):
        scene.world.node_tree.nodes["Background"].inputs["Color"].default_value = (*BACKGROUND, 1.0)
    return {
        "transparent": transparent,
        "opaque": write_multilayer_exr(scene, out_path + "_opaque"),
        "layer": bpy.context.view_layer.name,
    }


def expected_holdout(opaque):
    """(H, W, 4) the closed form of the Combined pass, and (H, W) pixels near an edge. Along a
    ray through both, the holdout's transmittance T_B attenuates A, H = 1 - T_B is cut out of
    the alpha, and the background fills what both let through: as Cycles' holdout."""
    x, y = pixel_centres()
    margin = ORTHO_SCALE / WIDTH
    in_a = (np.abs(x) < 1) & (np.abs(y) < 1)
    in_b = (x > 0) & (x < 2) & (np.abs(y) < 1)
    t_a = np.where(in_a, math.exp(-OPACITY * DENSITY * 2.0), 1.0)
    t_b = np.where(in_b, math.exp(-OPACITY * HOLDOUT_DENSITY * 2.0), 1.0)
    rgb = (t_b * (1.0 - t_a))[..., None] * np.array(VOLUME_COLOR)
    alpha = t_b * (1.0 - t_a)
    if opaque:
        rgb = rgb + (t_b * t_a)[..., None] * np.array(BACKGROUND)
        alpha = t_b
    near_edge = np.zeros(x.shape, dtype=bool)
    for edge in (-1.0, 0.0, 1.0):
        near_edge |= np.abs(x - edge) < margin
    near_edge |= np.abs(np.abs(y) - 1.0) < margin
    return np.concatenate([rgb, alpha[..., None]], axis=-1), near_edge


@pytest.mark.smoke
def test_holdout_volume_cuts_its_opacity_out_of_the_alpha(blender, cube, tmp_path):
    assert_holdout_closed_form(blender.run(holdout_scene, cube_path=cube, out_path=str(tmp_path / "holdout")))


def assert_holdout_closed_form(done):
    for key in ("transparent", "opaque"):
        channels = read_channels(done[key])
        combined = np.stack([channels[f"{done['layer']}.Combined.{c}"] for c in "RGBA"], axis=-1)
        expected, near_edge = expected_holdout(key == "opaque")
        error = np.abs(combined - expected).max(axis=-1)[~near_edge]
        assert error.max() <= 1e-4, (key, error.max())
        x, _ = pixel_centres()
        only_holdout = (x > 1.0 + 1e-3) & ~near_edge
        assert np.all(combined[only_holdout & (np.abs(pixel_centres()[1]) < 1)][..., 1] < 0.5), (
            "the holdout's own colour (green) never shows"
        )


# --- the first F12 in Blender's startup scene -------------------------------------------------------


def volume_in_startup_scene(volume_path, out_path, composite_surfaces):
    """(In Blender's startup scene, Cellcast the engine) Import a volume with the dialog's
    defaults (Composite over Surfaces as given) and render F12 to an EXR; the pixels where the
    startup cube lies in front of the volume, and the Surfaces scene rendered alone."""
    import bpy
    import cellcast_core
    import numpy as np
    from scene_helpers import ENGINE, addon_module

    bpy.ops.wm.read_homefile()
    scene = bpy.context.scene
    scene.render.engine = ENGINE
    scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = 160, 90, 100
    bpy.ops.cellcast.import_volume(filepath=volume_path, composite_surfaces=composite_surfaces)
    fire = bpy.context.object
    fire.cellcast.show_legend = False
    # Where the cube is nearer the camera than the fire's boundary: the fire is cut there.
    depsgraph = bpy.context.evaluated_depsgraph_get()
    views, surfaces = addon_module("export.views"), addon_module("export.surfaces")
    camera = views.scene_camera_view(scene.camera.evaluated_get(depsgraph), scene.render, 160, 90).core_camera()

    def depth(name):
        obj = bpy.data.objects[name].evaluated_get(depsgraph)
        points, triangles = surfaces.local_triangles(obj)
        matrix = np.array(obj.matrix_world)
        return cellcast_core.surface_depth(points @ matrix[:3, :3].T + matrix[:3, 3], triangles, camera)

    cube_depth, fire_depth = depth("Cube"), depth(fire.name)
    found = {
        "cut": (np.isfinite(fire_depth) & (cube_depth < fire_depth)).tolist(),
        "meets": (np.isfinite(fire_depth) & np.isfinite(cube_depth)).tolist(),
        "fire": np.isfinite(fire_depth).tolist(),
        "surface_scene": scene.cellcast.surface_scene and scene.cellcast.surface_scene.name,
        "world": list(addon_module("export.snapshot").world_background(scene.world)),
    }
    found["exr"] = write_exr(scene, out_path)
    if scene.cellcast.surface_scene is not None:
        surfaces_scene = scene.cellcast.surface_scene
        found["samples"] = surfaces_scene.cycles.samples
        found["denoising"] = surfaces_scene.cycles.use_denoising
        # Alone it renders at its own size (in the composite, at the Cellcast scene's).
        render, own = scene.render, surfaces_scene.render
        own.resolution_x, own.resolution_y, own.resolution_percentage = (
            render.resolution_x,
            render.resolution_y,
            render.resolution_percentage,
        )
        found["surfaces_exr"] = write_exr(surfaces_scene, out_path + "_surfaces")
    return found


def volumes_in_startup_scene(volume_paths, out_dir):
    """(In Blender) volume_in_startup_scene of each file, composited (the startup scene read afresh for each)."""
    return [volume_in_startup_scene(path, f"{out_dir}/on_{i}", True) for i, path in enumerate(volume_paths)]


def assert_no_notch(done, dataset):
    """Where the startup cube lies in front of the volume (the framed camera's view), the cube is
    in the picture, rendered by Cycles: opaque, the Surfaces scene's very pixels, not the World's
    colour; no hole is cut where nothing is drawn. (The volume's share of the frame: test_framing.)"""
    cut, meets = np.array(done["cut"]), np.array(done["meets"])
    # The cube on a ray through the volume (in front of it, inside or behind it) ends that ray:
    # it must be in the picture, so the surfaces are composited.
    assert done["surface_scene"] is not None or not meets.any(), (
        f"{dataset}: the cube is on {meets.sum()} rays through the volume"
    )
    if not cut.any():
        return
    assert done["surface_scene"] == "Scene Surfaces" and done["samples"] == 32 and done["denoising"], dataset
    rgb, alpha = composite_rgb(done["exr"])
    surfaces_rgb, _ = composite_rgb(done["surfaces_exr"])
    assert np.all(alpha[cut] > 0.999), dataset
    assert np.abs(rgb[cut] - surfaces_rgb[cut]).max() < 2e-3, dataset
    assert np.abs(rgb[cut] - np.array(done["world"])).max(axis=-1).mean() > 0.05, dataset


def test_first_f12_of_the_fire_in_the_startup_scene_has_no_notch(blender, tmp_path):
    dataset = "real/fire_ug.vtu"
    assert_no_notch(
        blender.run(
            volume_in_startup_scene,
            volume_path=str(data_file(dataset)),
            out_path=str(tmp_path / "on"),
            composite_surfaces=True,
        ),
        dataset,
    )


# The paper's datasets: what differs from the fire is the add-on's Python reading another file,
# the same on every line (the composite itself is checked on every full line, on the fire above):
# one session on one full line.
FIRST_PICTURES = ["paper/bluntfinxyz.bin", "paper/combxyz.bin", "paper/postxyz.bin", "paper/spx.vtk"]


@pytest.mark.one_full_line
def test_first_f12_of_each_dataset_in_the_startup_scene_has_no_notch(blender, tmp_path):
    found = blender.run(
        volumes_in_startup_scene, volume_paths=[str(data_file(d)) for d in FIRST_PICTURES], out_dir=str(tmp_path)
    )
    for dataset, done in zip(FIRST_PICTURES, found, strict=True):
        assert_no_notch(done, dataset)


def test_without_the_composite_the_fire_is_cut_where_the_cube_is(blender, tmp_path):
    """Composite over Surfaces off: the manual's old behaviour, the fire cut at the cube, which
    Cellcast does not draw: the World's colour there."""
    off = blender.run(
        volume_in_startup_scene,
        volume_path=str(data_file("real/fire_ug.vtu")),
        out_path=str(tmp_path / "off"),
        composite_surfaces=False,
    )
    assert off["surface_scene"] is None
    rgb_off, alpha_off = composite_rgb(off["exr"])
    cut_off = np.array(off["cut"])
    assert cut_off.sum() > 50, "the startup cube lies in front of part of the fire"
    assert np.allclose(rgb_off[cut_off], np.array(off["world"]), atol=1e-4) and np.all(alpha_off[cut_off] == 1.0)


# --- Blender's own volumes ------------------------------------------------------------------------


def blender_volume_in_scene(cube_path, composite):
    """(In Blender) A Cellcast volume and a Blender Volume object rendered (F12)."""
    import bpy
    from scene_helpers import add_camera, empty_scene, import_volume

    scene = empty_scene(16, 16)
    add_camera(scene, location=(0.0, 0.0, CAMERA_Z), ortho_scale=ORTHO_SCALE)
    import_volume(cube_path)
    bpy.ops.object.volume_add()
    bpy.context.object.name = "Smoke"
    if composite:
        bpy.ops.cellcast.composite_surfaces(engine="CYCLES")
        scene.cellcast.surface_scene.cycles.samples = 1
    bpy.ops.render.render()
    return {}


def test_blender_volume_objects_are_named_in_a_warning(blender, cube):
    done = blender.session(blender_volume_in_scene, cube_path=cube, composite=False)
    assert done.returncode == 0, done.stderr[-3000:]
    assert (
        "Warning: Volume objects 'Smoke' are not rendered by Cellcast; Composite over Surfaces "
        "(Render Properties > Cellcast) renders them with Cycles or EEVEE"
    ) in done.stdout
    composited = blender.session(blender_volume_in_scene, cube_path=cube, composite=True)
    assert composited.returncode == 0, composited.stderr[-3000:]
    assert (
        "Warning: Volume objects 'Smoke' are not rendered by Cellcast but by the Surfaces scene "
        "'Scene Surfaces', under the Cellcast volumes"
    ) in composited.stdout
