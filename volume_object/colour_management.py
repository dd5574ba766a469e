"""Whether the scene's colour management shows the colour map's colours as they are.

Blender 4.x and 5.x start scenes with the AgX view transform, which desaturates and shifts
colours (viridis' top #fde725 comes out (199, 183, 103)); the Standard view transform with
no look, no exposure, gamma 1 and no curves writes the ramp's colours unchanged.
"""

FAITHFUL_VIEW_TRANSFORM = "Standard"
FAITHFUL_LOOK = "None"


def colour_map_alterations(scene):
    """What in the scene's view settings changes the colour map's colours (empty: nothing)."""
    view = scene.view_settings
    found = []
    if view.view_transform != FAITHFUL_VIEW_TRANSFORM:
        found.append(f"the {view.view_transform} view transform")
    if view.look != FAITHFUL_LOOK:
        found.append(f"the {view.look} look")
    if view.exposure != 0.0:
        found.append("exposure")
    if view.gamma != 1.0:
        found.append("gamma")
    if view.use_curve_mapping:
        found.append("curves")
    return found


def set_faithful_colours(scene):
    """Colour management that shows the colour map's colours exactly (Standard, no look)."""
    view = scene.view_settings
    view.view_transform = FAITHFUL_VIEW_TRANSFORM
    view.look = FAITHFUL_LOOK
    view.exposure = 0.0
    view.gamma = 1.0
    view.use_curve_mapping = False
