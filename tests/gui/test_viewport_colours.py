"""Rendered shading through the camera against F12, and no wire cage over the volume, in a
real Blender window: Debian's Blender 4.3.2 and 5.2.2 LTS (tools/setup_debian_blender.sh's
trixie and sid roots) under Xvfb with Mesa's software OpenGL. viewport_window.py drives the
window; this compares its screenshots with F12's PNGs.

Needs root and the roots made by tools/setup_debian_blender.sh; skipped otherwise.
"""

import json
import os
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

REPO = Path(__file__).resolve().parents[2]
CHROOT = REPO / "tools" / "debian_chroot.sh"
# {Debian suite: (its Blender, its Python's wheel tag, the X display its Xvfb gets)}
SUITES = {"trixie": ("4.3.2", "cp313", 93), "sid": ("5.2.2", "cp314", 94)}
SCREEN = (1280, 800)
CASES = [
    {"name": "standard", "view_transform": "Standard"},
    {"name": "filmic_look", "view_transform": "Filmic", "look": "Medium High Contrast"},
    {"name": "agx_punchy", "view_transform": "AgX", "look": "AgX - Punchy"},
    {"name": "orange_world", "view_transform": "AgX", "world": [0.8, 0.3, 0.05], "strength": 1.5},
    {"name": "exposure_gamma", "view_transform": "Standard", "exposure": 0.7, "gamma": 1.3},
]
# Pixels next to the camera frame's edge: its line and the passepartout.
EDGE = 3


def debian_root(suite):
    if os.geteuid() != 0:
        pytest.skip("window tests need root (chroot into the Debian root)")
    if not CHROOT.exists():
        pytest.skip("no tools/debian_chroot.sh (it comes with tools/setup_debian_blender.sh)")
    root = Path(subprocess.run([str(CHROOT), "--where", suite], capture_output=True, text=True).stdout.strip())
    if not (root / ".cellcast-packages").exists():
        pytest.skip(f"no Debian {suite} root in {root}; run tools/setup_debian_blender.sh {suite}")
    return root


@pytest.fixture(scope="module", params=sorted(SUITES), ids=lambda suite: f"blender{SUITES[suite][0]}")
def window_run(request, tmp_path_factory):
    suite = request.param
    version, python_tag, display = SUITES[suite]
    debian_root(suite)
    built = subprocess.run(["bash", str(REPO / "tools" / "build_extension.sh")], cwd=REPO, capture_output=True, text=True)
    assert built.returncode == 0, f"build_extension.sh failed:\n{built.stdout}\n{built.stderr}"
    zip_path = Path(built.stdout.strip().splitlines()[-1]).resolve()
    h5py = [n for n in zipfile.ZipFile(zip_path).namelist() if "/h5py-" in n]
    if h5py and not any(f"-{python_tag}-" in n for n in h5py):
        # Blender refuses an extension whose wheels leave out its Python.
        pytest.skip(f"the zip has no h5py wheel for Blender {version}'s Python ({python_tag})")
    out = tmp_path_factory.mktemp("window")
    work = Path(out) / "zip"
    work.mkdir()
    (work / zip_path.name).write_bytes(zip_path.read_bytes())
    script = (f"Xvfb :{display} -screen 0 {SCREEN[0]}x{SCREEN[1]}x24 >/dev/null 2>&1 & xvfb=$!; sleep 2; "
              f"timeout 300 blender -p 0 0 {SCREEN[0]} {SCREEN[1]} --factory-startup "
              f"--python {Path(__file__).parent / 'viewport_window.py'} -- "
              f"{work / zip_path.name} {out} '{json.dumps(CASES)}' > {out / 'blender.log'} 2>&1; "
              f"rc=$?; kill $xvfb; exit $rc")
    done = subprocess.run([str(CHROOT), "--bind", str(out), "--bind", str(Path(__file__).parent),
                           "--env", f"DISPLAY=:{display}", "--env", f"BLENDER_USER_RESOURCES={out / 'user'}",
                           suite, "bash", "-c", script], capture_output=True, text=True, timeout=400)
    error = out / "error.txt"
    assert not error.exists(), error.read_text()
    assert done.returncode == 0, f"Blender failed:\n{(out / 'blender.log').read_text()[-3000:]}"
    return out, json.loads((out / "frames.json").read_text())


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
    out, frames = window_run
    frame, screen = frames[case]
    assert screen == list(SCREEN)
    shot = np.asarray(Image.open(out / f"{case}.viewport.png").convert("RGB"), dtype=np.float64)
    f12 = np.asarray(Image.open(out / f"{case}.f12.png").convert("RGB"), dtype=np.float64)
    assert frame[2] - frame[0] == pytest.approx(f12.shape[1], abs=0.01), "the camera frame at 1:1 is F12's size"
    expected, ys, xs = f12_at_screen_pixels(f12, frame)
    seen = shot[ys[0]:ys[-1] + 1, xs[0]:xs[-1] + 1]
    difference = np.abs(seen - expected)[EDGE:-EDGE, EDGE:-EDGE]
    corner = f12[EDGE, EDGE]
    # The background is the World's colour through the view transform, as F12 has it (not the
    # theme's grey: 64 against F12's 36 with AgX + Punchy before).
    assert np.abs(seen[EDGE, EDGE] - corner).max() <= 2, (seen[EDGE, EDGE], corner)
    assert f12[f12.shape[0] // 2, f12.shape[1] // 2].tolist() != corner.tolist(), "the volume shows"
    assert difference.max() <= 2, f"{case}: up to {difference.max():.1f}/255 off F12"


def inside_frame(out, frames, name):
    """The screenshot `name`'s pixels inside the camera frame, EDGE pixels in from its edge."""
    (left, top, right, bottom), _ = frames[name]
    shot = np.asarray(Image.open(out / f"{name}.png").convert("RGB"), dtype=np.int64)
    return shot[int(np.ceil(top)) + EDGE:int(bottom) - EDGE, int(np.ceil(left)) + EDGE:int(right) - EDGE]


def test_rendered_shading_draws_no_cage(window_run):
    """Rendered shading draws the volume alone (Blender's black wire, theme colour (0, 0, 0),
    nowhere), its outline when selected (Blender's orange, (255, 160, 40) in the default theme);
    Solid shading still draws the wireframe. The last colour case (Standard, exposure 0.7)
    has a background of 106 and no volume pixel darker than it in every channel."""
    out, frames = window_run
    black = lambda pixels: int((pixels.max(axis=-1) < 30).sum())
    orange = lambda pixels: int(((pixels[..., 0] > 200) & (np.abs(pixels[..., 1] - 150) < 40) & (pixels[..., 2] < 90)).sum())
    rendered, selected = inside_frame(out, frames, "cage_rendered"), inside_frame(out, frames, "cage_rendered_selected")
    assert black(rendered) == 0, "no wire over the volume"
    # (A few of the volume's own pixels are orange enough too.)
    assert orange(selected) > orange(rendered) + 100, "selected: its outline"
    assert black(inside_frame(out, frames, "cage_solid")) > 100, "Solid shading: the wireframe"
