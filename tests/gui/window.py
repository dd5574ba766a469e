"""(Inside a real Blender window, imported by viewport_window.py and window_checks.py) What
the window scripts share: the 3D viewport, where the camera frame lies on screen, screenshots
taken from outside Blender's drawing (ImageMagick's `import` reads the X server), the viewport's
status text as the engine set it, and the process's threads and CPU time as the kernel counts
them (/proc), none of it the add-on's own bookkeeping."""

import os
import subprocess
import sys

import bpy
import numpy as np
from bpy_extras.view3d_utils import location_3d_to_region_2d

ADDON = "bl_ext.user_default.cellcast"
CLOCK_TICKS = os.sysconf("SC_CLK_TCK")


def view3d():
    for window in bpy.context.window_manager.windows:
        for area in window.screen.areas:
            if area.type == "VIEW_3D":
                region = next(r for r in area.regions if r.type == "WINDOW")
                return window, area, region
    raise RuntimeError("no 3D viewport")


def camera_frame():
    """(left, top, right, bottom) of the camera frame in screen pixels (top-left origin)."""
    scene = bpy.context.scene
    window, area, region = view3d()
    camera = scene.camera
    corners = [camera.matrix_world @ c for c in camera.data.view_frame(scene=scene)]
    points = [location_3d_to_region_2d(region, area.spaces.active.region_3d, c) for c in corners]
    xs, ys = [p.x + region.x for p in points], [window.height - (p.y + region.y) for p in points]
    return [min(xs), min(ys), max(xs), max(ys)], [window.width, window.height]


def region_box():
    """(left, top, width, height) of the 3D viewport's main region in screen pixels."""
    window, _area, region = view3d()
    return region.x, window.height - (region.y + region.height), region.width, region.height


def screenshot(box=None):
    """The screen (or `box` = (left, top, width, height) of it) as a (h, w, 3) uint8 array."""
    left, top, width, height = box or (0, 0, *camera_frame()[1])
    raw = subprocess.run(
        ["import", "-window", "root", "-crop", f"{width}x{height}+{left}+{top}", "-depth", "8", "rgb:-"],
        check=True,
        capture_output=True,
    ).stdout
    return np.frombuffer(raw, dtype=np.uint8).reshape(height, width, 3)


def frame_box(inset=3):
    """The camera frame (`inset` pixels in from its edge) as a screenshot box."""
    (left, top, right, bottom), _ = camera_frame()
    left, top = int(np.ceil(left)) + inset, int(np.ceil(top)) + inset
    return left, top, int(right) - inset - left, int(bottom) - inset - top


def save_png(path, box=None):
    left, top, width, height = box or (0, 0, *camera_frame()[1])
    subprocess.run(["import", "-window", "root", "-crop", f"{width}x{height}+{left}+{top}", str(path)], check=True)


def status_text():
    """The viewport's status text as the Cellcast engine last set it (engine/viewport.py's
    statuses(): update_stats has no getter), or None without an open preview."""
    module = sys.modules.get(f"{ADDON}.engine.viewport")
    texts = module.statuses() if module is not None else []
    return texts[-1] if texts else None


def process_sample():
    """(CPU seconds used so far by this Blender process, {thread id: name}) from /proc."""
    with open(f"/proc/{os.getpid()}/stat") as stat:
        fields = stat.read().rsplit(")", 1)[1].split()
    cpu = (int(fields[11]) + int(fields[12])) / CLOCK_TICKS  # utime, stime
    threads = {}
    for tid in os.listdir(f"/proc/{os.getpid()}/task"):
        try:
            with open(f"/proc/{os.getpid()}/task/{tid}/comm") as comm:
                threads[int(tid)] = comm.read().strip()
        except FileNotFoundError:  # ended meanwhile
            pass
    return cpu, threads


def addon_module(name):
    return sys.modules[f"{ADDON}.{name}"]


def thread_cpu():
    """{thread id: (name, CPU seconds)} of this process's threads, from /proc."""
    times = {}
    for tid in os.listdir(f"/proc/{os.getpid()}/task"):
        try:
            with open(f"/proc/{os.getpid()}/task/{tid}/stat") as stat:
                name, fields = stat.read().split("(", 1)[1].rsplit(")", 1)
        except FileNotFoundError:  # ended meanwhile
            continue
        fields = fields.split()
        times[int(tid)] = (name, (int(fields[11]) + int(fields[12])) / CLOCK_TICKS)
    return times


def cpu_by_thread(before, after):
    """[(CPU seconds, name, main thread?)] used between two thread_cpu() by the threads in both, most first."""
    used = [
        (cpu - before[t][1], name, t == os.getpid())
        for t, (name, cpu) in after.items()
        if t in before and cpu > before[t][1]
    ]
    return sorted(used, reverse=True)
