"""Rendering: passes in a multilayer EXR, analytic values, placement, borders, errors."""

import math
import os

import numpy as np
import pytest

from exr_files import read_channels
from fixtures.volume_files import write_bad_cells, write_cell_layers, write_cube, write_gradient_cube

OPACITY, DENSITY = 0.8, 0.5


@pytest.fixture
def cube(tmp_path):
    return write_cube(tmp_path / "cube.vtu")


def render_cube(
    cube_path, out_path, scale, location, opacity, density, width=64, height=48, clip=None, integration="AVERAGE"
):
    """(In Blender) A constant-field cube under an orthographic camera looking down -Z, all
    passes on; `clip` is the camera's (clip_start, clip_end)."""
    from scene_helpers import (
        add_camera,
        constant_transfer_function,
        empty_scene,
        enable_passes,
        import_volume,
        write_multilayer_exr,
    )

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


@pytest.mark.smoke
def test_constant_cube_matches_beer_lambert(blender, cube, tmp_path):
    # Cube [-1, 1]^3 scaled 1.5 along the view axis: a 3 world unit chord; density is per
    # world unit, so alpha = 1 - exp(-opacity * density * 3).
    done = blender.run(
        render_cube,
        cube_path=cube,
        out_path=str(tmp_path / "cube"),
        scale=[1.0, 1.0, 1.5],
        location=[0.0, 0.0, 0.5],
        opacity=OPACITY,
        density=DENSITY,
    )
    channels = read_channels(done["exr"])
    layer = done["view_layer"]
    expected_names = {f"{layer}.Combined.{c}" for c in "RGBA"} | {
        f"{layer}.Depth.Z",
        f"{layer}.Cells.X",
        f"{layer}.Failed.X",
    }
    assert expected_names <= set(channels), sorted(channels)

    alpha = channels[f"{layer}.Combined.A"]
    assert alpha.shape == (48, 64)
    expected = 1.0 - math.exp(-OPACITY * DENSITY * 3.0)
    # The cube spans x, y in [-1, 1]: the middle half of a 4-unit-wide orthographic view.
    inside = alpha[14:34, 18:46]
    assert np.allclose(inside, expected, atol=2e-3), (inside.min(), inside.max(), expected)
    assert np.all(alpha[:, :12] == 0.0) and np.all(alpha[:4, :] == 0.0)
    # Premultiplied white: colour = alpha.
    assert np.allclose(channels[f"{layer}.Combined.R"][14:34, 18:46], expected, atol=2e-3)
    # The camera at z = 10 enters the cube's top face at z = 0.5 + 1.5.
    depth = channels[f"{layer}.Depth.Z"]
    assert np.allclose(depth[14:34, 18:46], 8.0, atol=1e-3)
    assert np.all(depth[:, :12] >= 1e9)
    assert np.all(channels[f"{layer}.Cells.X"][14:34, 18:46] >= 3)
    assert np.all(channels[f"{layer}.Failed.X"] == 0.0)


def sampled_cube(cube_path, out_path, samples, lens=None):
    """(In Blender) An opaque cube's silhouette (a 30 degree turn about the view axis, under
    render_cube's orthographic camera) at `samples` per pixel; with `lens` (focus distance,
    f-stop) a perspective camera with depth of field looks at the cube flattened to a slab
    at depth 10 instead."""
    from scene_helpers import (
        add_camera,
        constant_transfer_function,
        empty_scene,
        enable_passes,
        import_volume,
        write_multilayer_exr,
    )

    scene = empty_scene(64, 48)
    scene.cellcast.samples = samples
    obj = import_volume(cube_path)
    if lens is None:
        add_camera(scene, location=(0.0, 0.0, 10.0), ortho_scale=4.0)
        obj.rotation_euler = (0.0, 0.0, math.radians(30.0))
        constant_transfer_function(obj, 1.0, 50.0)
    else:
        camera = add_camera(scene, location=(0.0, 0.0, 10.0), lens=50.0)
        camera.data.dof.use_dof = True
        camera.data.dof.focus_distance, camera.data.dof.aperture_fstop = lens
        scene.render.filter_size = 0.0  # the lens's blur alone
        obj.scale = (1.0, 1.0, 0.01)
        constant_transfer_function(obj, 1.0, 1e4)
    enable_passes(scene)
    return {"exr": write_multilayer_exr(scene, out_path), "view_layer": scene.view_layers[0].name}


def test_samples_filter_the_silhouette_and_the_lens_blurs_as_a_thin_lens(blender, cube, tmp_path):
    # Issue 31. One ray per pixel: the opaque cube's alpha is 0 or 1. Sixteen (adaptive):
    # the silhouette pixels are filtered (Blackman-Harris over 1.5 pixels either side), the
    # covered area kept (the filter's weights sum to one: the sum of alpha is the square's
    # 2 x 2 units at 16 pixels per unit, 1024 pixels), the inside and outside untouched.
    channel = {}
    for samples in (1, 16):
        done = blender.run(sampled_cube, cube_path=cube, out_path=str(tmp_path / f"aa{samples}"), samples=samples)
        channel[samples] = read_channels(done["exr"])
        layer = done["view_layer"]
    sharp, smooth = (channel[n][f"{layer}.Combined.A"] for n in (1, 16))
    partial = (smooth > 0.05) & (smooth < 0.95)
    assert not ((sharp > 0.05) & (sharp < 0.95)).any()
    assert partial.sum() > 100, partial.sum()  # the four sides, about 32 pixels each
    assert abs(smooth.sum() - 1024.0) < 6.0 and abs(sharp.sum() - 1024.0) < 40.0, (smooth.sum(), sharp.sum())
    assert np.array_equal(smooth[sharp == smooth], sharp[sharp == smooth]) and (sharp == smooth).mean() > 0.8
    # The passes of filtered pixels: Depth the nearest sample's (the top face, 10 - 1 = 9),
    # none lost (Failed is the fraction of lost samples), Cells counting every ray's.
    depth = channel[16][f"{layer}.Depth.Z"]
    assert np.allclose(depth[partial], 9.0, atol=1e-3)
    assert np.all(channel[16][f"{layer}.Failed.X"] == 0.0)
    assert np.all(channel[16][f"{layer}.Cells.X"][partial] > channel[1][f"{layer}.Cells.X"][partial])

    # Depth of field: focus 5, f/0.1 with a 50 mm lens, aperture radius 0.05 / 0.2 = 0.25.
    # The slab's edge x = 1 at depth 10 is at frame 0.1 (distance 1); from lens point p it is
    # seen at 0.1 + p (1/5 - 1/10), so over the disk the middle row's alpha is the share of
    # the disk left of the chord at (0.1 - x) / (0.25 * 0.1) (closed form below), 2.2 pixels
    # of the 64 across the frame's 0.72 either side of the edge.
    done = blender.run(sampled_cube, cube_path=cube, out_path=str(tmp_path / "dof"), samples=512, lens=[5.0, 0.1])
    alpha = read_channels(done["exr"])[f"{layer}.Combined.A"][24]
    x = -0.36 + (np.arange(64) + 0.5) * 0.72 / 64
    a = np.clip((0.1 - x) / 0.025, -1.0, 1.0)
    share = 0.5 + (a * np.sqrt(1 - a * a) + np.arcsin(a)) / np.pi
    right = x > 0.0
    assert np.abs(alpha[right] - share[right]).max() < 0.03, np.round(alpha[right], 3)
    assert ((alpha[right] > 0.02) & (alpha[right] < 0.98)).sum() >= 3


def clipped_cube(cube_path, out_path, display_type, rotation, size):
    """(In Blender) render_cube's cube seen from above, cut by a Clip Empty at the origin."""
    import bpy
    from scene_helpers import add_camera, constant_transfer_function, empty_scene, import_volume, write_multilayer_exr

    scene = empty_scene(64, 48)
    add_camera(scene, location=(0.0, 0.0, 10.0), ortho_scale=4.0)
    obj = import_volume(cube_path)
    constant_transfer_function(obj, OPACITY, DENSITY)
    empty = bpy.data.objects.new("Clip", None)
    empty.empty_display_type, empty.empty_display_size = display_type, size
    empty.rotation_euler = rotation
    scene.collection.objects.link(empty)
    obj.cellcast.clip_object = empty
    return {"exr": write_multilayer_exr(scene, out_path), "view_layer": scene.view_layers[0].name}


def test_a_clip_empty_cuts_the_volume_exactly(blender, cube, tmp_path):
    # Issue 31. A Single Arrow Empty turned 90 degrees about Y points its local Z along world
    # +X: it keeps x <= 0, the left half of the 2-unit cube (columns 16-31 at 16 pixels per
    # unit), each ray's chord 2 (alpha 1 - exp(-0.8 x 0.5 x 2) = 0.5507). A Cube Empty of size
    # 0.5 keeps [-0.5, 0.5]^3: chord 1 (alpha 0.3297) over columns 24-39, rows 16-31.
    done = blender.run(
        clipped_cube,
        cube_path=cube,
        out_path=str(tmp_path / "plane"),
        display_type="SINGLE_ARROW",
        rotation=[0.0, math.radians(90.0), 0.0],
        size=1.0,
    )
    alpha = read_channels(done["exr"])[f"{done['view_layer']}.Combined.A"]
    assert np.allclose(alpha[10:38, 17:31], 1 - math.exp(-OPACITY * DENSITY * 2.0), atol=2e-3)
    assert np.all(alpha[:, 32:] == 0.0)
    done = blender.run(
        clipped_cube,
        cube_path=cube,
        out_path=str(tmp_path / "box"),
        display_type="CUBE",
        rotation=[0.0, 0.0, 0.0],
        size=0.5,
    )
    alpha = read_channels(done["exr"])[f"{done['view_layer']}.Combined.A"]
    assert np.allclose(alpha[17:31, 25:39], 1 - math.exp(-OPACITY * DENSITY * 1.0), atol=2e-3)
    outside = np.ones_like(alpha, bool)
    outside[16:32, 24:40] = False
    assert np.all(alpha[outside] == 0.0)


def shaded_cut(path, out_path):
    """(In Blender) write_gradient_cube's cube (field (x + 1) / 2) seen from above through a
    ramp from red at 0 to blue at 1 (alpha 0.2), cut by a Plain Axes Empty at z = 0.5 with
    Shade Cut Face on, as the Clip panel sets them; all passes on."""
    import bpy
    from scene_helpers import (
        add_camera,
        empty_scene,
        enable_passes,
        import_volume,
        ramp_alpha_only,
        write_multilayer_exr,
    )

    scene = empty_scene(32, 32)
    add_camera(scene, location=(0.0, 0.0, 10.0), ortho_scale=4.0)
    obj = import_volume(path)
    settings = obj.cellcast
    settings.share_colour_map = False
    ramp = settings.color_ramp
    ramp_alpha_only(settings)
    while len(ramp.elements) > 2:
        ramp.elements.remove(ramp.elements[-1])
    (low, high) = ramp.elements
    low.position, low.color = 0.0, (1.0, 0.0, 0.0, 0.2)
    high.position, high.color = 1.0, (0.0, 0.0, 1.0, 0.2)
    settings.use_auto_range = False
    settings.range_min, settings.range_max = 0.0, 1.0
    empty = bpy.data.objects.new("Clip", None)
    empty.location = (0.0, 0.0, 0.5)
    scene.collection.objects.link(empty)
    settings.clip_object = empty
    settings.clip_shade_cut_face = True
    enable_passes(scene)
    return {"exr": write_multilayer_exr(scene, out_path), "view_layer": scene.view_layers[0].name}


def test_shade_cut_face_draws_the_colour_map_at_the_field_on_the_cut(blender, tmp_path):
    # Issue 31. The Empty keeps z <= 0.5: every ray from above enters the kept part through
    # the plane, inside the cube over columns and rows 8-23 (8 pixels per unit, x = -2 + (c +
    # 0.5) / 8 at column c). There the cut face is opaque, in the ramp's colour at the field
    # s = (x + 1) / 2 of the hit point: (1 - s, 0, s), alpha 1; its Depth is 10 - 0.5 = 9.5.
    path = write_gradient_cube(tmp_path / "gradient.vtu", 1.0)
    done = blender.run(shaded_cut, path=path, out_path=str(tmp_path / "cut"))
    channels = read_channels(done["exr"])
    layer = done["view_layer"]
    s = (-2.0 + (np.arange(9, 23) + 0.5) / 8.0 + 1.0) / 2.0
    inside = (slice(9, 23), slice(9, 23))
    for channel, expected in zip("RGBA", [1.0 - s, 0.0 * s, s, 1.0 + 0.0 * s]):
        values = channels[f"{layer}.Combined.{channel}"][inside]
        assert np.abs(values - expected[None, :]).max() < 1e-4, (channel, values[0], expected)
    assert np.allclose(channels[f"{layer}.Depth.Z"][inside], 9.5, atol=1e-4)
    alpha = channels[f"{layer}.Combined.A"]
    outside = np.ones_like(alpha, bool)
    outside[8:24, 8:24] = False
    assert np.all(alpha[outside] == 0.0)


def cell_layers(path, out_path):
    """(In Blender) The two-layer cell field seen from above at the defaults (EME,
    pre-integrated), a ramp from red (alpha 0.2) at 0 to blue (alpha 1) at 1, absolute
    density 1."""
    from scene_helpers import add_camera, empty_scene, import_volume, ramp_alpha_only, write_multilayer_exr

    scene = empty_scene(16, 16)
    add_camera(scene, location=(0.0, 0.0, 10.0), ortho_scale=1.0)
    obj = import_volume(path)
    settings = obj.cellcast
    settings.field, settings.field_association = "layer", "CELL"
    ramp = settings.color_ramp
    ramp_alpha_only(settings)
    while len(ramp.elements) > 2:
        ramp.elements.remove(ramp.elements[-1])
    (low, high) = ramp.elements
    low.position, low.color = 0.0, (1.0, 0.0, 0.0, 0.2)
    high.position, high.color = 1.0, (0.0, 0.0, 1.0, 1.0)
    settings.use_auto_range = False
    settings.range_min, settings.range_max = 0.0, 1.0
    settings.density_mode, settings.density = "ABSOLUTE", 1.0
    return {"exr": write_multilayer_exr(scene, out_path), "view_layer": scene.view_layers[0].name}


def test_a_cell_field_is_constant_in_each_cell(blender, tmp_path):
    # Issue 30: a field per cell (finite-volume solvers' output) jumps at the faces; it was
    # integrated as a ramp from the value of the cell just left. Seen from above, each ray
    # crosses one unit of the top layer (0.75: colour (0.25, 0, 0.75), extinction 0.8) and
    # then one of the bottom one (0.25: colour (0.75, 0, 0.25), extinction 0.4):
    #   alpha = 1 - exp(-1.2) = 0.698806,
    #   R = 0.25 (1 - e^-0.8) + 0.75 e^-0.8 (1 - e^-0.4) = 0.248769,
    #   B = 0.75 (1 - e^-0.8) + 0.25 e^-0.8 (1 - e^-0.4) = 0.450037.
    done = blender.run(cell_layers, path=write_cell_layers(tmp_path / "layers.vtu"), out_path=str(tmp_path / "layers"))
    channels = read_channels(done["exr"])
    layer = done["view_layer"]
    for channel, expected in zip("RGBA", [0.248769, 0.0, 0.450037, 0.698806]):
        values = channels[f"{layer}.Combined.{channel}"]
        assert np.allclose(values, expected, atol=1e-4), (channel, values.min(), values.max(), expected)


@pytest.mark.parametrize("integration", ["AVERAGE", "EXACT"])
def test_camera_clip_range_cuts_the_volume(blender, cube, tmp_path, integration):
    # The cube's top is 8 units below the camera and its chord 3: clipping at depth 9 leaves 1
    # (a constant medium: every integration rule gives the same answer).
    done = blender.run(
        render_cube,
        cube_path=cube,
        out_path=str(tmp_path / "clipped"),
        scale=[1.0, 1.0, 1.5],
        location=[0.0, 0.0, 0.5],
        opacity=OPACITY,
        density=DENSITY,
        clip=[0.1, 9.0],
        integration=integration,
    )
    alpha = read_channels(done["exr"])[f"{done['view_layer']}.Combined.A"]
    assert np.allclose(alpha[14:34, 18:46], 1.0 - math.exp(-OPACITY * DENSITY * 1.0), atol=2e-3)


def world_scene(cube_path, out_path, color, strength):
    """(In Blender) The cube of render_cube with the film not transparent, in a World whose
    Background node is `color` x `strength` and whose viewport colour is something else."""
    from scene_helpers import (
        add_camera,
        constant_transfer_function,
        empty_scene,
        import_volume,
        world_background,
        write_multilayer_exr,
    )

    scene = empty_scene(64, 48)
    scene.render.film_transparent = False
    add_camera(scene, location=(0.0, 0.0, 10.0), ortho_scale=4.0)
    constant_transfer_function(import_volume(cube_path), OPACITY, DENSITY)
    world = world_background(scene, color, strength)
    world.color = (0.9, 0.0, 0.9)  # the viewport display colour: not what a render shows
    return {"exr": write_multilayer_exr(scene, out_path)}


def test_opaque_film_shows_the_worlds_background_node(blender, cube, tmp_path):
    color, strength = [0.2, 0.1, 0.05], 2.0
    done = blender.run(world_scene, cube_path=cube, out_path=str(tmp_path / "world"), color=color, strength=strength)
    channels = read_channels(done["exr"])
    rgba = np.stack([channels[f"ViewLayer.Combined.{c}"] for c in "RGBA"], axis=-1)
    assert np.all(rgba[..., 3] == 1.0)
    behind = np.array(color) * strength
    assert np.allclose(rgba[:, :12, :3], behind, atol=1e-5), "outside the cube: the background alone"
    # Premultiplied white over the background.
    alpha = 1.0 - math.exp(-OPACITY * DENSITY * 2.0)
    assert np.allclose(rgba[14:34, 18:46, :3], alpha + (1 - alpha) * behind, atol=2e-3)


def compositor_sockets(cube_path):
    """(In Blender) The Render Layers node's sockets with Cellcast's passes off, then on."""
    import bpy
    from scene_helpers import empty_scene, enable_passes, import_volume

    scene = empty_scene(8, 8)
    import_volume(cube_path)
    # A Render Layers node in the scene's compositor (a node group from 5.0 on).
    if bpy.app.version >= (5, 0, 0):
        tree = bpy.data.node_groups.new("Compositor", "CompositorNodeTree")
        scene.compositing_node_group = tree
    else:
        scene.use_nodes = True
        tree = scene.node_tree
    node = tree.nodes.new("CompositorNodeRLayers")
    found = {"off": [s.name for s in node.outputs if s.enabled]}
    enable_passes(scene)
    found["on"] = [s.name for s in node.outputs if s.enabled]
    return found


def test_passes_are_compositor_sockets(blender, cube):
    found = blender.run(compositor_sockets, cube_path=cube)
    assert "Image" in found["off"] and "Alpha" in found["off"]
    assert not {"Depth", "Cells", "Failed"} & set(found["off"])
    assert {"Image", "Alpha", "Depth", "Cells", "Failed"} <= set(found["on"])


def two_cubes(cube_path, out_path, opacity, density):
    """(In Blender) Two cubes one behind the other along the view axis (composited front to back)."""
    from scene_helpers import add_camera, constant_transfer_function, empty_scene, import_volume, write_multilayer_exr

    scene = empty_scene(32, 32)
    add_camera(scene, location=(0.0, 0.0, 10.0), ortho_scale=6.0)
    for z, color in ((2.0, (1.0, 0.0, 0.0)), (-2.0, (0.0, 0.0, 1.0))):
        obj = import_volume(cube_path)
        obj.location = (0.0, 0.0, z)
        constant_transfer_function(obj, opacity, density, color)
    return {"exr": write_multilayer_exr(scene, out_path)}


def test_volumes_composite_front_to_back(blender, cube, tmp_path):
    done = blender.run(two_cubes, cube_path=cube, out_path=str(tmp_path / "two"), opacity=1.0, density=0.4)
    channels = read_channels(done["exr"])
    a = 1.0 - math.exp(-0.4 * 2.0)  # each cube: a 2-unit chord
    middle = (slice(14, 18), slice(14, 18))
    assert np.allclose(channels["ViewLayer.Combined.A"][middle], 1 - (1 - a) ** 2, atol=2e-3)
    # The red cube is in front: red is its whole alpha, blue is what the red one lets through.
    assert np.allclose(channels["ViewLayer.Combined.R"][middle], a, atol=2e-3)
    assert np.allclose(channels["ViewLayer.Combined.B"][middle], (1 - a) * a, atol=2e-3)


CAMERAS = {
    "perspective": dict(location=[2.0, -3.0, 1.5], rotation=[1.2, 0.0, 0.5], lens=40.0),
    "shifted_vertical_fit": dict(
        location=[2.0, -3.0, 1.5], rotation=[1.2, 0.0, 0.5], lens=30.0, shift=[0.1, -0.15], sensor_fit="VERTICAL"
    ),
    "orthographic": dict(location=[1.0, -4.0, 0.5], rotation=[1.5, 0.0, 0.2], ortho_scale=5.0, shift=[-0.05, 0.1]),
}


def projection_frames(cameras, width, height):
    """(In Blender) The engine's view rectangle of each camera, from the camera's settings and
    from the projection matrix Blender computes for it (what the viewport preview converts)."""
    import bpy
    from scene_helpers import add_camera, addon_module, empty_scene

    scene = empty_scene(width, height)
    views = addon_module("export.views")
    depsgraph = bpy.context.evaluated_depsgraph_get()
    found = []
    for settings in cameras:
        camera = add_camera(scene, location=(0.0, 0.0, 0.0), **settings)
        matrix = camera.calc_matrix_camera(depsgraph, x=width, y=height)
        found.append(
            {
                "from_settings": views.view_frame(camera.data, scene.render, width, height),
                "from_projection": views.frame_from_projection(matrix, camera.data.type != "ORTHO"),
            }
        )
    return found


def test_view_frame_matches_blenders_projection(blender):
    cameras = [
        dict(ortho_scale=None, lens=35.0, shift=[0.2, -0.1]),
        dict(lens=80.0, sensor_fit="VERTICAL"),
        dict(lens=20.0, sensor_fit="HORIZONTAL", shift=[0.0, 0.3]),
        dict(ortho_scale=3.0, shift=[-0.1, 0.05]),
    ]
    for width, height in ((160, 90), (90, 160)):
        for found in blender.run(projection_frames, cameras=cameras, width=width, height=height):
            assert found["from_settings"] == pytest.approx(found["from_projection"], rel=1e-5), (width, height)


def viewport_preview(cube_path, out_path, camera):
    """(In Blender) The viewport preview's rendering, for a viewport in camera view, next to
    the F12 render.

    Drawing needs a GPU context (none in background mode), so this stops at the pixels:
    region_3d stands in for a viewport looking through the scene camera.
    """
    import bpy
    from scene_helpers import (
        add_camera,
        addon_module,
        camera_viewport_view,
        constant_transfer_function,
        empty_scene,
        import_volume,
        scene_snapshot,
        write_multilayer_exr,
    )

    width, height = 40, 30
    scene = empty_scene(width, height)
    camera_object = add_camera(scene, **camera)
    obj = import_volume(cube_path)
    obj.rotation_euler = (0.4, 0.2, 0.0)
    constant_transfer_function(obj, 1.0, 0.6)
    # A surface cutting into the volume: the viewport stops its rays there as F12 does.
    bpy.ops.mesh.primitive_cube_add(size=0.8, location=(0.6, -0.6, 0.0))
    exr = write_multilayer_exr(scene, out_path)
    view = camera_viewport_view(camera_object, width, height)
    passes = addon_module("engine.pipeline").render_snapshot(scene_snapshot(), view).passes
    bpy.data.objects.remove(bpy.context.object)
    alone = addon_module("engine.pipeline").render_snapshot(scene_snapshot(), view).passes
    return {
        "exr": exr,
        "alpha": passes["Combined"][..., 3].tolist(),
        "alpha_without_surface": alone["Combined"][..., 3].tolist(),
    }


@pytest.mark.parametrize("camera", ["perspective", "orthographic"])
def test_viewport_preview_sees_what_the_camera_renders(blender, cube, tmp_path, camera):
    settings = {
        "perspective": dict(location=[0.5, -5.0, 1.0], rotation=[1.4, 0.0, 0.1], lens=30.0, shift=[0.1, 0.0]),
        "orthographic": dict(location=[0.5, -5.0, 1.0], rotation=[1.4, 0.0, 0.1], ortho_scale=4.0),
    }[camera]
    done = blender.run(viewport_preview, cube_path=cube, out_path=str(tmp_path / "f12"), camera=settings)
    rendered = read_channels(done["exr"])["ViewLayer.Combined.A"]
    assert rendered.max() > 0.3
    assert np.allclose(np.array(done["alpha"]), rendered, atol=1e-4)
    cut = np.array(done["alpha_without_surface"]) - rendered
    assert cut.max() > 0.05 and cut.min() > -1e-6, "the surface takes away what lies behind it, nothing more"


def world_point(cube_path, out_path, point, camera, width, height, percentage=100):
    """(In Blender) A small cube centred on a world point; where world_to_camera_view says it must land."""
    from bpy_extras.object_utils import world_to_camera_view
    from mathutils import Vector
    from scene_helpers import add_camera, constant_transfer_function, empty_scene, import_volume, write_multilayer_exr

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


@pytest.mark.parametrize("camera", sorted(CAMERAS))
def test_world_point_lands_where_blender_projects_it(blender, cube, tmp_path, camera):
    done = blender.run(
        world_point,
        cube_path=cube,
        out_path=str(tmp_path / camera),
        point=[0.4, 0.3, -0.2],
        camera=CAMERAS[camera],
        width=120,
        height=90,
        percentage=50,
    )
    alpha = read_channels(done["exr"])["ViewLayer.Combined.A"]
    width, height = done["size"]
    assert alpha.shape == (height, width)
    rows, cols = np.nonzero(alpha > 0.01)
    assert len(rows), "the small volume is in view"
    weights = alpha[rows, cols]
    # Pixel centres: column x covers [x, x + 1) of ndc * width; rows run top to bottom.
    found = (np.average(cols, weights=weights) + 0.5, np.average(rows, weights=weights) + 0.5)
    ndc_x, ndc_y, _ = done["ndc"]
    expected = (ndc_x * width, (1.0 - ndc_y) * height)
    assert np.hypot(found[0] - expected[0], found[1] - expected[1]) < 1.0, (found, expected)


def border(cube_path, out_dir, crop):
    """(In Blender) The same scene rendered whole and with a border (cropped to it or not)."""
    from scene_helpers import add_camera, constant_transfer_function, empty_scene, import_volume, write_multilayer_exr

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


@pytest.mark.parametrize("crop", [True, False], ids=["cropped", "not_cropped"])
def test_border_renders_its_window(blender, cube, tmp_path, crop):
    done = blender.run(border, cube_path=cube, out_dir=str(tmp_path), crop=crop)
    full = read_channels(done["full"])
    bordered = read_channels(done["border"])
    full_alpha = full["ViewLayer.Combined.A"]
    assert full_alpha.shape == (40, 50)  # 100 x 80 at 50 %
    # Border x in [0.25, 0.75) of 50 -> columns 12..37; y in [0.2, 0.6) of 40 from the
    # bottom -> rows 8..24 from the bottom, 16..32 from the top.
    window = (slice(16, 32), slice(12, 37))
    border_alpha = bordered["ViewLayer.Combined.A"]
    if crop:
        assert border_alpha.shape == (16, 25)
        assert np.allclose(border_alpha, full_alpha[window], atol=1e-5)
    else:
        assert border_alpha.shape == full_alpha.shape
        assert np.allclose(border_alpha[window], full_alpha[window], atol=1e-5)
        outside = np.ones_like(border_alpha, dtype=bool)
        outside[window] = False
        assert np.all(border_alpha[outside] == 0.0)
    assert full_alpha[window].max() > 0.1, "the border sees part of the volume"


def errors(cube_path, missing_path, bad_field_path, bad_cells_path):
    """(In Blender) Renders that must fail with a clear error."""
    import bpy
    from scene_helpers import add_camera, empty_scene, import_volume, render_error

    found = {}
    scene = empty_scene(16, 16)
    found["no_camera"] = render_error(scene)
    add_camera(scene, location=(0.0, 0.0, 10.0), kind="PANO")
    import_volume(cube_path)
    found["panoramic"] = render_error(scene)
    scene.camera.data.type = "PERSP"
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


def test_failures_are_render_errors(blender, cube, tmp_path):
    bad_cells = write_bad_cells(tmp_path / "bad_cells.vtu")
    found = blender.run(
        errors,
        cube_path=cube,
        missing_path=str(tmp_path / "missing.vtu"),
        bad_field_path=cube,
        bad_cells_path=bad_cells,
    )
    assert found["ok"] is None
    assert "no camera" in found["no_camera"]
    assert "panoramic" in found["panoramic"]
    assert "missing.vtu" in found["missing_file"] and "not found" in found["missing_file"]
    assert "no_such_field" in found["unknown_field"] and "density" in found["unknown_field"]
    assert "bad_cells.vtu" in found["bad_cells"] and "cell 1 refers to vertex 9" in found["bad_cells"], found[
        "bad_cells"
    ]


def mesh_cache(cube_path, hidden_missing_path):
    """(In Blender) What is rebuilt between renders: only a changed file, field or frame rebuilds the mesh."""
    from scene_helpers import add_camera, empty_scene, import_volume, mesh_builds, render_error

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
    assert obj.cellcast.field == "radius", "the cube's default field (its density is constant)"
    obj.cellcast.field = "density"
    errors.append(render_error(scene))
    builds["other_field"] = mesh_builds()
    return {"builds": builds, "errors": errors}


def test_mesh_cache_rebuilds_only_for_new_data(blender, cube, tmp_path):
    found = blender.run(mesh_cache, cube_path=cube, hidden_missing_path=str(tmp_path / "never_read.vtu"))
    assert found["errors"] == [None, None, None], "the hidden object's missing file is never read"
    assert found["builds"] == {"first": 1, "camera_ramp_transform": 1, "other_field": 2}


def transfer_function_reuse(cube_path):
    """(In Blender) Whether renders reuse the core TransferFunction (and so its pre-integration table)."""
    from scene_helpers import empty_scene, import_volume, scene_snapshot

    empty_scene(16, 16)
    obj = import_volume(cube_path)

    def current():
        return scene_snapshot().volumes[0].transfer_function

    first = current()
    obj.location.x = 0.5  # moving the object changes neither mesh nor transfer function
    moved = current()
    obj.cellcast.color_ramp.elements[0].color = (1.0, 0.0, 0.0, 0.5)
    recoloured = current()
    obj.cellcast.color_ramp.elements[0].color = (0.0, 0.0, 0.0, 0.0)
    obj.cellcast.color_ramp.elements[0].color = (1.0, 0.0, 0.0, 0.5)
    back = current()
    return {
        "moved_reuses": moved is first,
        "recoloured_is_new": recoloured is not first,
        "same_ramp_again_reuses": back is recoloured,
    }


def test_renders_reuse_the_transfer_function(blender, cube):
    # Pre-integration (the default) tabulates the transfer function inside the core's
    # object on first use; a new object per render would rebuild the table every time.
    assert blender.run(transfer_function_reuse, cube_path=cube) == {
        "moved_reuses": True,
        "recoloured_is_new": True,
        "same_ramp_again_reuses": True,
    }


def culled_close_up(cube_path, out_dir):
    """(In Blender) F12 of a close-up of a quarter of the cube, its status line caught by a
    render_stats handler, and whether its mesh was read culled, at one sample a pixel and
    at 16; then the same after *Load* built the whole mesh."""
    import bpy
    from scene_helpers import (
        add_camera,
        addon_module,
        constant_transfer_function,
        empty_scene,
        enable_passes,
        import_volume,
        mesh_builds,
        write_multilayer_exr,
    )

    scene = empty_scene(32, 32)
    add_camera(scene, location=(0.5, 0.5, 10.0), ortho_scale=1.0)
    obj = import_volume(cube_path)
    obj.cellcast.field = "radius"
    obj.cellcast.field_association = "CELL"
    constant_transfer_function(obj, 0.8, 0.5)
    enable_passes(scene)
    lines = []
    handler = lambda *args: lines.append(" ".join(str(a) for a in args))  # noqa: E731
    bpy.app.handlers.render_stats.append(handler)
    culled = write_multilayer_exr(scene, os.path.join(out_dir, "culled"))
    culled_lines, lines[:] = list(lines), []
    # A culled build's cache key is (whole mesh's key, views' key, read culled).
    read_culled = [key[2] for key in addon_module("export.mesh_cache").mesh_cache._entries if len(key) == 3]
    scene.cellcast.samples = 16
    scene.render.filter_size = 8.0
    sampled = write_multilayer_exr(scene, os.path.join(out_dir, "sampled"))
    sampled_lines, lines[:] = list(lines), []
    bpy.context.view_layer.objects.active = obj
    bpy.ops.cellcast.load_volume()
    whole_sampled = write_multilayer_exr(scene, os.path.join(out_dir, "whole_sampled"))
    scene.cellcast.samples, scene.render.filter_size = 1, 1.5
    whole = write_multilayer_exr(scene, os.path.join(out_dir, "whole"))
    bpy.app.handlers.render_stats.remove(handler)
    return {
        "culled": culled,
        "whole": whole,
        "sampled": sampled,
        "whole_sampled": whole_sampled,
        "culled_lines": culled_lines,
        "sampled_lines": sampled_lines,
        "read_culled": read_culled,
        "whole_lines": lines,
        "builds": mesh_builds(),
    }


def test_a_close_up_builds_the_cells_in_view_and_renders_the_same(blender, tmp_path):
    # 8^3 hexahedra of side 0.25 over [-1, 1]^3; the camera sees x, y in [0, 1] (32 pixels),
    # widened by a pixel (1/32): the columns over [-0.25, 1], 5 x 5 of 8 cells = 200 of 512.
    cube = write_cube(tmp_path / "cube8.vtu", n=8)
    done = blender.run(culled_close_up, cube_path=cube, out_dir=str(tmp_path))
    assert any("200 of 512 cells in view" in line for line in done["culled_lines"]), done["culled_lines"]
    # Absolute density and a manual range: nothing needs the whole file, so it was read culled.
    assert done["read_culled"] == [True]
    # 16 samples a pixel reach Filter Size (8 pixels) further: [-9/32, 1], the columns over
    # [-0.5, 1], 6 x 6 of 8 cells = 288 of 512.
    assert any("288 of 512 cells in view" in line for line in done["sampled_lines"]), done["sampled_lines"]
    assert any("| 512 cells |" in line for line in done["whole_lines"]), done["whole_lines"]
    assert done["builds"] == 3
    for culled_name, whole_name in [("culled", "whole"), ("sampled", "whole_sampled")]:
        culled, whole = read_channels(done[culled_name]), read_channels(done[whole_name])
        assert set(culled) == set(whole)
        for name in whole:
            assert np.array_equal(culled[name].view(np.uint32), whole[name].view(np.uint32)), (culled_name, name)
        assert whole["ViewLayer.Combined.A"].max() > 0.5
