"""Cellcast's settings (properties.py) and panels (panels.py)."""

from . import panels, properties


def register():
    properties.register()
    panels.register()


def unregister():
    panels.unregister()
    properties.unregister()
