"""The colour legend in the viewport's Rendered shading: F12's legend, laid out in the camera
frame in camera view (as F12 lays it out in its image), in the whole viewport otherwise."""

import types

import numpy as np
from test_preview import FINE_CAMERA, recording_engine

from fixtures.volume_files import write_cube


def viewport_legends(cube_path):
    """(In Blender) A 640 x 480 render seen in an 800 x 480 viewport through the camera, and in
    a user view: what the session hands the engine to draw (the legends' titles, the frame they
    lie in) and where legend_placement puts them; and F12's Legend pass at 800 x 600, the camera
    frame's size in that viewport."""
    import bpy
    from scene_helpers import add_camera, addon_module, camera_region_3d, empty_scene, import_volume

    scene = empty_scene(640, 480)
    camera_object = add_camera(scene, **FINE_CAMERA)
    obj = import_volume(cube_path, legend=True)
    width, height = 800, 480
    depsgraph = bpy.context.evaluated_depsgraph_get()
    region = types.SimpleNamespace(width=width, height=height)
    through_camera = camera_region_3d(camera_object, width, height)
    # What a viewport in camera view has besides (Blender's camera view matrices are the camera's).
    through_camera.view_perspective = "CAMERA"
    through_camera.perspective_matrix = through_camera.window_matrix @ through_camera.view_matrix
    user_view = types.SimpleNamespace(**{**vars(through_camera), "view_perspective": "PERSP"})

    engine = recording_engine(addon_module("engine.render_engine").CellcastRenderEngine)
    engine.legends_drawn = []
    engine.draw_preview_legends = lambda cache, scene, legends, frame: engine.legends_drawn.append(
        ([item.title for item in legends], list(frame))
    )
    session = addon_module("engine.viewport").ViewportSession(engine)
    engine.viewport = session
    session.update_scene(engine, depsgraph)
    found = {}
    for name, region_3d in (("camera", through_camera), ("user", user_view)):
        context = types.SimpleNamespace(region=region, region_data=region_3d, scene=scene)
        session.draw(engine, context, depsgraph)
        session.worker.wait_idle(60)
        session.draw(engine, context, depsgraph)
        found[name] = engine.legends_drawn[-1]
    placement = addon_module("engine.viewport_draw").legend_placement
    pixels, rect = placement(session.legends, tuple(found["camera"][1]))
    found["rect"], found["placed_shape"] = list(rect), list(pixels.shape)
    found["placed"] = pixels[::-1].tolist()  # rows from the top, as F12's passes
    obj.cellcast.show_legend = False
    session.update_scene(engine, bpy.context.evaluated_depsgraph_get())
    found["off"] = list(session.legends)
    session.free()
    # F12 at the camera frame's size in the viewport.
    scene.render.resolution_x, scene.render.resolution_y = 800, 600
    obj.cellcast.show_legend = True
    snapshot = addon_module("export.snapshot").snapshot_scene(bpy.context.evaluated_depsgraph_get())
    layer = addon_module("legend.bar").legend_layer([v.legend for v in snapshot.volumes], 800, 600)
    found["f12_layer_at"] = [list(map(int, a)) for a in (layer[..., 3] > 0).nonzero()]
    found["f12"] = layer.tolist()
    return found


def test_the_viewport_draws_f12_s_legend_in_the_camera_frame(blender, tmp_path):
    found = blender.run(viewport_legends, cube_path=write_cube(tmp_path / "cube.vtu"))
    # The 4:3 camera frame, fitted to the viewport's width (sensor fit Auto), is 800 x 600,
    # centred: from 60 below the viewport's bottom to 60 above its top.
    assert found["camera"] == [["radius"], [0, -60, 800, 600]]
    assert found["user"] == [["radius"], [0, 0, 800, 480]]
    # Placed in that frame as F12 places it in an 800 x 600 image: bottom right, a margin of
    # 2% of 600 = 12 pixels, the same pixels.
    rows, cols = found["f12_layer_at"]
    top, bottom, left, right = min(rows), max(rows) + 1, min(cols), max(cols) + 1
    x, y, w, h = found["rect"]
    assert (right, bottom) == (800 - 12, 600 - 12)
    assert (x, y + h, w, h) == (left, -60 + 600 - top, right - left, bottom - top)
    assert np.array_equal(np.array(found["placed"]), np.array(found["f12"])[top:bottom, left:right])
    assert found["off"] == [], "Legend off: none drawn"
