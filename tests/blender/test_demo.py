"""Add > Volume Mesh, and the transfer function's presets and inversion."""

import pytest


def demo_and_presets():
    """(In Blender) Add > Volume Mesh renders out of the box; presets and inversion edit the ramp."""
    import bpy
    from scene_helpers import add_camera, addon_module, empty_scene, render_error

    scene = empty_scene(24, 24)
    add_camera(scene, location=(4.0, -4.0, 3.0), rotation=(1.1, 0.0, 0.78))
    bpy.ops.cellcast.add_demo_volume(resolution=6)
    obj = bpy.context.object
    ramp = obj.cellcast.color_ramp

    def opacity():
        return addon_module("volume_object.transfer_function").opacity_table(obj.cellcast.transfer_function, 5)

    alpha_before = [ramp.evaluate(t / 4)[3] for t in range(5)]
    curve_before = opacity()
    bpy.ops.cellcast.transfer_function_preset(preset="MAGMA")
    magma = [list(ramp.evaluate(t / 4)) for t in range(5)]
    bpy.ops.cellcast.transfer_function_invert()
    inverted = [list(ramp.evaluate(t / 4)) for t in range(5)]
    curve_after = opacity()
    error = render_error(scene)
    return {
        "error": error,
        "fields": {f.name: f.association for f in obj.cellcast.fields},
        "alpha_before": alpha_before,
        "curve": [curve_before, curve_after],
        "magma": magma,
        "inverted": inverted,
        "faces": len(obj.data.polygons),
    }


def test_demo_volume_renders_and_presets_keep_opacity(blender):
    found = blender.run(demo_and_presets)
    assert found["error"] is None
    assert found["fields"] == {"blobs": "POINT", "radius": "CELL"}
    assert found["faces"] == 6 * 6 * 6 * 2, "a 6^3 grid split into tets: 2 triangles per boundary quad"
    magma, inverted = found["magma"], found["inverted"]
    # The ramp holds colours (opaque); the opacity is the curve's, the default (0, 0), (0.1, 0.5),
    # (0.4, 0.8), (1, 1) in straight pieces: at 1/4, 0.5 + 0.3 * 0.15 / 0.3 = 0.65; at 1/2, 0.8 +
    # 0.2 / 6 = 0.8333; at 3/4, 0.8 + 0.2 * 0.35 / 0.6 = 0.9167. Colour presets leave it alone.
    assert found["alpha_before"] == [1.0] * 5
    assert found["curve"][0] == pytest.approx([0.0, 0.65, 0.8333, 0.9167, 1.0], abs=0.005)
    assert found["curve"][1] == found["curve"][0]
    # Magma runs from near black to pale yellow; the ramp's alpha stays.
    assert magma[0][:3] == pytest.approx([0.0, 0.0, 0.0], abs=0.01)
    assert magma[-1][0] > 0.9 and magma[-1][2] > 0.4
    assert [c[3] for c in magma] == pytest.approx(found["alpha_before"], abs=0.01)
    for t, color in enumerate(inverted):
        assert color[:3] == pytest.approx(magma[4 - t][:3], abs=0.01)
        assert color[3] == pytest.approx(found["alpha_before"][t], abs=0.01)
