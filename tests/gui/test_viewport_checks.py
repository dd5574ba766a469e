"""The manual's viewport checks 1-6 (docs/MANUAL.md; and 8: Debian's 4.3.2 stands in for 4.2 LTS) in a real
Blender window, judged from what window_checks.py measured in the session of conftest.py:
screenshots, the status text, the UI's responsiveness and /proc's threads and CPU time."""

import re

import numpy as np
import pytest

from gui_session import ONE_LINE, SUITES


def shots(out):
    return np.load(out / "shots.npz")


def distance(a, b):
    return float(np.abs(a.astype(np.float64) - b).mean())


def test_progressive_steps_sharpen(window_run):
    """Check 1: Rendered shading shows a coarse image soon, then sharper ones, the status text
    naming each step; each picture is nearer the final one than the one before."""
    out, _, checks = window_run
    seen, pictures = checks["progressive"], shots(out)["progressive"]
    steps = [s for _, s in seen if s and re.search(r"\(step \d+/\d+\)", s)]
    assert steps, f"no coarse step seen: {seen}"
    assert not re.search(r"\(step", seen[-1][1] or ""), f"the last picture is the full one: {seen[-1]}"
    first_volume = next(t for t, s in seen if s and s.startswith("Cellcast |"))
    assert first_volume < 2.0, f"the first image after {first_volume:.2f} s"
    final = pictures[-1]
    # [0] is Solid shading's picture; a step's picture may equal the one before where the
    # volume is smooth (upscaled with linear filtering), so "sharper" is "not further".
    nearer = [distance(p, final) for p in pictures[1:]]
    assert all(a >= b for a, b in zip(nearer, nearer[1:])), f"each step sharper: {nearer}"
    first = next(i for i, (_, s) in enumerate(seen) if s and "(step" in s)
    step, last = map(int, re.search(r"\(step (\d+)/(\d+)\)", seen[first][1]).groups())
    coarse = pictures[first].astype(np.int16)
    off = int((np.abs(coarse - final).max(axis=-1) > 8).sum())
    # Step k of n renders at 2^(k - n) of the resolution: an eighth or a quarter blurs the cells'
    # edges over many pixels; the half of the last step before the full one (seen first when the
    # earlier ones came and went between two screenshots) only along them.
    least = 100 if step < last - 1 else 0
    assert off > least, (
        f"step {step}/{last}, the first seen, is visibly coarser: {off} pixels more than 8/255 off the final image"
    )


def test_orbit_and_zoom_stay_responsive(window_run):
    """Check 2: during an xdotool orbit and zoom the UI is never held long, the view follows,
    every screenshot shows the volume (the last image stays until the new one), and it is sharp
    again soon after."""
    out, _, checks = window_run
    measured = checks["orbit_zoom"]
    assert measured["max_gap_s"] < 0.6, measured
    assert measured["views"] >= 8 and measured["zoomed"], measured
    assert measured["sharp_after_s"] < 5.0, measured
    left, top, width, height = measured["box"]
    for path in sorted(out.glob("drag_*.rgb")):
        shot = np.fromfile(path, dtype=np.uint8).reshape(height, width, 3).astype(np.int16)
        # The volume's colours against the World's grey: pixels far from grey.
        assert (np.ptp(shot, axis=-1) > 40).sum() > 500, f"{path.name}: no volume on screen"


def test_edits_are_followed(window_run):
    """Check 3: each density step, each move of a colour-ramp stop and the preset show within
    a second. (A stop moved by a script is followed as the widget's drag is: the expected
    failure recorded before moved the last of the demo's 32 stops, which changes no pixel.)"""
    _, _, checks = window_run
    assert [name for name, _, _ in checks["edits"]].count("ramp stop") == 3
    for name, seconds, status in checks["edits"]:
        assert seconds is not None and seconds < 1.0, (name, seconds, status)


def test_idle_when_nothing_changes(window_run):
    """Check 4: four seconds alone in Rendered shading: the screen unchanged, no thread but the
    main one working, and the process within 1.5 % of a core of Blender's own idle in the same
    window in Solid shading (measured just after; the failure this replaced: 3.0 % of a core
    on a loaded CI machine, all of it Blender's event loop)."""
    _, _, checks = window_run
    rendered, solid = checks["idle"]["rendered"], checks["idle"]["solid"]
    assert not rendered["changed"], rendered
    assert not solid["changed"], solid  # Blender's own drawing (Workbench's anti-aliasing) is over
    # jemalloc's background thread (Debian's 4.3.2) hands pages freed by the preview's last step
    # back to the system seconds later: Blender's allocator, not a thread of the add-on.
    working = {name: cpu for name, cpu in rendered["other_threads_cpu_s"].items() if name != "jemalloc_bg_thd"}
    assert sum(working.values()) <= 0.02, checks["idle"]
    assert rendered["cpu_s"] <= solid["cpu_s"] + 0.015 * rendered["seconds"], checks["idle"]
    assert rendered["cpu_s"] / rendered["seconds"] < 0.10, checks["idle"]


# On one Debian Blender: what it checks is the add-on's own Python (gui_session.py's ONE_LINE).
@pytest.mark.parametrize("window_run", [ONE_LINE], indirect=True, ids=lambda suite: f"blender{SUITES[suite][0]}")
def test_errors_shown_and_cleared(window_run):
    """Check 5: a missing file, an unknown field and a mesh that fails to build: the status
    says why (naming the file or the field; the bad cell and the point it names), the volume
    is gone (the camera frame one flat colour); fixed, it is back."""
    out, _, checks = window_run
    pictures = shots(out)
    good = pictures["errors_good"]
    assert sorted(checks["errors"]) == ["mesh_fails_to_build", "missing_file", "unknown_field"]
    assert re.search(r"cell 1 refers to vertex 9", checks["errors"]["mesh_fails_to_build"]["status"])
    for name, measured in checks["errors"].items():
        assert measured["status"].startswith("Cellcast: ") and measured["bad"].split("/")[-1] in measured["status"], (
            measured
        )
        broken = pictures[f"errors_{name}"].astype(np.int16)
        assert np.ptp(broken.reshape(-1, 3), axis=0).max() <= 2, f"{name}: the volume still shows"
        assert np.ptp(good.reshape(-1, 3), axis=0).max() > 40, "the volume showed before"
        assert np.abs(pictures[f"errors_{name}_fixed"].astype(np.int16) - good).max() <= 2, (
            f"{name}: not back as before"
        )
        assert measured["fixed_status"].startswith("Cellcast | "), measured


@pytest.mark.parametrize("stop", ["solid", "engine", "close_area", "disable_addon"])
def test_stopping_ends_the_render_threads(window_run, stop):
    """Check 6: while the large demo (320,000 tetrahedra) renders its full-resolution step (the CPU
    busy), leaving Rendered shading, switching the engine (to Workbench), closing the area or
    disabling the add-on ends the threads that rendered (gone at the first look in /proc, right
    after the change) and the process goes idle (under 15 % of a core over the last half second
    of the 4 s watched)."""
    _, _, checks = window_run
    measured = checks["cancellation"][stop]
    assert measured["busy_cpu_per_s"] > 0.2, "it was rendering"
    assert measured["render_threads"], "threads rendered"
    samples = measured["samples"]
    assert not set(measured["render_threads"]) & set(samples[0][2]), "the render threads ended"
    if stop == "disable_addon":
        # Rendered shading then falls back to Blender's default engine, EEVEE, whose drawing on
        # Mesa's software OpenGL (its llvmpipe threads) keeps the CPU busy for seconds: measured
        # in cpu_by_thread, not ours to judge.
        return
    t1, cpu1, _ = samples[-1]
    t0, cpu0, _ = next(s for s in samples if s[0] >= t1 - 0.5)
    assert (cpu1 - cpu0) / (t1 - t0) < 0.15, f"still {(cpu1 - cpu0) / (t1 - t0):.2f} of a core at {t1:.1f} s"


# Debian's Blender 5.2.2 package lacks python3-cattrs, which its own bundled Extensions add-on
# (bl_pkg) imports at start: Blender's traceback, before our add-on is installed.
DEBIAN_BL_PKG = re.compile(
    r"Traceback \(most recent call last\):\n(?:  .*\n)*?ModuleNotFoundError: No module named 'cattrs'\n"
    r"Exception in module register\(\): /usr/share/blender/scripts/addons_core/bl_pkg/__init__.py\n"
)


def test_no_traceback_in_blenders_output(window_run):
    """No traceback or error on Blender's output through the whole session (checks 1-7)."""
    out, _, _ = window_run
    log = DEBIAN_BL_PKG.sub("", (out / "blender.log").read_text())
    assert "Traceback" not in log and "Error" not in log, log[-3000:]
