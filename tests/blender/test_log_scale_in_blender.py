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
    meshio.write(str(path), meshio.Mesh(points, [("hexahedron", grid_hexes(N))], point_data={
        "rho": decades_field(points[:, 0]), "negative": -np.ones(len(points))}))
    return str(path)


def log_renders(path, out_dir):
    """(In Blender) The cube seen down -Z, its ramp black to white at one opacity, rendered
    on the logarithmic scale with the automatic range, on the linear scale, and the errors of
    a manual range from 0 and of a field with no positive value."""
    from scene_helpers import add_camera, empty_scene, import_volume, render_error, write_multilayer_exr

    scene = empty_scene(SIZE, SIZE)
    add_camera(scene, location=(0.0, 0.0, 10.0), ortho_scale=2.0)
    obj = import_volume(path)
    settings = obj.cellcast
    ramp = settings.color_ramp
    while len(ramp.elements) > 2:
        ramp.elements.remove(ramp.elements[-1])
    for element, (position, value) in zip(ramp.elements, ((0.0, 0.0), (1.0, 1.0))):
        element.position, element.color = position, (value, value, value, OPACITY)
    settings.density_mode, settings.density = 'ABSOLUTE', DENSITY
    found = {"default": settings.scale}
    settings.scale = 'LOG'
    found["log"] = write_multilayer_exr(scene, f"{out_dir}/log")
    settings.scale = 'LINEAR'
    found["linear"] = write_multilayer_exr(scene, f"{out_dir}/linear")
    settings.scale = 'LOG'
    settings.use_auto_range = False
    settings.range_min, settings.range_max = 0.0, 100.0
    found["zero_minimum"] = render_error(scene)
    settings.use_auto_range = True
    settings.field = "negative"
    found["no_positive"] = render_error(scene)
    return found


def test_a_logarithmic_scale_gives_each_decade_its_share_of_the_ramp(blender, tmp_path):
    found = blender.run(log_renders, path=write_decades_cube(tmp_path / "decades.vtu"), out_dir=str(tmp_path))
    assert found["default"] == 'LINEAR'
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
    assert "logarithmic scale needs a positive Minimum, got 0" in found["zero_minimum"]
    assert "'decades'" in found["zero_minimum"]
    assert "field 'negative' has no positive value" in found["no_positive"]
