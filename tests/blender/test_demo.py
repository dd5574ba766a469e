"""Add > Volume Mesh, and the transfer function's presets and inversion."""

import pytest


def test_demo_volume_renders_and_presets_keep_opacity(blender):
    found = blender.run("demo_and_presets")
    assert found["error"] is None
    assert found["fields"] == {"blobs": "POINT", "radius": "CELL"}
    assert found["faces"] == 6 * 6 * 6 * 2, "a 6^3 grid split into tets: 2 triangles per boundary quad"
    magma, inverted = found["magma"], found["inverted"]
    # Magma runs from near black to pale yellow; the opacity ramp stays linear.
    assert magma[0][:3] == pytest.approx([0.0, 0.0, 0.0], abs=0.01)
    assert magma[-1][0] > 0.9 and magma[-1][2] > 0.4
    assert [c[3] for c in magma] == pytest.approx(found["alpha_before"], abs=0.01)
    for t, color in enumerate(inverted):
        assert color[:3] == pytest.approx(magma[4 - t][:3], abs=0.01)
        assert color[3] == pytest.approx(found["alpha_before"][t], abs=0.01)
