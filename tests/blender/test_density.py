"""Density relative to the data: the default means the same picture at any object scale and
on any mesh size; absolute density stays per world unit."""

import math
from pathlib import Path

import numpy as np
import pytest

from exr_files import read_channels
from fixtures.volume_files import write_box, write_cube

OPACITY = 0.8
FIRE = Path(__file__).resolve().parents[3] / "shared" / "data" / "real" / "fire_ug.vtu"


def scaled_cube(cube_path, out_path, scale, mode, density):
    """(In Blender) The constant cube [-1, 1]^3 at object `scale` (x, y, z), seen down -Z by an
    orthographic camera scaled with it (the largest of the scale's components), so that the
    picture's framing does not change with a uniform scale."""
    from scene_helpers import add_camera, constant_transfer_function, empty_scene, import_volume, write_multilayer_exr

    scene = empty_scene(32, 24)
    size = max(scale)
    camera = add_camera(scene, location=(0.0, 0.0, 10.0 * size), ortho_scale=4.0 * size)
    camera.data.clip_start, camera.data.clip_end = 0.1 * size, 100.0 * size
    obj = import_volume(cube_path)
    found = {"default_mode": obj.cellcast.density_mode, "default_density": obj.cellcast.density}
    constant_transfer_function(obj, OPACITY, density)
    obj.cellcast.density_mode = mode
    obj.scale = scale
    found["exr"] = write_multilayer_exr(scene, out_path)
    return found


def cube_alpha(blender, cube, tmp_path, scale, mode, density=2.0):
    name = f"{mode}_{'_'.join(map(str, scale))}"
    found = blender.run(
        scaled_cube, cube_path=cube, out_path=str(tmp_path / name), scale=scale, mode=mode, density=density
    )
    return found, read_channels(found["exr"])["ViewLayer.Combined.A"]


def test_relative_density_gives_the_same_picture_at_any_scale(blender, tmp_path):
    cube = write_cube(tmp_path / "cube.vtu")
    found, reference = cube_alpha(blender, cube, tmp_path, [1.0, 1.0, 1.0], "RELATIVE")
    assert found["default_mode"] == "RELATIVE"
    # The view's chord is 2; the cube's mean chord 4 V / S = 4 * 8 / 24 = 4/3, whatever the
    # scale: optical depth 0.8 * 2 * 2 / (4/3) = 2.4.
    expected = 1.0 - math.exp(-OPACITY * 2.0 * 2.0 / (4.0 / 3.0))
    assert np.allclose(reference[8:16, 10:22], expected, atol=2e-3), (reference[8:16, 10:22].mean(), expected)
    for k in (0.3, 60.0):
        _, alpha = cube_alpha(blender, cube, tmp_path, [k, k, k], "RELATIVE")
        assert np.abs(alpha - reference).max() <= 1e-4, k
    # Non-uniform: the box 2 x 1 x 3, V = 6, S = 2 (2 + 3 + 6) = 22, mean chord 24/22 = 12/11;
    # the view's chord (z) 3: optical depth 0.8 * 2 * 3 / (12/11) = 4.4. Uniformly scaled
    # again, the picture stays.
    base = np.array([1.0, 0.5, 1.5])
    _, stretched = cube_alpha(blender, cube, tmp_path, base.tolist(), "RELATIVE")
    expected = 1.0 - math.exp(-OPACITY * 2.0 * 3.0 / (12.0 / 11.0))
    assert np.isclose(stretched[12, 16], expected, atol=2e-3), (stretched[12, 16], expected)
    for k in (0.3, 60.0):
        _, alpha = cube_alpha(blender, cube, tmp_path, (base * k).tolist(), "RELATIVE")
        assert np.abs(alpha - stretched).max() <= 1e-4, k


COLOUR = (0.2, 0.6, 1.0)


def box_at_default_density(box_path, out_path, edge_on):
    """(In Blender) A box imported with its default (relative) density, every value mapped to
    COLOUR at OPACITY, seen by an orthographic camera 4 units wide down -Z (face-on) or down
    -X (edge-on) on 33 x 33 pixels, so that the middle pixel's ray runs through the origin."""
    from scene_helpers import add_camera, constant_transfer_function, empty_scene, import_volume, write_multilayer_exr

    scene = empty_scene(33, 33)
    if edge_on:
        add_camera(scene, location=(10.0, 0.0, 0.0), rotation=(math.pi / 2, 0.0, math.pi / 2), ortho_scale=4.0)
    else:
        add_camera(scene, location=(0.0, 0.0, 10.0), ortho_scale=4.0)
    obj = import_volume(box_path)
    default = obj.cellcast.density
    constant_transfer_function(obj, OPACITY, default, COLOUR)
    obj.cellcast.density_mode = "RELATIVE"
    return {"default_density": default, "exr": write_multilayer_exr(scene, out_path)}


def test_a_slab_face_on_reads_like_a_cube_and_edge_on_shows_its_colour(blender, tmp_path):
    cube = write_cube(tmp_path / "cube.vtu")
    slab = write_box(tmp_path / "slab.vtu", (-1.0, -1.0, -0.01), (1.0, 1.0, 0.01), (4, 4, 1))  # 100:100:1
    views = {
        name: blender.run(box_at_default_density, box_path=path, out_path=str(tmp_path / name), edge_on=edge)
        for name, path, edge in [("cube", cube, False), ("slab", slab, False), ("edge", slab, True)]
    }
    assert views["cube"]["default_density"] == 1.5
    alpha = {name: read_channels(found["exr"])["ViewLayer.Combined.A"] for name, found in views.items()}
    # The cube (mean chord 4/3, see above), face-on through 2: optical depth 0.8 * 1.5 * 2 / (4/3)
    # = 1.8, alpha 0.835. The slab 2 x 2 x 0.02: V = 0.08, S = 2 (2 * 2 + 2 * 0.02 + 2 * 0.02) =
    # 8.16, mean chord 4 * 0.08 / 8.16 = 0.0392; face-on through 0.02: 0.8 * 1.5 * 0.02 / 0.0392
    # = 0.612, alpha 0.458. (Across the diagonal, as before: 0.034 against the cube's 0.937.)
    cube_alpha_, slab_alpha = 1.0 - math.exp(-1.8), 1.0 - math.exp(-0.8 * 1.5 * 0.02 * 8.16 / 0.32)
    assert np.isclose(alpha["cube"][16, 16], cube_alpha_, atol=2e-3), (alpha["cube"][16, 16], cube_alpha_)
    assert np.isclose(alpha["slab"][16, 16], slab_alpha, atol=2e-3), (alpha["slab"][16, 16], slab_alpha)
    assert alpha["cube"][16, 16] / alpha["slab"][16, 16] < 2.0, "within a factor of 2"
    # Edge-on, the middle row's ray runs 2 along the slab, 51 mean chords: optical depth 61, so
    # the slab is an opaque line of COLOUR as thick as the slab (a pixel row here, the rows next
    # to it clear of it), not black.
    edge = read_channels(views["edge"]["exr"])
    assert np.isclose(edge["ViewLayer.Combined.A"][16, 16], 1.0, atol=1e-4)
    colour = [edge[f"ViewLayer.Combined.{c}"][16, 16] for c in "RGB"]
    assert np.allclose(colour, COLOUR, atol=2e-3), colour
    assert edge["ViewLayer.Combined.A"][[15, 17], 16].max() == 0.0


def test_absolute_density_is_per_world_unit(blender, tmp_path):
    cube = write_cube(tmp_path / "cube.vtu")
    for k in (0.3, 1.0, 3.0):
        _, alpha = cube_alpha(blender, cube, tmp_path, [k, k, k], "ABSOLUTE", density=0.5)
        expected = 1.0 - math.exp(-OPACITY * 0.5 * 2.0 * k)
        assert np.isclose(alpha[12, 16], expected, atol=2e-3), (k, alpha[12, 16], expected)


def fresh_import(path, out_path, density=None):
    """(In Blender) A file imported with its defaults (the demo volume added when `path` is
    None; the density `density` if given), seen by an orthographic camera framing its
    bounding box from the -Y side."""
    import bpy
    from mathutils import Vector
    from scene_helpers import add_camera, empty_scene, import_volume, write_multilayer_exr

    scene = empty_scene(96, 72)
    scene.render.film_transparent = True
    if path is None:
        bpy.ops.cellcast.add_demo_volume()
        obj = bpy.context.object
    else:
        obj = import_volume(path)
    if density is not None:
        obj.cellcast.density = density
    corners = [obj.matrix_world @ Vector(c) for c in obj.bound_box]
    low = Vector([min(c[i] for c in corners) for i in range(3)])
    high = Vector([max(c[i] for c in corners) for i in range(3)])
    size = (high - low).length
    camera = add_camera(
        scene,
        location=((low + high) / 2) + Vector((0.0, -2.0 * size, 0.0)),
        rotation=(math.pi / 2, 0.0, 0.0),
        ortho_scale=1.1 * size,
    )
    camera.data.clip_end = 10.0 * size
    bpy.context.view_layer.update()
    return {"exr": write_multilayer_exr(scene, out_path), "density": obj.cellcast.density}


@pytest.mark.skipif(not FIRE.is_file(), reason="no fire_ug.vtu in ../shared/data/real")
def test_a_fresh_import_is_neither_blank_nor_opaque(blender, tmp_path):
    found = blender.run(fresh_import, path=str(FIRE), out_path=str(tmp_path / "fire"))
    alpha = read_channels(found["exr"])["ViewLayer.Combined.A"]
    covered = alpha > 0.01
    assert covered.mean() > 0.1, "the volume shows"
    assert 0.3 < alpha.max() < 0.98, alpha.max()
    assert np.median(alpha[covered]) < 0.9, "not opaque"
