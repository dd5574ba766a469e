"""A volume's colour map on a logarithmic scale: every decade of the field gets its share of
the ramp, the automatic range spans the positive values, and a range or field a logarithm
cannot map is refused with a message naming the object."""

import numpy as np

from exr_files import read_channels
from fixtures.volume_files import grid_hexes, grid_points, meshio

N = 8  # hexahedra along each side of [-1, 1]^3
SIZE = 32
OPACITY, DENSITY = 0.6, 0.5


def decades_field(x):
    """1 at x = -1 to 100 at x = 1: two decades across the cube."""
    return 10.0 ** (x + 1.0)


def write_decades_cube(path):
    points = grid_points(N)
    meshio.write(
        str(path),
        meshio.Mesh(
            points,
            [("hexahedron", grid_hexes(N))],
            point_data={"rho": decades_field(points[:, 0]), "negative": -np.ones(len(points))},
        ),
    )
    return str(path)


def log_renders(path, out_dir):
    """(In Blender) The cube seen down -Z, its ramp black to white at one opacity, rendered
    on the logarithmic scale with the automatic range, on the linear scale, and the errors of
    a manual range from 0 and of a field with no positive value."""
    import bpy
    from scene_helpers import (
        add_camera,
        empty_scene,
        import_volume,
        ramp_alpha_only,
        render_error,
        write_multilayer_exr,
    )

    scene = empty_scene(SIZE, SIZE)
    add_camera(scene, location=(0.0, 0.0, 10.0), ortho_scale=2.0)
    obj = import_volume(path)
    settings = obj.cellcast
    ramp = settings.color_ramp
    ramp_alpha_only(settings)
    while len(ramp.elements) > 2:
        ramp.elements.remove(ramp.elements[-1])
    for element, (position, value) in zip(ramp.elements, ((0.0, 0.0), (1.0, 1.0))):
        element.position, element.color = position, (value, value, value, OPACITY)
    settings.density_mode, settings.density = "ABSOLUTE", DENSITY
    found = {"default": settings.scale}
    settings.scale = "LOG"
    found["log"] = write_multilayer_exr(scene, f"{out_dir}/log")
    settings.scale = "LINEAR"
    found["linear"] = write_multilayer_exr(scene, f"{out_dir}/linear")
    # The opacity curve's presets, by the menu's operator (the ramp's alpha OPACITY stays).
    settings.scale = "LOG"
    bpy.ops.cellcast.opacity_preset(preset="TENT", value=10.0, width=0.25, level=1.0)
    found["tent"] = write_multilayer_exr(scene, f"{out_dir}/tent")
    settings.scale = "LINEAR"
    bpy.ops.cellcast.opacity_preset(preset="STEP", value=10.0, level=0.5)
    found["step"] = write_multilayer_exr(scene, f"{out_dir}/step")
    settings.scale = "LOG"
    settings.use_auto_range = False
    settings.range_min, settings.range_max = 0.0, 100.0
    found["zero_minimum"] = render_error(scene)
    settings.use_auto_range = True
    settings.field = "negative"
    found["no_positive"] = render_error(scene)
    return found


def test_a_logarithmic_scale_gives_each_decade_its_share_of_the_ramp(blender, tmp_path):
    found = blender.run(log_renders, path=write_decades_cube(tmp_path / "decades.vtu"), out_dir=str(tmp_path))
    assert found["default"] == "LINEAR"
    # Down the cube, the field is constant along each ray: the grid's linear interpolation of
    # 10^(x + 1) at the ray's x. The emitted grey is where that lies on the ramp: log10(s) / 2
    # on the logarithmic scale over the automatic range [1, 100], (s - 1) / 99 on the linear.
    x = -1.0 + (np.arange(SIZE) + 0.5) * 2.0 / SIZE
    lattice = np.linspace(-1.0, 1.0, N + 1)
    s = np.interp(x, lattice, decades_field(lattice))
    alpha = 1.0 - np.exp(-OPACITY * DENSITY * 2.0)
    for name, grey in (("log", np.log10(s) / 2.0), ("linear", (s - 1.0) / 99.0)):
        channels = read_channels(found[name])
        red, a = channels["ViewLayer.Combined.R"], channels["ViewLayer.Combined.A"]
        assert np.allclose(a, alpha, atol=1e-4), name
        assert np.allclose(red, grey[None, :] * alpha, atol=2e-3), (name, np.abs(red - grey * alpha).max())
    # The tent at 10 (ramp position 1/2 on the logarithmic scale over [1, 100]), half-width a
    # quarter of the range: opacity OPACITY * max(0, 1 - |t - 1/2| / (1/4)) at t = log10(s) / 2;
    # the step at 10 on the linear scale (position 9/99), to 0.5: OPACITY * 0.5 above, 0 below.
    # Both through a chord of 2 at DENSITY: alpha = 1 - exp(-opacity * DENSITY * 2). Blender's
    # curve and the render's table are both sampled 256 times over the ramp, so next to a
    # corner the opacity is up to half a sample's rise off (tent: 4 / 256 / 2 = 0.008).
    t_log, t_linear = np.log10(s) / 2.0, (s - 1.0) / 99.0
    for name, t, opacity, corners in (
        ("tent", t_log, OPACITY * np.maximum(0.0, 1.0 - np.abs(t_log - 0.5) / 0.25), (0.25, 0.5, 0.75)),
        ("step", t_linear, OPACITY * 0.5 * (t_linear >= 9.0 / 99.0), (9.0 / 99.0,)),
    ):
        a = read_channels(found[name])["ViewLayer.Combined.A"]
        expected = 1.0 - np.exp(-opacity * DENSITY * 2.0)
        away = np.min([np.abs(t - c) for c in corners], axis=0) > 2.0 / 255.0
        assert away.sum() >= SIZE // 2, name
        assert np.allclose(a[:, away], expected[None, away], atol=1e-3), (name, np.abs(a - expected)[:, away].max())
        # next to a corner: within the sample's rise (the tent), between the step's two levels
        near = (0.01, 0.01) if name == "tent" else (expected.max() + 1e-3, expected.max() + 1e-3)
        assert np.all((a >= expected - near[0]) & (a <= expected + near[1])), name
    assert "logarithmic scale needs a positive Minimum, got 0" in found["zero_minimum"]
    assert "'decades'" in found["zero_minimum"]
    assert "field 'negative' has no positive value" in found["no_positive"]
