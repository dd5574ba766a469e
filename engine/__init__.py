"""Cellcast's render engine and the translation of Blender scenes into the core's inputs."""

from . import render_engine


def register():
    render_engine.register()


def unregister():
    render_engine.unregister()
