"""Cellcast's render engine: render_engine.py is Blender's entry points; final_render.py
(F12, batch) and the viewport preview (viewport.py in Blender, preview_worker.py on its
thread, viewport_draw.py drawing) both render an export.snapshot through pipeline.py,
which composites the core's results (compositing.py)."""

from . import render_engine


def register():
    render_engine.register()


def unregister():
    render_engine.unregister()
