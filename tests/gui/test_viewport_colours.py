"""Rendered shading through the camera against F12, and no wire cage over the volume, in a
real Blender window: Debian's Blender 4.3.2 and 5.2.2 LTS (tools/setup_debian_blender.sh's
trixie and sid roots) under Xvfb with Mesa's software OpenGL. viewport_window.py drives the
window (one session per version, conftest.py); this compares its screenshots with F12's PNGs.

Needs root and the roots made by tools/setup_debian_blender.sh; skipped otherwise.
"""

import numpy as np
import pytest
from PIL import Image

from gui_session import CASES, SCREEN

# Pixels next to the camera frame's edge: its line and the passepartout.
EDGE = 3


def f12_at_screen_pixels(f12, frame):
    """F12's image sampled (bilinear) at the centres of the screen pixels inside `frame`
    (left, top in screen pixels, fractional at 1:1 zoom: Blender centres the camera frame,
    so it may start half a pixel into a screen pixel), and those pixels' (rows, columns)."""
    left, top = frame[0], frame[1]
    height, width = f12.shape[:2]
    # F12's pixel k has its centre at screen coordinate left + k + 0.5, a screen pixel x at x + 0.5.
    xs = np.arange(int(np.ceil(left)), int(np.floor(left + width - 1)) + 1)
    ys = np.arange(int(np.ceil(top)), int(np.floor(top + height - 1)) + 1)
    u, v = xs - left, ys - top
    u0, v0 = np.floor(u).astype(int), np.floor(v).astype(int)
    fu, fv = (u - u0)[None, :, None], (v - v0)[:, None, None]
    u1, v1 = np.minimum(u0 + 1, width - 1), np.minimum(v0 + 1, height - 1)
    rows = f12[v0] * (1 - fv) + f12[v1] * fv
    top_row = rows[:, u0] * (1 - fu) + rows[:, u1] * fu
    return top_row, ys, xs


@pytest.mark.parametrize("case", [c["name"] for c in CASES])
def test_camera_view_matches_f12(window_run, case):
    out, frames, _ = window_run
    frame, screen = frames[case]
    assert screen == list(SCREEN)
    shot = np.asarray(Image.open(out / f"{case}.viewport.png").convert("RGB"), dtype=np.float64)
    f12 = np.asarray(Image.open(out / f"{case}.f12.png").convert("RGB"), dtype=np.float64)
    assert frame[2] - frame[0] == pytest.approx(f12.shape[1], abs=0.01), "the camera frame at 1:1 is F12's size"
    expected, ys, xs = f12_at_screen_pixels(f12, frame)
    seen = shot[ys[0] : ys[-1] + 1, xs[0] : xs[-1] + 1]
    difference = np.abs(seen - expected)[EDGE:-EDGE, EDGE:-EDGE]
    corner = f12[EDGE, EDGE]
    # The background is the World's colour through the view transform, as F12 has it (not the
    # theme's grey: 64 against F12's 36 with AgX + Punchy before).
    assert np.abs(seen[EDGE, EDGE] - corner).max() <= 2, (seen[EDGE, EDGE], corner)
    assert f12[f12.shape[0] // 2, f12.shape[1] // 2].tolist() != corner.tolist(), "the volume shows"
    assert difference.max() <= 2, f"{case}: up to {difference.max():.1f}/255 off F12"


def test_composite_preview_shows_the_surfaces(window_run):
    """With Composite over Surfaces (Cycles), Rendered shading shows the surfaces under the
    volume as F12's composite has them: a backdrop behind the volume seen through it, a ball
    in front hiding part of it. Every pixel away from an edge (where F12's 3 x 3 neighbours
    differ by more than 3/255: edges are anti-aliased in Cycles, not in the preview) within
    4/255 of F12, those of the ball and of the backdrop through the volume among them."""
    out, frames, _ = window_run
    frame, _ = frames["surfaces"]
    shot = np.asarray(Image.open(out / "surfaces.viewport.png").convert("RGB"), dtype=np.float64)
    f12 = np.asarray(Image.open(out / "surfaces.f12.png").convert("RGB"), dtype=np.float64)
    expected, ys, xs = f12_at_screen_pixels(f12, frame)
    seen = shot[ys[0] : ys[-1] + 1, xs[0] : xs[-1] + 1]
    height, width = expected.shape[:2]
    neighbours = np.stack(
        [expected[1 + dy : height - 1 + dy, 1 + dx : width - 1 + dx] for dy in (-1, 0, 1) for dx in (-1, 0, 1)]
    )
    flat = np.zeros((height, width), dtype=bool)
    flat[1:-1, 1:-1] = np.ptp(neighbours, axis=0).max(axis=-1) <= 3
    flat[: EDGE + 1], flat[-EDGE - 1 :], flat[:, : EDGE + 1], flat[:, -EDGE - 1 :] = False, False, False, False
    difference = np.abs(seen - expected).max(axis=-1)
    # sRGB of the emitted colours through Standard (viewport_window.py's BALL and BACKDROP).
    ball = (np.abs(expected - [231, 179, 63]).max(axis=-1) <= 4) & flat
    backdrop = (np.abs(expected - [89, 149, 203]).max(axis=-1) <= 4) & flat
    volume = flat & ~ball & ~backdrop
    assert ball.sum() > 300, "the ball shows in F12"
    assert backdrop.sum() > 300, "the backdrop shows in F12 around the volume"
    assert volume.sum() > 3000, "the volume shows over the backdrop in F12"
    assert flat.mean() > 0.8, "most of the frame is away from edges"
    assert difference[ball].max() <= 4, f"the ball in front: up to {difference[ball].max():.0f}/255 off F12"
    assert difference[volume].max() <= 4, (
        f"the volume over the backdrop: up to {difference[volume].max():.0f}/255 off F12"
    )
    assert difference[flat].max() <= 4, f"up to {difference[flat].max():.0f}/255 off F12 away from edges"


def inside_frame(out, frames, name):
    """The screenshot `name`'s pixels inside the camera frame, EDGE pixels in from its edge."""
    (left, top, right, bottom), _ = frames[name]
    shot = np.asarray(Image.open(out / f"{name}.png").convert("RGB"), dtype=np.int64)
    return shot[int(np.ceil(top)) + EDGE : int(bottom) - EDGE, int(np.ceil(left)) + EDGE : int(right) - EDGE]


def test_rendered_shading_draws_no_cage(window_run):
    """Rendered shading draws the volume alone (Blender's black wire, theme colour (0, 0, 0),
    nowhere), its outline when selected (Blender's orange, (255, 160, 40) in the default theme);
    Solid shading still draws the wireframe. The last colour case (Standard, exposure 0.7)
    has a background of 106 and no volume pixel darker than it in every channel."""
    out, frames, _ = window_run
    black = lambda pixels: int((pixels.max(axis=-1) < 30).sum())
    orange = lambda pixels: int(
        ((pixels[..., 0] > 200) & (np.abs(pixels[..., 1] - 150) < 40) & (pixels[..., 2] < 90)).sum()
    )
    rendered, selected = inside_frame(out, frames, "cage_rendered"), inside_frame(out, frames, "cage_rendered_selected")
    assert black(rendered) == 0, "no wire over the volume"
    # (A few of the volume's own pixels are orange enough too.)
    assert orange(selected) > orange(rendered) + 100, "selected: its outline"
    assert black(inside_frame(out, frames, "cage_solid")) > 100, "Solid shading: the wireframe"
