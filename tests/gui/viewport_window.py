"""(In a real Blender window, run by tests/gui/conftest.py) The demo volume in Rendered
shading through the camera, for each colour management case: a screenshot of the screen
(ImageMagick's `import`, from outside Blender's drawing) and F12's image of the same scene
at the same resolution, with where the camera frame lies in the screenshot.

Usage: blender -p 0 0 W H --factory-startup --python viewport_window.py -- ZIP OUT_DIR CASES_JSON VTU ONE_LINE GO ROBUST
Then, with overlays on, Rendered shading with the volume not selected and selected, and Solid
shading: cage_rendered.png, cage_rendered_selected.png, cage_solid.png.
Then Composite over Surfaces (Cycles) with emitting surfaces behind and in front of the volume:
surfaces.viewport.png and surfaces.f12.png.
Then window_checks.py's checks 1-6 (VTU: a volume file for the error check): checks.json,
shots.npz; with ONE_LINE 1 (gui_session.py's ONE_LINE) also check 5 and viewport_rendered.png.
GO: a file whose existence check 1 waits for ("-": none); ROBUST: the file written when check 6
starts (gui_session.Session).
Writes OUT_DIR/<case>.viewport.png, <case>.f12.png, frames.json, then quits; on any error
OUT_DIR/error.txt and quits.
"""

import json
import subprocess
import sys
import time
import traceback
from pathlib import Path

import bpy
import numpy as np

sys.path.insert(0, str(Path(__file__).parent))  # window.py and window_checks.py beside this script
import window_checks  # noqa: E402
from window import ADDON, addon_module, camera_frame, view3d  # noqa: E402

zip_path, out_dir, cases_json, vtu_path, one_line, go, robust = sys.argv[sys.argv.index("--") + 1 :]
OUT = Path(out_dir)
CASES = json.loads(cases_json)
# The render's size: the camera frame in the viewport at 1:1 zoom.
WIDTH, HEIGHT = 360, 270
RESULTS = {}  # window_checks.py's measurements


def setup():
    subprocess.run(["xdotool", "key", "Escape"], check=True)  # the splash screen
    bpy.ops.extensions.package_install_files(filepath=zip_path, repo="user_default", enable_on_install=True)
    assert ADDON in bpy.context.preferences.addons, "the extension did not enable"
    scene = bpy.context.scene
    for obj in list(scene.objects):
        if obj.type != "CAMERA":
            bpy.data.objects.remove(obj)
    scene.render.engine = "CELLCAST"
    scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = WIDTH, HEIGHT, 100
    # Dither adds up to about 1/255 of noise to F12's PNG; off, so that what is compared is colour.
    scene.render.dither_intensity = 0.0
    camera = scene.camera
    camera.location, camera.rotation_euler = (3.2, -3.6, 2.4), (1.1, 0.0, 0.72)
    bpy.ops.cellcast.add_demo_volume()
    bpy.context.object.cellcast.show_legend = False  # the viewport draws no legend (yet)


def show_camera_view():
    window, area, region = view3d()
    space = area.spaces.active
    space.shading.type = "RENDERED"
    space.overlay.show_overlays = False
    space.show_gizmo = False
    space.show_region_toolbar = space.show_region_header = space.show_region_ui = False
    rv3d = space.region_3d
    rv3d.view_perspective = "CAMERA"
    with bpy.context.temp_override(window=window, area=area, region=region):
        bpy.ops.view3d.zoom_camera_1_to_1()
    rv3d.view_camera_offset = (0.0, 0.0)


def apply_case(case):
    scene = bpy.context.scene
    view = scene.view_settings
    view.view_transform = case["view_transform"]
    view.look = case.get("look", "None")
    view.exposure = case.get("exposure", 0.0)
    view.gamma = case.get("gamma", 1.0)
    scene.render.film_transparent = case.get("film_transparent", False)
    world = scene.world
    background = next(n for n in world.node_tree.nodes if n.type == "BACKGROUND")
    background.inputs["Color"].default_value = (*case.get("world", (0.050876, 0.050876, 0.050876)), 1.0)
    background.inputs["Strength"].default_value = case.get("strength", 1.0)


# The composite preview's surfaces: emitting, so that Cycles' F12 shows each in its colour
# exactly (no light, no noise) and the viewport draws them so too: a backdrop behind the volume
# (seen through it) and a ball between the camera and the volume (hiding part of it).
BACKDROP = (0.10, 0.30, 0.60)
BALL = (0.80, 0.45, 0.05)


def emitting(name, color):
    material = bpy.data.materials.new(name)
    if bpy.app.version < (5, 0, 0):
        material.use_nodes = True  # 5.0+: a material always uses its nodes
    nodes = material.node_tree.nodes
    nodes.remove(nodes["Principled BSDF"])
    emission = nodes.new("ShaderNodeEmission")
    emission.inputs["Color"].default_value = (*color, 1.0)
    material.node_tree.links.new(emission.outputs["Emission"], nodes["Material Output"].inputs["Surface"])
    return material


def composite_preview(frames):
    """Composite over Surfaces (Cycles) with a backdrop behind the volume and a ball in front:
    the Rendered viewport (surfaces.viewport.png) and F12's composite (surfaces.f12.png)."""
    from mathutils import Vector

    apply_case(CASES[0])
    scene = bpy.context.scene
    space = view3d()[1].spaces.active
    space.shading.type = "RENDERED"
    overlays, space.overlay.show_overlays = space.overlay.show_overlays, False
    active = bpy.context.view_layer.objects.active
    to_camera = scene.camera.location.normalized()
    bpy.ops.mesh.primitive_plane_add(size=12.0, location=-1.6 * to_camera)
    backdrop = bpy.context.object
    backdrop.rotation_euler = to_camera.to_track_quat("Z", "Y").to_euler()
    backdrop.data.materials.append(emitting("Backdrop", BACKDROP))
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.35, location=2.0 * to_camera + Vector((0.35, 0.3, 0.25)))
    ball = bpy.context.object
    ball.data.materials.append(emitting("Ball", BALL))
    bpy.ops.object.shade_smooth()
    bpy.ops.cellcast.composite_surfaces(engine="CYCLES")
    started = time.monotonic()
    yield 0.5
    while not preview_final():
        assert time.monotonic() - started < 60, "surfaces: the preview never finished"
        yield 0.2
    yield 1.0
    subprocess.run(["import", "-window", "root", str(OUT / "surfaces.viewport.png")], check=True)
    frames["surfaces"] = camera_frame()
    bpy.ops.render.render()
    bpy.data.images["Render Result"].save_render(str(OUT / "surfaces.f12.png"))
    bpy.ops.cellcast.composite_surfaces_remove()
    for obj in (backdrop, ball):
        bpy.data.objects.remove(obj)
    bpy.context.view_layer.objects.active = active
    space.overlay.show_overlays = overlays
    yield 0.5


def preview_final():
    """True once every live preview has drawn its full-resolution image and is idle."""
    workers = list(addon_module("engine.preview_worker")._live)
    return bool(workers) and all(not w.busy and w.image() is not None and w.image().final for w in workers)


def steps():
    setup()
    yield 1.0
    show_camera_view()
    yield 1.0
    frames = {}
    for case in CASES:
        apply_case(case)
        started = time.monotonic()
        yield 0.5  # the depsgraph update reaches the engine, a new request starts
        while not preview_final():
            assert time.monotonic() - started < 60, f"{case['name']}: the preview never finished"
            yield 0.2
        yield 1.0  # the final image is drawn
        shot = OUT / f"{case['name']}.viewport.png"
        subprocess.run(["import", "-window", "root", str(shot)], check=True)
        frames[case["name"]] = camera_frame()
        bpy.ops.render.render()
        bpy.data.images["Render Result"].save_render(str(OUT / f"{case['name']}.f12.png"))
    # The cage: with overlays on, Rendered shading with the volume not selected, then selected
    # (its outline), then Solid shading (its wireframe).
    space = view3d()[1].spaces.active
    space.overlay.show_overlays = True
    space.overlay.show_cursor = False  # the 3D cursor's black and white ring sits on the volume
    volume = next(o for o in bpy.context.scene.objects if o.cellcast.is_volume)
    for name, shading, selected in (
        ("rendered", "RENDERED", False),
        ("rendered_selected", "RENDERED", True),
        ("solid", "SOLID", False),
    ):
        space.shading.type = shading
        volume.select_set(selected)
        started = time.monotonic()
        yield 0.5
        while shading == "RENDERED" and not preview_final():
            assert time.monotonic() - started < 60, f"{name}: the preview never finished"
            yield 0.2
        yield 1.0
        subprocess.run(["import", "-window", "root", str(OUT / f"cage_{name}.png")], check=True)
        frames[f"cage_{name}"] = camera_frame()
    yield from composite_preview(frames)
    (OUT / "frames.json").write_text(json.dumps(frames))
    # The manual's checks 1-6, in the state the cage left (overlays on, Solid shading), with
    # the first colour case's colour management (the last one's exposure washes the picture out).
    apply_case(CASES[0])
    results, shots = RESULTS, {}
    # Checks 1-5 measure the UI's timing: not while another session runs beside this one.
    while go != "-" and not Path(go).exists():
        yield 0.2
    yield from window_checks.progressive(results, shots)
    yield from window_checks.idle(results)
    if one_line == "1":
        yield from window_checks.docs_picture(OUT)
    yield from window_checks.edits(results)
    if one_line == "1":
        yield from window_checks.errors(results, shots, vtu_path)
    yield from window_checks.orbit_zoom(results, OUT)
    Path(robust).touch()  # the next session may start (gui_session.Session)
    yield from window_checks.cancellation(results)
    (OUT / "checks.json").write_text(json.dumps(results))
    np.savez_compressed(OUT / "shots.npz", **shots)


def run(generator=steps()):
    try:
        delay = next(generator)
    except StopIteration:
        bpy.ops.wm.quit_blender()
        return None
    except Exception:
        (OUT / "error.txt").write_text(traceback.format_exc())
        (OUT / "checks.json").write_text(json.dumps(RESULTS))  # what was measured up to the error
        bpy.ops.wm.quit_blender()
        return None
    return delay


bpy.app.timers.register(run, first_interval=2.0, persistent=True)
