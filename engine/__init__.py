"""Cellcast's render engine: render_engine.py is Blender's entry points; final_render.py
(F12, batch) and the viewport preview (viewport.py in Blender, preview_worker.py on its
thread, viewport_draw.py drawing) both render an export.snapshot through pipeline.py,
which turns the core's result into passes (compositing.py).

The modules are imported when Blender registers the add-on, not with this package: the
bpy-free ones (pipeline, preview_worker, compositing) are tested outside Blender.
"""


def register():
    from . import render_engine

    render_engine.register()


def unregister():
    from . import render_engine

    render_engine.unregister()
