"""Cellcast's settings (properties), panels and transfer function presets."""

from . import panels, properties


def register():
    properties.register()
    panels.register()


def unregister():
    panels.unregister()
    properties.unregister()
