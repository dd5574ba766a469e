"""The transfer function's colour ramp and opacity curve, and the edits the presets make to them.

A ColorRamp or a CurveMapping cannot be a property of its own, so each volume's ramp lives in
a ShaderNodeValToRGB node, and its opacity curve in a ShaderNodeFloatCurve node, of a node
group that only hosts them. The group has a fake user, or saving the .blend would drop it,
and the .blend stores it with the object's settings. A group made before the opacity curve
has none: its ramp's alpha alone is the opacity (opacity_curves.with_opacity).
"""

import bpy

from . import colormaps, opacity_curves

RAMP_NODE_NAME = "Transfer Function"
OPACITY_NODE_NAME = "Opacity"


def new_transfer_function(name, preset="VIRIDIS"):
    """A node group hosting a colour ramp with `preset` colours (opaque: the curve holds the
    opacity) and the default opacity curve."""
    group = bpy.data.node_groups.new(name, "ShaderNodeTree")
    group.use_fake_user = True
    node = group.nodes.new("ShaderNodeValToRGB")
    node.name = RAMP_NODE_NAME
    ramp = node.color_ramp
    ramp.color_mode = "RGB"
    ramp.interpolation = "LINEAR"
    ramp.elements[0].color = (0.0, 0.0, 0.0, 1.0)
    ramp.elements[1].color = (1.0, 1.0, 1.0, 1.0)
    apply_preset(ramp, preset)
    set_opacity_points(opacity_curve(group), opacity_curves.DEFAULT_POINTS)
    return group


def opacity_node(group):
    """The node hosting the opacity curve in `group`, or None (a group made before it)."""
    return group.nodes.get(OPACITY_NODE_NAME) if group is not None else None


def opacity_curve(group):
    """The CurveMapping of `group`'s opacity curve. A group made before the curve gets one
    through its ramp's alphas at its stops, and the ramp turns opaque: the same opacity
    (for a linear ramp), now in the curve."""
    node = opacity_node(group)
    if node is None:
        ramp = color_ramp_of(group)
        points = [(e.position, e.color[3]) for e in ramp.elements]
        points = [(0.0, ramp.evaluate(0.0)[3]), *[p for p in points if 0.0 < p[0] < 1.0], (1.0, ramp.evaluate(1.0)[3])]
        for element in ramp.elements:
            element.color = (*element.color[:3], 1.0)
        node = group.nodes.new("ShaderNodeFloatCurve")
        node.name = OPACITY_NODE_NAME
        set_opacity_points(node.mapping, points)
    return node.mapping


def set_opacity_points(mapping, points):
    """Make the curve of `mapping` the straight pieces through `points` [(x, opacity)]."""
    curve = mapping.curves[0]
    while len(curve.points) > 2:  # a curve keeps at least two points
        curve.points.remove(curve.points[-1])
    for point, (x, y) in zip(curve.points, points[:2]):
        point.location = (x, y)
    for x, y in points[2:]:
        curve.points.new(x, y)
    for point in curve.points:
        point.handle_type = "VECTOR"  # straight pieces between the points, as the presets mean
    mapping.update()


def opacity_table(group, samples):
    """(samples,) opacity of `group`'s curve evenly spaced from 0 to 1, or None without a curve."""
    node = opacity_node(group)
    if node is None:
        return None
    mapping = node.mapping
    mapping.initialize()  # builds the table evaluate reads (a curve loaded from a .blend has none yet)
    curve = mapping.curves[0]
    return [mapping.evaluate(curve, i / (samples - 1)) for i in range(samples)]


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
    elements = [(position, (*rgb, ramp.evaluate(position)[3])) for position, rgb in colormaps.control_points(preset)]
    _set_elements(ramp, elements)


def invert_colors(ramp):
    """Reverse the ramp's colours along the scalar axis, keeping its opacity curve."""
    elements = [(1.0 - e.position, (*e.color[:3], ramp.evaluate(1.0 - e.position)[3])) for e in ramp.elements]
    _set_elements(ramp, sorted(elements, key=lambda e: e[0]))
