"""Rendering: passes in a multilayer EXR, analytic values, placement, borders, errors."""

import math

import numpy as np
import pytest

from exr_files import read_channels
from fixtures.volume_files import write_bad_cells, write_cube

OPACITY, DENSITY = 0.8, 0.5


@pytest.fixture
def cube(tmp_path):
    return write_cube(tmp_path / "cube.vtu")


def test_constant_cube_matches_beer_lambert(blender, cube, tmp_path):
    # Cube [-1, 1]^3 scaled 1.5 along the view axis: a 3 world unit chord; density is per
    # world unit, so alpha = 1 - exp(-opacity * density * 3).
    done = blender.run("render_cube", cube_path=cube, out_path=str(tmp_path / "cube"),
                       scale=[1.0, 1.0, 1.5], location=[0.0, 0.0, 0.5], opacity=OPACITY, density=DENSITY)
    channels = read_channels(done["exr"])
    layer = done["view_layer"]
    expected_names = {f"{layer}.Combined.{c}" for c in "RGBA"} | {
        f"{layer}.Depth.Z", f"{layer}.Cells.X", f"{layer}.Failed.X"}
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


@pytest.mark.parametrize("integration", ['AVERAGE', 'EXACT'])
def test_camera_clip_range_cuts_the_volume(blender, cube, tmp_path, integration):
    # The cube's top is 8 units below the camera and its chord 3: clipping at depth 9 leaves 1
    # (a constant medium: every integration rule gives the same answer).
    done = blender.run("render_cube", cube_path=cube, out_path=str(tmp_path / "clipped"),
                       scale=[1.0, 1.0, 1.5], location=[0.0, 0.0, 0.5], opacity=OPACITY, density=DENSITY,
                       clip=[0.1, 9.0], integration=integration)
    alpha = read_channels(done["exr"])[f"{done['view_layer']}.Combined.A"]
    assert np.allclose(alpha[14:34, 18:46], 1.0 - math.exp(-OPACITY * DENSITY * 1.0), atol=2e-3)


def test_passes_are_compositor_sockets(blender, cube):
    found = blender.run("compositor_sockets", cube_path=cube)
    assert "Image" in found["off"] and "Alpha" in found["off"]
    assert not {"Depth", "Cells", "Failed"} & set(found["off"])
    assert {"Image", "Alpha", "Depth", "Cells", "Failed"} <= set(found["on"])


def test_volumes_composite_front_to_back(blender, cube, tmp_path):
    done = blender.run("two_cubes", cube_path=cube, out_path=str(tmp_path / "two"), opacity=1.0, density=0.4)
    channels = read_channels(done["exr"])
    a = 1.0 - math.exp(-0.4 * 2.0)  # each cube: a 2-unit chord
    middle = (slice(14, 18), slice(14, 18))
    assert np.allclose(channels["ViewLayer.Combined.A"][middle], 1 - (1 - a) ** 2, atol=2e-3)
    # The red cube is in front: red is its whole alpha, blue is what the red one lets through.
    assert np.allclose(channels["ViewLayer.Combined.R"][middle], a, atol=2e-3)
    assert np.allclose(channels["ViewLayer.Combined.B"][middle], (1 - a) * a, atol=2e-3)


CAMERAS = {
    "perspective": dict(location=[2.0, -3.0, 1.5], rotation=[1.2, 0.0, 0.5], lens=40.0),
    "shifted_vertical_fit": dict(location=[2.0, -3.0, 1.5], rotation=[1.2, 0.0, 0.5], lens=30.0,
                                 shift=[0.1, -0.15], sensor_fit='VERTICAL'),
    "orthographic": dict(location=[1.0, -4.0, 0.5], rotation=[1.5, 0.0, 0.2], ortho_scale=5.0,
                         shift=[-0.05, 0.1]),
}


def test_view_frame_matches_blenders_projection(blender):
    cameras = [dict(ortho_scale=None, lens=35.0, shift=[0.2, -0.1]),
               dict(lens=80.0, sensor_fit='VERTICAL'),
               dict(lens=20.0, sensor_fit='HORIZONTAL', shift=[0.0, 0.3]),
               dict(ortho_scale=3.0, shift=[-0.1, 0.05])]
    for width, height in ((160, 90), (90, 160)):
        for found in blender.run("projection_frames", cameras=cameras, width=width, height=height):
            assert found["from_settings"] == pytest.approx(found["from_projection"], rel=1e-5), (width, height)


@pytest.mark.parametrize("camera", ["perspective", "orthographic"])
def test_viewport_preview_sees_what_the_camera_renders(blender, cube, tmp_path, camera):
    settings = {"perspective": dict(location=[0.5, -5.0, 1.0], rotation=[1.4, 0.0, 0.1], lens=30.0, shift=[0.1, 0.0]),
                "orthographic": dict(location=[0.5, -5.0, 1.0], rotation=[1.4, 0.0, 0.1], ortho_scale=4.0)}[camera]
    done = blender.run("viewport_preview", cube_path=cube, out_path=str(tmp_path / "f12"), camera=settings)
    rendered = read_channels(done["exr"])["ViewLayer.Combined.A"]
    assert rendered.max() > 0.3
    assert np.allclose(np.array(done["alpha"]), rendered, atol=1e-4)


@pytest.mark.parametrize("camera", sorted(CAMERAS))
def test_world_point_lands_where_blender_projects_it(blender, cube, tmp_path, camera):
    done = blender.run("world_point", cube_path=cube, out_path=str(tmp_path / camera),
                       point=[0.4, 0.3, -0.2], camera=CAMERAS[camera], width=120, height=90, percentage=50)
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


@pytest.mark.parametrize("crop", [True, False], ids=["cropped", "not_cropped"])
def test_border_renders_its_window(blender, cube, tmp_path, crop):
    done = blender.run("border", cube_path=cube, out_dir=str(tmp_path), crop=crop)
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


def test_failures_are_render_errors(blender, cube, tmp_path):
    bad_cells = write_bad_cells(tmp_path / "bad_cells.vtu")
    found = blender.run("errors", cube_path=cube, missing_path=str(tmp_path / "missing.vtu"), bad_field_path=cube,
                        bad_cells_path=bad_cells)
    assert found["ok"] is None
    assert "no camera" in found["no_camera"]
    assert "panoramic" in found["panoramic"]
    assert "missing.vtu" in found["missing_file"] and "not found" in found["missing_file"]
    assert "no_such_field" in found["unknown_field"] and "density" in found["unknown_field"]
    assert "bad_cells.vtu" in found["bad_cells"] and "cell 1 refers to vertex 9" in found["bad_cells"], found["bad_cells"]


def test_mesh_cache_rebuilds_only_for_new_data(blender, cube, tmp_path):
    found = blender.run("mesh_cache", cube_path=cube, hidden_missing_path=str(tmp_path / "never_read.vtu"))
    assert found["errors"] == [None, None, None], "the hidden object's missing file is never read"
    assert found["builds"] == {"first": 1, "camera_ramp_transform": 1, "other_field": 2}


def test_renders_reuse_the_transfer_function(blender, cube):
    # Pre-integration (the default) tabulates the transfer function inside the core's
    # object on first use; a new object per render would rebuild the table every time.
    assert blender.run("transfer_function_reuse", cube_path=cube) == {
        "moved_reuses": True, "recoloured_is_new": True, "same_ramp_again_reuses": True,
    }


def test_smoke_blender_4_2(blender42, cube, tmp_path):
    done = blender42.run("render_cube", cube_path=cube, out_path=str(tmp_path / "cube"),
                         scale=[1.0, 1.0, 1.0], location=[0.0, 0.0, 0.0], opacity=OPACITY, density=DENSITY)
    alpha = read_channels(done["exr"])["ViewLayer.Combined.A"]
    assert np.allclose(alpha[14:34, 18:46], 1.0 - math.exp(-OPACITY * DENSITY * 2.0), atol=2e-3)
