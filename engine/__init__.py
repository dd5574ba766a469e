"""Cellcast's render engine: render_engine.py is Blender's entry points; final_render.py
(F12, batch) and the viewport preview (viewport.py in Blender, preview_worker.py on its
thread, viewport_draw.py drawing) both render an export.snapshot through pipeline.py,
which turns the core's result into passes (compositing.py).

The modules are imported when Blender registers the add-on, not with this package: the
bpy-free ones (pipeline, preview_worker, compositing) are tested outside Blender.
"""


def register():
    import bpy

    from . import render_engine, viewport

    render_engine.register()
    viewport.watch_ramps()
    bpy.app.handlers.load_post.append(viewport.watch_ramps_after_load)


def unregister():
    import bpy

    from . import render_engine, viewport

    if viewport.watch_ramps_after_load in bpy.app.handlers.load_post:
        bpy.app.handlers.load_post.remove(viewport.watch_ramps_after_load)
    viewport.unwatch_ramps()
    render_engine.unregister()
