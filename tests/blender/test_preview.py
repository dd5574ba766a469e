"""The viewport preview in Blender, headless with real bpy objects and the real core: the
scene and the view as view_update / view_draw read them (export.snapshot, export.views),
the worker they feed, the status text, the redraw timer, and the engine being freed.

Drawing needs a GPU, which background mode lacks: these tests stop at the images the
viewport would draw and at the engine's decisions (what to render, when to ask for a
redraw, when to stop). docs/MANUAL.md's "Viewport preview" check list covers the rest. The worker's
own logic, which needs no Blender, is tested in tests/test_preview_worker.py.
"""

import types

import numpy as np
import pytest

from exr_files import read_channels
from fixtures.volume_files import write_cube

CAMERAS = {
    "perspective": dict(location=[0.5, -5.0, 1.0], rotation=[1.4, 0.0, 0.1], lens=30.0, shift=[0.1, 0.0]),
    "orthographic": dict(location=[0.5, -5.0, 1.0], rotation=[1.4, 0.0, 0.1], ortho_scale=4.0),
}
# 640 x 480 of a 16^3 cube on one thread: the full step's render lasts long enough (most of
# a second) to be caught in flight.
FINE_CAMERA = dict(location=[0.3, -4.5, 1.2], rotation=[1.35, 0.0, 0.05], lens=35.0)


@pytest.fixture
def cube(tmp_path):
    return write_cube(tmp_path / "cube.vtu")


@pytest.fixture
def fine_cube(tmp_path):
    return write_cube(tmp_path / "fine_cube.vtu", n=16)


def finished(events):
    return [(e["width"], e["height"]) for e in events if e["kind"] == "finished"]


def watched_render(watch):
    """(In Blender) The core's render_scene for PreviewWorker(render_scene=...), calling
    watch((w, h)) at each of the core's progress calls (on the worker's thread, the core
    mid-render)."""
    import cellcast_core

    def render_scene(volumes, camera, progress, **options):
        def watched(fraction):
            watch(camera.size)
            return progress(fraction)

        return cellcast_core.render_scene(volumes, camera, progress=watched, **options)

    return render_scene


def preview_progressive(cube_path, out_path, camera):
    """(In Blender) One preview request: its steps, coarse first, the last one equal to F12's
    image; then redraws and re-renders when nothing (or only something unseen) changed."""
    import bpy
    from scene_helpers import (
        addon_module,
        camera_viewport_view,
        mesh_builds,
        preview_events,
        preview_scene,
        scene_snapshot,
        write_multilayer_exr,
    )

    width, height = 96, 72
    scene, camera_object, obj = preview_scene(cube_path, width, height, camera)
    found = {"exr": write_multilayer_exr(scene, out_path)}
    shown_at_final_step = []

    def watch(size):
        if size == (width, height) and not shown_at_final_step:
            image = worker.image()
            shown_at_final_step.append(image and [image.width, image.height, image.step])

    module = addon_module("engine.preview_worker")
    worker = module.PreviewWorker(render_scene=watched_render(watch))
    found["scene_alone_submits"] = worker.set_snapshot(scene_snapshot())
    found["view_submits"] = worker.set_view(camera_viewport_view(camera_object, width, height))
    found["idle"] = worker.wait_idle(60)
    found["events"] = preview_events(worker)
    found["shown_at_final_step"] = list(shown_at_final_step)
    image = worker.image()
    found["final"] = {
        "size": [image.width, image.height],
        "step": image.step,
        "steps": image.steps,
        "alpha": image.rgba[..., 3].tolist(),
    }
    found["redraw_polls"] = [worker.poll_redraw(), worker.poll_redraw()]
    found["builds_first"] = mesh_builds()
    counts = (worker.requests, worker.renders)
    # Nothing changed: Blender calls view_update and view_draw again (another editor redrew).
    again = [worker.set_snapshot(scene_snapshot()), worker.set_view(camera_viewport_view(camera_object, width, height))]
    # Only what the preview does not see changed: another object added, moved and selected.
    empty = bpy.data.objects.new("Empty", None)
    scene.collection.objects.link(empty)
    empty.location = (3.0, 0.0, 0.0)
    empty.select_set(True)
    again.append(worker.set_snapshot(scene_snapshot()))
    found["unchanged_submits"] = again
    found["unchanged_counts"] = [[worker.requests, worker.renders], list(counts)]
    found["unchanged_redraw"] = worker.poll_redraw()
    found["unchanged_image"] = worker.image().serial == image.serial
    # Moving the camera and editing the ramp re-render with the same mesh.
    camera_object.location.x += 0.3
    obj.cellcast.color_ramp.elements[0].color = (1.0, 0.2, 0.2, 0.9)
    found["moved_submits"] = [
        worker.set_snapshot(scene_snapshot()),
        worker.set_view(camera_viewport_view(camera_object, width, height)),
    ]
    worker.wait_idle(60)
    found["builds_after_view_and_ramp"] = mesh_builds()
    found["after_move_image"] = [worker.image().request, worker.image().final]
    found["closed"] = worker.close()
    found["threads_left"] = len(module.preview_threads())
    return found


@pytest.mark.parametrize("camera", sorted(CAMERAS))
def test_coarse_image_first_then_full_resolution(blender, cube, tmp_path, camera):
    found = blender.run(preview_progressive, cube_path=cube, out_path=str(tmp_path / "f12"), camera=CAMERAS[camera])
    assert found["scene_alone_submits"] is False, "no view yet: nothing to render"
    assert found["view_submits"] is True and found["idle"]
    assert finished(found["events"]) == [(12, 9), (24, 18), (48, 36), (96, 72)]
    assert all(e["kind"] == "finished" for e in found["events"])
    # While the full step renders, the viewport already has the 1/2 step to draw.
    assert found["shown_at_final_step"] == [[48, 36, 2]]
    final = found["final"]
    assert final["size"] == [96, 72] and final["step"] == 3 and final["steps"] == 4
    rendered = read_channels(found["exr"])["ViewLayer.Combined.A"]
    assert rendered.max() > 0.3
    assert np.allclose(np.array(final["alpha"]), rendered, atol=1e-4), "the full step is F12's image"


def test_nothing_changed_renders_and_redraws_nothing(blender, cube, tmp_path):
    found = blender.run(
        preview_progressive, cube_path=cube, out_path=str(tmp_path / "f12"), camera=CAMERAS["perspective"]
    )
    assert found["redraw_polls"] == [True, False], "one redraw per new image"
    assert found["unchanged_submits"] == [False, False, False]
    now, before = found["unchanged_counts"]
    assert now == before, "no request and no core render"
    assert found["unchanged_redraw"] is False and found["unchanged_image"] is True
    # view_update sees the ramp edit, view_draw the camera move: a request each, the second
    # superseding the first.
    assert found["moved_submits"] == [True, True]
    # Two meshes before: F12 read the cube's file culled to its camera (absolute density and a
    # manual range need nothing of the whole file), a mesh never shared as the whole one (the
    # read drops the points no kept cell uses), and the preview built the whole mesh.
    assert found["builds_after_view_and_ramp"] == found["builds_first"] == 2
    assert found["after_move_image"] == [3, True]
    assert found["closed"] is True and found["threads_left"] == 0


def preview_cancel(cube_path, changes):
    """(In Blender) For each change: a request held in its full-resolution core render (inside
    the core's progress callback) while the change is made; the core must return cancelled
    and the new request run to its end. The mesh is rebuilt for a new field only."""
    import threading

    from scene_helpers import (
        addon_module,
        camera_viewport_view,
        mesh_builds,
        preview_events,
        preview_scene,
        scene_snapshot,
    )

    width, height = 640, 480
    scene, camera_object, obj = preview_scene(cube_path, width, height, FINE_CAMERA)
    scene.render.threads_mode, scene.render.threads = "FIXED", 1  # the full step lasts as long on any machine
    module = addon_module("engine.preview_worker")
    found = {}
    for change in changes:
        in_flight, proceed = threading.Event(), threading.Event()

        def hold(size, in_flight=in_flight, proceed=proceed):
            if size == (width, height) and not in_flight.is_set():
                in_flight.set()
                proceed.wait(30)

        worker = module.PreviewWorker(render_scene=watched_render(hold))
        worker.set_snapshot(scene_snapshot())
        worker.set_view(camera_viewport_view(camera_object, width, height))
        held = in_flight.wait(60)
        builds_before = mesh_builds()
        # Make the change and tell the worker what view_update / view_draw would.
        if change == "camera":
            camera_object.location.x += 0.2
        elif change == "ramp":
            obj.cellcast.color_ramp.elements[0].color = (0.2, 0.4, 1.0, 0.7)
        elif change == "density":
            obj.cellcast.density *= 1.5
        elif change == "field":  # the cube's other field (its default, radius, varies; density is constant)
            obj.cellcast.field = "density"
        else:
            raise ValueError(change)
        submitted = [
            worker.set_snapshot(scene_snapshot()),
            worker.set_view(camera_viewport_view(camera_object, width, height)),
        ]
        proceed.set()
        idle = worker.wait_idle(120)
        found[change] = {
            "held": held,
            "idle": idle,
            "submitted": submitted,
            "builds": [builds_before, mesh_builds()],
            "first": preview_events(worker, 1),
            "second": preview_events(worker, 2),
            "requests": worker.requests,
            "error": worker.error,
            "image": [worker.image().request, worker.image().final],
            "closed": worker.close(),
        }
    found["threads_left"] = len(module.preview_threads())
    return found


CHANGES = ["camera", "ramp", "density", "field"]


def test_a_change_cancels_the_render_in_flight_and_restarts(blender, fine_cube):
    found = blender.run(preview_cancel, cube_path=fine_cube, changes=CHANGES)
    for change in CHANGES:
        done = found[change]
        assert done["held"] and done["idle"], change
        assert done["error"] is None, (change, done["error"])
        # view_update sees the scene changes, view_draw the camera move.
        assert done["submitted"] == ([False, True] if change == "camera" else [True, False]), change
        assert done["requests"] == 2, change
        first, second = done["first"], done["second"]
        assert finished(first) == [(80, 60), (160, 120), (320, 240)], (change, first)
        cancelled = [e for e in first if e["kind"] == "cancelled"]
        assert len(cancelled) == 1 and [cancelled[0][k] for k in ("step", "width", "height")] == [3, 640, 480], (
            change,
            first,
        )
        assert cancelled[0]["stats"] == {"cancelled": True}, "the core itself stopped (stats['cancelled'])"
        assert finished(second)[-1] == (640, 480) and all(e["kind"] == "finished" for e in second), (change, second)
        assert done["image"] == [2, True], change
        assert done["closed"], change
        before, after = done["builds"]
        assert after == before + (1 if change == "field" else 0), (change, done["builds"])
    assert found["threads_left"] == 0


def recording_engine(engine_class):
    """(In Blender) A stand-in for the RenderEngine Blender makes for a viewport (Python cannot
    make one): Blender's side of it recorded (tag_redraw, update_stats, and drawing, which
    needs a GPU), with `engine_class`'s public free_viewport_preview and __del__, so that
    dropping it frees its ViewportSession as dropping the real one does."""

    class RecordingEngine:
        free_viewport_preview = engine_class.free_viewport_preview
        __del__ = engine_class.__del__

        def __init__(self):
            self.viewport = None
            self.redraws, self.stats, self.drawn = 0, [], []

        def tag_redraw(self):
            self.redraws += 1

        def update_stats(self, stats, info):
            self.stats.append(info)

        def draw_preview_image(self, cache, scene, width, height, image):
            self.drawn.append([image.serial, image.width, image.height])

    return RecordingEngine()


def preview_engine_lifecycle(cube_path):
    """(In Blender) A ViewportSession driven as the engine's view_update / view_draw drive it:
    the redraw timer, no redraw or upload when nothing changed, the status text, an error and
    the recovery; freeing the engine (the viewport closed, the engine switched) or disabling
    the add-on with a render in flight stops the worker."""
    import gc
    import threading
    import weakref

    import addon_utils
    import bpy
    from scene_helpers import ADDON, addon_module, camera_region_3d, camera_viewport_view, preview_scene, scene_snapshot

    width, height = 640, 480
    scene, camera_object, obj = preview_scene(cube_path, width, height, FINE_CAMERA)
    scene.render.threads_mode, scene.render.threads = "FIXED", 1  # the full step lasts as long on any machine
    module = addon_module("engine.preview_worker")
    viewport_draw = addon_module("engine.viewport_draw")
    in_flight, watching = threading.Event(), []

    def watch(size):
        if watching and size == (width, height):
            in_flight.set()

    def context():
        return types.SimpleNamespace(
            region=types.SimpleNamespace(width=width, height=height),
            region_data=camera_region_3d(camera_object, width, height),
        )

    def depsgraph():
        return bpy.context.evaluated_depsgraph_get()

    found = {}
    engine = recording_engine(addon_module("engine.render_engine").CellcastRenderEngine)
    engine.viewport = session = addon_module("engine.viewport").ViewportSession(
        engine, module.PreviewWorker(render_scene=watched_render(watch))
    )
    worker = session.worker
    session.update_scene(engine, depsgraph())  # view_update
    session.draw(engine, context(), depsgraph())  # view_draw
    tick = session.redraw_timer.tick
    found["timer_registered"] = bpy.app.timers.is_registered(tick)
    found["idle"] = worker.wait_idle(60)
    # Timers do not run in background mode: tick as Blender's event loop would.
    found["ticks"] = [tick(), engine.redraws, tick(), engine.redraws]
    session.draw(engine, context(), depsgraph())
    session.draw(engine, context(), depsgraph())  # nothing changed
    session.update_scene(engine, depsgraph())
    found["drawn"] = list(engine.drawn)
    found["requests"] = worker.requests
    found["stats"] = list(engine.stats)
    # The texture of an image already uploaded is reused without touching gpu.
    cache = viewport_draw.DrawCache()
    cache.texture, cache.serial = "texture", worker.image().serial
    found["texture_reused"] = [cache.texture_for(worker.image()) == "texture", cache.uploads]
    # An error (the field is gone) takes the image down and says why.
    obj.cellcast.field = "no_such_field"
    session.update_scene(engine, depsgraph())
    found["error"] = [worker.error, worker.image() is None, engine.stats[-1]]
    obj.cellcast.field = "density"
    session.update_scene(engine, depsgraph())
    worker.wait_idle(60)
    found["recovered"] = [worker.error, worker.image() is not None]

    # Free the engine while a full-resolution render runs.
    watching.append(True)
    camera_object.location.x += 0.2
    worker.seconds_per_pixel = None  # all four steps again
    session.draw(engine, context(), depsgraph())
    found["in_flight"] = in_flight.wait(60)
    thread = worker.thread
    request = worker.requests
    engine_ref = weakref.ref(engine)
    del engine, session, worker
    gc.collect()
    found["engine_gone"] = engine_ref() is None
    found["worker_alive"] = thread.is_alive()
    found["timer_after_free"] = bpy.app.timers.is_registered(tick)
    found["tick_after_free"] = tick()
    found["threads_left"] = len(module.preview_threads())

    # Disabling the add-on closes a preview whose engine is still alive.
    in_flight.clear()
    orphan = module.PreviewWorker(render_scene=watched_render(lambda size: in_flight.set()))
    orphan.seconds_per_pixel = 1.0  # estimate: so slow that the first step is already 1/32
    orphan.first_step_budget_s = 1e9  # ... then so fast that it is full resolution at once
    orphan.set_snapshot(scene_snapshot())
    orphan.set_view(camera_viewport_view(camera_object, width, height))
    found["orphan_in_flight"] = in_flight.wait(60)
    orphan_thread = orphan.thread
    addon_utils.disable(ADDON, default_set=True)
    found["orphan_closed"] = [orphan.closed, orphan_thread.is_alive()]
    found["threads_after_disable"] = len([t for t in threading.enumerate() if t.name == "cellcast-preview"])
    found["freed_request"] = request
    return found


def test_freeing_the_engine_stops_the_worker(blender, fine_cube):
    found = blender.run(preview_engine_lifecycle, cube_path=fine_cube)
    assert found["timer_registered"] and found["idle"]
    # The timer asks for one redraw for the finished image, then unregisters (returns None).
    assert found["ticks"] == [None, 1, None, 1]
    drawn = found["drawn"]
    # The first view_draw had nothing finished to draw; the next two draw the same image.
    assert len(drawn) == 2 and drawn[0] == drawn[1] and drawn[0][1:] == [640, 480]
    assert found["requests"] == 1, "redrawing and an unchanged scene start nothing"
    assert found["stats"][-1] == "Cellcast | 640 x 480"
    assert found["texture_reused"] == [True, 0]
    error, image_gone, status = found["error"]
    assert "no_such_field" in error and image_gone and status.startswith("Cellcast: ") and "no_such_field" in status
    assert found["recovered"] == [None, True]
    assert found["in_flight"] and found["engine_gone"]
    assert found["worker_alive"] is False, "freeing the engine joined its worker"
    assert found["timer_after_free"] is False and found["tick_after_free"] is None
    assert found["threads_left"] == 0
    assert found["orphan_in_flight"] and found["orphan_closed"] == [True, False]
    assert found["threads_after_disable"] == 0


def preview_orthographic_viewport(cube_path):
    """(In Blender) An orthographic viewport (not a camera) sees on both sides of its view
    point: its window matrix puts the near plane behind it. A cube centred 3 units behind the
    view point, inside the clip range [-10, 10], must show; one outside it must not."""
    from mathutils import Matrix
    from scene_helpers import addon_module, constant_transfer_function, empty_scene, import_volume, scene_snapshot

    empty_scene(8, 8)
    obj = import_volume(cube_path)
    constant_transfer_function(obj, 1.0, 0.6)
    left, right, bottom, top, near, far = -2.0, 2.0, -1.5, 1.5, -10.0, 10.0
    window = Matrix(
        (
            (2 / (right - left), 0, 0, -(right + left) / (right - left)),
            (0, 2 / (top - bottom), 0, -(top + bottom) / (top - bottom)),
            (0, 0, -2 / (far - near), -(far + near) / (far - near)),
            (0, 0, 0, 1),
        )
    )
    region_3d = types.SimpleNamespace(view_matrix=Matrix.Identity(4), window_matrix=window, is_perspective=False)
    found = {}
    for name, z in (("behind", 3.0), ("beyond_near", 12.0)):
        obj.location = (0.0, 0.0, z)  # the view looks down -Z from the origin
        worker = addon_module("engine.preview_worker").PreviewWorker()
        worker.set_snapshot(scene_snapshot())
        worker.set_view(addon_module("export.views").viewport_view(region_3d, 40, 30))
        worker.wait_idle(60)
        alpha = worker.image().rgba[..., 3]
        found[name] = {"max_alpha": float(alpha.max()), "centre": float(alpha[15, 20]), "error": worker.error}
        worker.close()
    return found


def test_orthographic_viewport_sees_behind_its_view_point(blender, cube):
    found = blender.run(preview_orthographic_viewport, cube_path=cube)
    # The 2-unit chord of the cube at density 0.6.
    assert found["behind"]["error"] is None
    assert found["behind"]["centre"] == pytest.approx(1 - np.exp(-0.6 * 2.0), abs=2e-3)
    assert found["beyond_near"]["max_alpha"] == 0.0


def preview_over_world(cube_path, out_path, color, strength, exact_colour_maps):
    """(In Blender) The preview worker's final image of a camera view with the film not
    transparent, in a World whose Background node is `color` x `strength`, and F12's render;
    with `exact_colour_maps`, under Filmic + Medium High Contrast with Exact Colour Maps."""
    from scene_helpers import (
        addon_module,
        camera_viewport_view,
        preview_scene,
        scene_snapshot,
        world_background,
        write_multilayer_exr,
    )

    width, height = 48, 36
    scene, camera_object, obj = preview_scene(cube_path, width, height, CAMERAS["perspective"])
    scene.render.film_transparent = False
    world_background(scene, color, strength)
    if exact_colour_maps:
        scene.view_settings.view_transform, scene.view_settings.look = "Filmic", "Medium High Contrast"
        scene.cellcast.exact_colour_maps = True
    exr = write_multilayer_exr(scene, out_path)
    worker = addon_module("engine.preview_worker").PreviewWorker()
    snapshot = scene_snapshot()
    worker.set_snapshot(snapshot)
    worker.set_view(camera_viewport_view(camera_object, width, height))
    idle = worker.wait_idle(60)
    image = worker.image()
    worker.close()
    compensated = snapshot.colour_inverse is not None
    return {"exr": exr, "idle": idle, "final": image.final, "rgba": image.rgba.tolist(), "compensated": compensated}


@pytest.mark.parametrize("exact_colour_maps", [False, True], ids=["view", "exact"])
def test_preview_shows_the_worlds_colour_as_f12_does(blender, cube, tmp_path, exact_colour_maps):
    """What the viewport draws (opaque: Blender's view transform then applies to it as to F12's
    image; checked in a real window by tests/gui/test_viewport_colours.py), with Exact Colour
    Maps too: the volume's colours through the view transform's inverse as F12's, the World's
    colour (a surface's, for the view transform) left as it is."""
    color, strength = [0.8, 0.3, 0.05], 1.5
    found = blender.run(
        preview_over_world,
        cube_path=cube,
        out_path=str(tmp_path / "f12"),
        color=color,
        strength=strength,
        exact_colour_maps=exact_colour_maps,
    )
    assert found["idle"] and found["final"] and found["compensated"] == exact_colour_maps
    rgba = np.array(found["rgba"])
    channels = read_channels(found["exr"])
    rendered = np.stack([channels[f"ViewLayer.Combined.{c}"] for c in "RGBA"], axis=-1)
    assert np.all(rgba[..., 3] == 1.0), "opaque film: the viewport's image is opaque, as F12's"
    # A corner misses the cube: the World's colour times its strength, (1.2, 0.45, 0.075).
    assert np.allclose(rgba[0, 0, :3], np.array(color) * strength, atol=1e-6)
    assert rgba[..., :3].std(axis=(0, 1)).max() > 0.05, "the volume shows over it"
    assert np.allclose(rgba, rendered, atol=1e-4), "the viewport's pixels are F12's"


def volume_display(resolution):
    """(In Blender) How Blender draws a new demo volume's boundary mesh in the viewport, and
    the edges of the wireframe the add-on draws for it in Solid shading."""
    import bpy
    from scene_helpers import addon_module, empty_scene

    empty_scene(32, 24)
    bpy.ops.cellcast.add_demo_volume(resolution=resolution)
    obj = bpy.context.object
    edges = addon_module("volume_object.wireframe").feature_edges(obj.data)
    corners = {tuple(round(c, 6) for c in obj.data.vertices[i].co) for edge in edges for i in edge}
    return {
        "display_type": obj.display_type,
        "object_alpha": obj.color[3],
        "material_alphas": [m.diffuse_color[3] for m in obj.data.materials],
        "faces": len(obj.data.polygons),
        "edges": len(edges),
        "corners": len(corners),
    }


def test_volume_draws_no_cage_in_rendered_shading(blender):
    """Display type Solid with clear viewport colours: in Rendered shading Blender draws only
    the selection outline (display type Wire drew a black cage there, checked in a window by
    tests/gui/test_viewport_colours.py); the add-on's Solid wireframe keeps a cube's 12 edges,
    not the edges between its coplanar boundary triangles."""
    found = blender.run(volume_display, resolution=4)
    assert found["display_type"] == "SOLID"
    assert found["object_alpha"] == 0.0 and found["material_alphas"] == [0.0]
    # 4 x 4 hexahedra a side, each side's squares split into triangles: 6 * 16 * 2 faces.
    assert found["faces"] == 6 * 16 * 2
    assert found["edges"] == 12 * 4, "a cube's 12 edges, each split at the 4 grid steps"
    assert found["corners"] == 8 + 12 * 3


def preview_among_surfaces(cube_path):
    """(In Blender) A cube volume before an emitting backdrop and beside a lit box, in an orange
    World, seen through the camera by a ViewportSession: what it hands the engine to draw under
    the image (the surfaces' colours, the background), the image, and F12's Combined pass."""
    import bpy
    from scene_helpers import addon_module, camera_region_3d, preview_scene, world_background

    width, height = 48, 36
    scene, camera_object, obj = preview_scene(cube_path, width, height, CAMERAS["perspective"])
    scene.render.film_transparent = False
    world_background(scene, [0.8, 0.3, 0.05], 1.5)
    glow, paint = bpy.data.materials.new("Glow"), bpy.data.materials.new("Paint")
    if bpy.app.version < (5, 0, 0):
        glow.use_nodes = paint.use_nodes = True  # 5.0+: a material always uses its nodes
    nodes = glow.node_tree.nodes
    nodes.remove(nodes["Principled BSDF"])
    emission = nodes.new("ShaderNodeEmission")
    emission.inputs["Color"].default_value = (0.2, 0.4, 0.6, 1.0)
    emission.inputs["Strength"].default_value = 2.0
    glow.node_tree.links.new(emission.outputs["Emission"], nodes["Material Output"].inputs["Surface"])
    paint.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = (0.1, 0.7, 0.2, 1.0)
    # The backdrop: a plane facing the camera (its -Y) 3 units behind the cube's centre; the box
    # off to the side.
    bpy.ops.mesh.primitive_plane_add(size=30.0, location=(0.0, 3.0, 0.0), rotation=(np.pi / 2, 0.0, 0.0))
    bpy.context.object.data.materials.append(glow)
    bpy.ops.mesh.primitive_cube_add(size=0.5, location=(-1.8, 0.0, 0.0))
    bpy.context.object.data.materials.append(paint)
    depsgraph = bpy.context.evaluated_depsgraph_get()

    class Engine(recording_engine(addon_module("engine.render_engine").CellcastRenderEngine).__class__):
        def draw_preview_surfaces(self, cache, surfaces, background, region_3d):
            shading = surfaces.shading
            drawn = addon_module("engine.viewport_draw").corner_attributes(surfaces)
            self.under = {
                "colors": np.unique(shading.colors, axis=0).tolist(),
                "triangles": len(surfaces.triangles),
                "normals": np.unique(np.round(shading.normals.reshape(-1, 3), 6), axis=0).tolist(),
                "background": background,
                # What reaches the GPU: each triangle's three corners of its own.
                "corners_ok": bool(
                    np.array_equal(drawn["pos"], surfaces.points[surfaces.triangles].reshape(-1, 3).astype(np.float32))
                    and np.array_equal(drawn["nor"], shading.normals.reshape(-1, 3))
                    and np.array_equal(drawn["color"], np.repeat(shading.colors, 3, axis=0))
                ),
            }

    engine = Engine()
    session = addon_module("engine.viewport").ViewportSession(engine)
    engine.viewport = session
    region = types.SimpleNamespace(width=width, height=height)
    context = types.SimpleNamespace(
        region=region, region_data=camera_region_3d(camera_object, width, height), scene=scene
    )
    session.update_scene(engine, depsgraph)
    session.draw(engine, context, depsgraph)
    idle = session.worker.wait_idle(60)
    session.draw(engine, context, depsgraph)
    image = session.worker.image()
    session.free()
    f12 = addon_module("export.snapshot").snapshot_scene(bpy.context.evaluated_depsgraph_get())
    return {
        "idle": idle,
        "final": image.final,
        "under": engine.under,
        "rgba": image.rgba.tolist(),
        "f12_background": list(f12.background),
    }


def test_surfaces_are_drawn_under_the_preview(blender, cube):
    """The surfaces that stop the rays are drawn in the Cellcast view (never an unexplained
    hole): the session hands the engine every surface triangle with its material's colour
    (emitting: Color x Strength, unlit; otherwise the Base Color, lit) and the World's colour, and the image to lay over them is the volume alone,
    premultiplied (alpha 0 where a ray meets no volume), F12's background left as it was."""
    found = blender.run(preview_among_surfaces, cube_path=cube)
    assert found["idle"] and found["final"]
    under = found["under"]
    assert under["triangles"] == 2 + 12  # the plane's two triangles, the box's twelve
    assert np.allclose(under["colors"], [[0.1, 0.7, 0.2, 1.0], [0.4, 0.8, 1.2, 0.0]], atol=1e-6), under["colors"]
    assert under["background"] == pytest.approx([1.2, 0.45, 0.075], abs=1e-6)
    # Flat faces: the plane's normal turned by its rotation (+Z to -Y: towards the camera),
    # the box's six axes.
    axes = [[-1, 0, 0], [0, -1, 0], [0, 0, -1], [0, 0, 1], [0, 1, 0], [1, 0, 0]]
    assert np.allclose(under["normals"], axes, atol=1e-6), under["normals"]
    assert under["corners_ok"]
    rgba = np.array(found["rgba"])
    assert rgba[0, 0].tolist() == [0.0, 0.0, 0.0, 0.0], "a ray that meets no volume: nothing"
    assert rgba[..., 3].max() > 0.5, "the volume shows"
    assert found["f12_background"] == pytest.approx([1.2, 0.45, 0.075], abs=1e-6), "F12 keeps its background"
