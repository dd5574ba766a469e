"""(Inside a real Blender window, run by viewport_window.py after the colour cases) The
manual's viewport checks 1-6 (docs/MANUAL.md), in sequence in one session, as measurements for
test_viewport_checks.py to judge: screenshots (`import`, from outside Blender's drawing), the
status text the engine set, the UI's responsiveness (how late a 10 ms bpy.app timer runs) and
the process's threads and CPU time in /proc.

Each check is a generator yielding the seconds to wait (Blender runs meanwhile); it stores what
it measured in `results[name]` and the screenshots it keeps in `shots` (saved as shots.npz).
"""

import re
import subprocess
import time
from pathlib import Path

import bpy
import numpy as np

from window import (
    ADDON,
    addon_module,
    cpu_by_thread,
    frame_box,
    process_sample,
    region_box,
    save_png,
    screenshot,
    status_text,
    thread_cpu,
    view3d,
)

# How long a screenshot stays unchanged, the status naming no step, before the preview counts
# as finished.
STABLE_S = 1.2
# The demo's resolution from check 1 on: 320,000 tetrahedra, whose full-resolution step takes
# seconds here, so that the coarse steps stay on screen long enough to be photographed (the
# default 16 renders its first steps between two screenshots).
LARGE_DEMO = 40
GIVE_UP_S = 30.0
EDIT_GIVE_UP_S = 5.0
# The mesh that fails to build, beside the check's volume file (gui_session.py writes it).
BAD_MESH = "bad_cells.vtu"


def differs(a, b, tolerance=2):
    return a.shape != b.shape or int(np.abs(a.astype(np.int16) - b).max()) > tolerance


def until_stable(box, started, stable_s=STABLE_S):
    """Screenshots of `box` until one stays for stable_s with the status text naming no step;
    [(seconds since `started`, status, shot)] of each new picture or status (the last settled)."""
    keep, last, last_change = [], None, time.monotonic()
    while True:
        shot = screenshot(box)
        now = time.monotonic()
        status = status_text()
        if last is None or differs(shot, last) or status != keep[-1][1]:
            keep.append((now - started, status, shot))
            last, last_change = shot, now
        elif now - last_change >= stable_s and "(step" not in (status or ""):
            return keep  # the full-resolution image (a coarse step may take longer than stable_s)
        assert now - started < GIVE_UP_S, "the viewport never settled"
        yield 0.0


def until_status(pattern, started):
    while not re.search(pattern, status_text() or ""):
        assert time.monotonic() - started < GIVE_UP_S, f"status {status_text()!r} never matched {pattern!r}"
        yield 0.01


def volume_object():
    return next(o for o in bpy.context.scene.objects if o.cellcast.is_volume and o.cellcast.source == "DEMO")


def docs_picture(out):
    """Rendered shading through the camera of the volume among surfaces (a floor under it, a
    smooth sphere through it), overlays off: docs/viewport_rendered.png."""
    bpy.ops.mesh.primitive_plane_add(size=6.0, location=(0.0, 0.0, -1.05))
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.45, location=(0.45, -0.45, -0.1))
    bpy.ops.object.shade_smooth()
    space = view3d()[1].spaces.active
    space.overlay.show_overlays = False
    box = frame_box(inset=0)
    yield from until_stable(box, time.monotonic())
    save_png(out / "viewport_rendered.png", box)
    space.overlay.show_overlays = True
    for name in ("Plane", "Sphere"):
        bpy.data.objects.remove(bpy.data.objects[name])


def progressive(results, shots):
    """Check 1: entering Rendered shading shows a coarse image at once, then sharper ones (the
    large demo loaded once before: loading holds Blender, as the manual says)."""
    space = view3d()[1].spaces.active
    settings = volume_object().cellcast
    settings.demo_resolution = LARGE_DEMO
    # The cell field: constant over each cell, so the cells' edges are sharp at full resolution
    # and blurred in a coarse step (the point field "blobs" is smooth: its coarse steps are within
    # 1/255 of the full one).
    smooth_field = settings.field
    settings.field = "radius"
    # The linear opacity ramp: the cells' edges then show through the whole volume (the
    # default curve's opaque low end shows a few boundary cells, whose coarse steps barely
    # differ from the full one).
    window, area, region = view3d()
    obj = volume_object()
    with bpy.context.temp_override(window=window, area=area, region=region, object=obj, active_object=obj):
        bpy.ops.cellcast.opacity_preset(preset="RAMP", level=1.0)
    box = frame_box()
    space.shading.type = "RENDERED"
    yield from until_stable(box, time.monotonic())
    space.shading.type = "SOLID"
    yield 1.0
    started = time.monotonic()
    space.shading.type = "RENDERED"
    seen = yield from until_stable(box, started)
    results["progressive"] = [(t, status) for t, status, _ in seen]
    shots["progressive"] = np.stack([shot for _, _, shot in seen])
    settings.field = smooth_field
    yield from until_stable(box, time.monotonic())


def until_previews_idle():
    """Until every live preview worker has finished (a screen unchanged for STABLE_S may be
    one held while a large mesh loads, its render still to come)."""
    started = time.monotonic()
    while any(worker.busy for worker in list(addon_module("engine.preview_worker")._live)):
        assert time.monotonic() - started < GIVE_UP_S, "the preview never finished"
        yield 0.05
    yield 1.0  # its last image drawn


IDLE_S = 4.0


def left_alone(measured):
    """IDLE_S seconds without an event, once the camera frame is still: the process's CPU
    seconds, those of each thread other than the main one (a preview worker's among them) by
    name, and whether the camera frame changed."""
    box = frame_box()
    yield from until_stable(box, time.monotonic())
    before, (cpu0, _), threads0 = screenshot(box), process_sample(), thread_cpu()
    started = time.monotonic()
    yield IDLE_S
    cpu1, _ = process_sample()
    others = {}
    for cpu, name, main in cpu_by_thread(threads0, thread_cpu()):
        if not main:
            others[name] = others.get(name, 0.0) + cpu
    measured.update(
        seconds=time.monotonic() - started,
        cpu_s=cpu1 - cpu0,
        other_threads_cpu_s=others,
        changed=differs(screenshot(box), before, tolerance=0),
    )


def idle(results):
    """Check 4: left alone, nothing changes on screen and the process uses no more CPU than
    Blender itself does idle in the same window in Solid shading, where no engine draws (the
    event loop's own wake-ups cost a few % of a core on a loaded machine, whatever the add-on)."""
    space = view3d()[1].spaces.active
    yield from until_previews_idle()
    rendered, solid = {}, {}
    yield from left_alone(rendered)
    space.shading.type = "SOLID"
    yield from left_alone(solid)
    results["idle"] = {"rendered": rendered, "solid": solid}
    space.shading.type = "RENDERED"
    yield 0.5
    yield from until_previews_idle()
    yield from until_stable(frame_box(), time.monotonic())


def edits(results):
    """Check 3: density slider steps, colour-ramp stop moves and a preset are each followed:
    seconds from the edit until the camera frame shows something new."""
    obj = volume_object()
    ramp = obj.cellcast.color_ramp
    box = frame_box()
    followed = []
    edits = [("density", lambda v=v: setattr(obj.cellcast, "density", v)) for v in (6.0, 9.0, 14.0, 20.0)]

    def move_stop(position):
        # The second of the demo's 32 stops, as a script moves it: at the density the edits
        # reach the volume is opaque where the field is low, so only the low end's colours
        # show (the last stop moved up to 0.6 changed no pixel of F12's image).
        ramp.elements[1].position = position

    edits += [("ramp stop", lambda p=p: move_stop(p)) for p in (0.5, 0.25, 0.5)]
    window, area, region = view3d()

    def preset():
        with bpy.context.temp_override(window=window, area=area, region=region, object=obj, active_object=obj):
            bpy.ops.cellcast.transfer_function_preset(preset="MAGMA")

    edits.append(("preset", preset))
    for name, edit in edits:
        before = screenshot(box)
        started = time.monotonic()
        edit()
        while not differs(screenshot(box), before) and time.monotonic() - started < EDIT_GIVE_UP_S:
            yield 0.0
        seconds = time.monotonic() - started
        followed.append((name, seconds if seconds < EDIT_GIVE_UP_S else None, status_text()))
        yield 0.15  # a user's next slider step
    yield from until_stable(box, time.monotonic())
    results["edits"] = followed


def errors(results, shots, vtu_path):
    """Check 5: a missing file, an unknown field and a mesh that fails to build clear the
    volume with the reason in the status text; fixing each brings the volume back."""
    window, area, region = view3d()
    box = frame_box()
    camera = bpy.context.scene.camera
    aim = camera.matrix_world.copy(), camera.data.copy()
    with bpy.context.temp_override(window=window, area=area, region=region):
        bpy.ops.cellcast.import_volume(filepath=vtu_path)
    # The import aims the camera at the new volume; the camera of the other checks is kept.
    camera.matrix_world, camera.data = aim
    obj = bpy.context.object
    obj.location = (0.0, 0.0, 1.2)
    obj.scale = (0.5, 0.5, 0.5)
    good_path, good_field = obj.cellcast.filepath, obj.cellcast.field
    space = area.spaces.active
    space.overlay.show_overlays = False  # the grid and the outline would show where the volume went
    # gui_session.py writes the mesh that fails to build (a cell naming a point that does not
    # exist) beside the good one.
    bad_mesh = str(Path(vtu_path).with_name(BAD_MESH))
    cases = {
        "missing_file": ("filepath", good_path.replace(".vtu", "_missing.vtu")),
        "unknown_field": ("field", "no_such_field"),
        "mesh_fails_to_build": ("filepath", bad_mesh),
    }
    results["errors"] = {}
    ((_, _, good),) = (yield from until_stable(box, time.monotonic()))[-1:]
    shots["errors_good"] = good
    for name, (prop, bad) in cases.items():
        setattr(obj.cellcast, prop, bad)
        ((_, status, broken),) = (yield from until_stable(box, time.monotonic()))[-1:]
        setattr(obj.cellcast, prop, good_path if prop == "filepath" else good_field)
        ((_, fixed_status, fixed),) = (yield from until_stable(box, time.monotonic()))[-1:]
        results["errors"][name] = {"bad": bad, "status": status, "fixed_status": fixed_status}
        shots[f"errors_{name}"] = broken
        shots[f"errors_{name}_fixed"] = fixed
    bpy.data.objects.remove(obj)
    space.overlay.show_overlays = True


def orbit_zoom(results, out):
    """Check 2: an orbit (middle-button drag) and a zoom (wheel) with xdotool in a perspective
    view: how late a 10 ms timer runs meanwhile (the UI held), how often the view changed,
    screenshots during the drag (taken by a separate process), and when it is sharp again."""
    window, area, region = view3d()
    rv3d = area.spaces.active.region_3d
    rv3d.view_perspective = "PERSP"
    box = region_box()
    yield from until_stable(box, time.monotonic())
    left, top, width, height = box
    moves = " ".join("mousemove_relative -- 12 3 sleep 0.04" for _ in range(30))
    zooms = " ".join("click 4 sleep 0.15" for _ in range(4)) + " " + " ".join("click 5 sleep 0.15" for _ in range(2))
    drag = subprocess.Popen(
        f"xdotool mousemove {left + width // 2} {top + height // 2} sleep 0.2 mousedown 2 "
        f"{moves} mouseup 2 sleep 0.2 {zooms}",
        shell=True,
    )
    crop = f"{width}x{height}+{left}+{top}"
    watcher = subprocess.Popen(
        f"for i in $(seq 10 29); do import -window root -crop {crop} -depth 8 rgb:{out}/drag_$i.rgb; sleep 0.1; done",
        shell=True,
    )
    started, ticks, views = time.monotonic(), [], set()
    distance = rv3d.view_distance
    while drag.poll() is None:
        ticks.append(time.monotonic() - started)
        views.add(tuple(round(x, 5) for row in rv3d.view_matrix for x in row))
        yield 0.01
    released = time.monotonic()
    watcher.wait()
    settled = yield from until_stable(box, released)
    gaps = np.diff(ticks)
    results["orbit_zoom"] = {
        "seconds": released - started,
        "ticks": len(ticks),
        "max_gap_s": float(gaps.max()),
        "views": len(views),
        "zoomed": rv3d.view_distance != distance,
        "sharp_after_s": settled[-1][0],
        "box": box,
    }


def render_busy_at_full_resolution():
    """Start a new render of the (large) volume and wait until its full-resolution step runs:
    the step shown is the one before the last."""
    obj = volume_object()
    obj.cellcast.density *= 1.1
    started = time.monotonic()
    yield from until_status(r"\(step (\d+)/(\d+)\)", started)
    while True:
        step = re.search(r"\(step (\d+)/(\d+)\)", status_text() or "")
        if step and int(step.group(1)) == int(step.group(2)) - 1:
            return
        assert time.monotonic() - started < GIVE_UP_S, "the full-resolution step never started"
        yield 0.01


def stop_measured(stop, sample_s=4.0):
    """[(seconds since `stop()`, CPU seconds since then, thread ids)] every 20 ms, and the
    threads running the render just before it (those not there before Rendered shading)."""
    cpu0, before_stop = process_sample()
    threads0 = thread_cpu()
    stop()
    started, samples = time.monotonic(), []
    while time.monotonic() - started < sample_s:
        cpu, threads = process_sample()
        samples.append((time.monotonic() - started, cpu - cpu0, sorted(threads)))
        yield 0.02
    return samples, before_stop, cpu_by_thread(threads0, thread_cpu())


def cancellation(results):
    """Check 6: while a large mesh renders at full resolution, leave Rendered shading, switch
    the engine, close the area, disable the add-on; each time the threads that rendered must
    end and the CPU go idle."""
    scene = bpy.context.scene
    results["cancellation"] = {}

    def stop_solid():
        view3d()[1].spaces.active.shading.type = "SOLID"

    def stop_engine():
        # Workbench, not EEVEE: EEVEE's own viewport compiles shaders on Mesa's software
        # OpenGL for many seconds, which would hide whether our threads stopped.
        scene.render.engine = "BLENDER_WORKBENCH"

    def stop_close():
        window, area, region = view3d()
        with bpy.context.temp_override(window=window, area=area, region=region):
            bpy.ops.screen.area_close()

    def stop_addon():
        bpy.ops.preferences.addon_disable(module=ADDON)

    for name, stop in (
        ("solid", stop_solid),
        ("engine", stop_engine),
        ("close_area", stop_close),
        ("disable_addon", stop_addon),
    ):
        scene.render.engine = "CELLCAST"
        try:
            space = view3d()[1].spaces.active
        except RuntimeError:  # the area was closed: the largest area becomes a 3D viewport again
            window = bpy.context.window_manager.windows[0]
            max(window.screen.areas, key=lambda a: a.width * a.height).type = "VIEW_3D"
            yield 0.5
            space = view3d()[1].spaces.active
            space.region_3d.view_perspective = "CAMERA"
        space.shading.type = "SOLID"
        yield 1.0
        _, idle_threads = process_sample()
        space.shading.type = "RENDERED"
        yield from until_stable(region_box(), time.monotonic(), stable_s=2.0)
        yield from render_busy_at_full_resolution()
        cpu_busy0, rendering = process_sample()
        yield 0.3
        cpu_busy1, _ = process_sample()
        samples, before_stop, used = yield from stop_measured(stop)
        render_threads = sorted(set(before_stop) - set(idle_threads))
        results["cancellation"][name] = {
            "cpu_by_thread": used[:5],
            "busy_cpu_per_s": (cpu_busy1 - cpu_busy0) / 0.3,
            "render_threads": render_threads,
            "thread_names": sorted({before_stop[t] for t in render_threads}),
            "samples": samples,
        }
