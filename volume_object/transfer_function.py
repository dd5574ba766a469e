"""The transfer function's colour ramp and the edits the presets make to it.

A ColorRamp cannot be a property of its own, so each volume's ramp lives in a
ShaderNodeValToRGB node of a node group that only hosts it. The group has a fake user, or
saving the .blend would drop it, and the .blend stores it with the object's settings.
"""

import bpy

from . import colormaps

RAMP_NODE_NAME = "Transfer Function"


def new_transfer_function(name, preset="VIRIDIS"):
    """A node group hosting a colour ramp with `preset` colours and a linear opacity ramp."""
    group = bpy.data.node_groups.new(name, "ShaderNodeTree")
    group.use_fake_user = True
    node = group.nodes.new("ShaderNodeValToRGB")
    node.name = RAMP_NODE_NAME
    ramp = node.color_ramp
    ramp.color_mode = 'RGB'
    ramp.interpolation = 'LINEAR'
    ramp.elements[0].color = (0.0, 0.0, 0.0, 0.0)
    ramp.elements[1].color = (1.0, 1.0, 1.0, 1.0)
    apply_preset(ramp, preset)
    return group


def ramp_node(group):
    """The node hosting the ramp in `group`, or None when the group is missing or was edited away."""
    return group.nodes.get(RAMP_NODE_NAME) if group is not None else None


def color_ramp_of(group):
    node = ramp_node(group)
    return node.color_ramp if node is not None else None


def _set_elements(ramp, elements):
    """Replace the ramp's elements by [(position, (r, g, b, a))]."""
    while len(ramp.elements) > 1:
        ramp.elements.remove(ramp.elements[-1])
    ramp.elements[0].position = elements[0][0]
    ramp.elements[0].color = elements[0][1]
    for position, color in elements[1:]:
        ramp.elements.new(position).color = color


def apply_preset(ramp, preset):
    """Give the ramp the colours of `preset`, keeping its opacity curve (the user's work)."""
    elements = [
        (position, (*rgb, ramp.evaluate(position)[3]))
        for position, rgb in colormaps.control_points(preset)
    ]
    _set_elements(ramp, elements)


def invert_colors(ramp):
    """Reverse the ramp's colours along the scalar axis, keeping its opacity curve."""
    elements = [
        (1.0 - e.position, (*e.color[:3], ramp.evaluate(1.0 - e.position)[3]))
        for e in ramp.elements
    ]
    _set_elements(ramp, sorted(elements, key=lambda e: e[0]))
