"""Whether the scene's colour management shows the colour map's colours as they are, and
the two ways of making it do so (Faithful Colours):

- the whole scene: the Standard view transform with no look, no exposure, gamma 1 and no
  curves writes the ramp's colours unchanged, but the surfaces lose their view transform
  (Cycles' highlights clip);
- the volumes only (the scene's Exact Colour Maps): the volumes' colours go through the
  inverse of the scene's view transform (view_inverse.py), so the surfaces keep it.

Blender 4.x and 5.x start scenes with the AgX view transform, which desaturates and shifts
colours (viridis' top #fde725 comes out (199, 183, 103)).
"""

import bpy

from . import view_inverse

FAITHFUL_VIEW_TRANSFORM = "Standard"
FAITHFUL_LOOK = "None"
# The import's and the panel's choices of Faithful Colours: (identifier, name, description).
FAITHFUL_SCOPES = (
    (
        "VOLUMES",
        "Volumes Only",
        "Keep the scene's view transform for the surfaces and give the volumes the colours it shows as the "
        "colour map's (Exact Colour Maps; AgX cannot show bright saturated colours, the render warns)",
    ),
    (
        "SCENE",
        "Whole Scene",
        "Set the scene's view transform to Standard (no look, exposure, gamma or curves): every colour map "
        "exact, but the surfaces' highlights clip",
    ),
)
# Where the view transform is said not to show a colour map: further than this (0 to 1) from it.
UNREACHED_TOLERANCE = 2.0 / 255.0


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


def shows_colour_maps(scene):
    """Whether the picture shows the colour maps' colours: Standard alone, or Exact Colour Maps."""
    return scene.cellcast.exact_colour_maps or not colour_map_alterations(scene)


def set_faithful_colours(scene, scope):
    """Faithful Colours for `scope` (a FAITHFUL_SCOPES identifier)."""
    if scope == "VOLUMES":
        scene.cellcast.exact_colour_maps = True
        volume_colour_inverse(scene)  # measured now, on the main thread, not in F12's render thread
        return
    scene.cellcast.exact_colour_maps = False  # one way or the other
    view = scene.view_settings
    view.view_transform = FAITHFUL_VIEW_TRANSFORM
    view.look = FAITHFUL_LOOK
    view.exposure = 0.0
    view.gamma = 1.0
    view.use_curve_mapping = False


def wants_colour_inverse(scene):
    """Whether the volumes' colours go through the view transform's inverse: Exact Colour
    Maps on, under a view that changes the colour maps' colours."""
    return scene.cellcast.exact_colour_maps and bool(colour_map_alterations(scene))


def volume_colour_inverse(scene):
    """The view_inverse.ViewInverse the volumes' colours go through (Exact Colour Maps), or
    None where their colours need none (off, or a view that shows them unchanged) or where
    it is not measured yet off the main thread (unmeasured_warning says so)."""
    return view_inverse.view_inverse(scene) if wants_colour_inverse(scene) else None


def unmeasured_warning(scene):
    """What a render says when Exact Colour Maps is on but its measure could not be made
    (a render thread, view settings changed by a script since the last depsgraph update),
    or None."""
    if not wants_colour_inverse(scene) or view_inverse.is_measured(scene):
        return None
    return (
        "Exact Colour Maps: the view transform is not measured yet for these view settings (it is "
        "measured on Blender's main thread when they change); this render shows the view transform's colours, "
        "render again"
    )


_measuring = False  # the measure's scratch scene sends depsgraph updates of its own


@bpy.app.handlers.persistent
def measure_on_change(scene, _depsgraph=None):
    """depsgraph_update_post and load_post: measures the view transform on the main thread as
    soon as Exact Colour Maps needs a measure it lacks (its settings changed, a file opened),
    so that F12's render thread finds it made (about 3 s, once per view settings and session)."""
    global _measuring
    scene = scene if isinstance(scene, bpy.types.Scene) else bpy.context.scene
    if _measuring or scene is None or not wants_colour_inverse(scene) or view_inverse.is_measured(scene):
        return
    if not any(obj.cellcast.is_volume for obj in scene.objects if obj.type == "MESH"):
        return
    _measuring = True
    try:
        view_inverse.view_inverse(scene)
    finally:
        _measuring = False


def volume_colour_key(scene):
    """What decides volume_colour_inverse(scene): equal keys, the same inverse."""
    return (scene.cellcast.exact_colour_maps, view_inverse.view_key(scene))


def unreached_warning(scene, inverse, colours, name):
    """What a render says when the view transform cannot show the (n, 3) scene-linear
    `colours` of object `name`'s colour map within UNREACHED_TOLERANCE, or None."""
    off = inverse.reach(colours)
    unreached = off > UNREACHED_TOLERANCE
    if not unreached.any():
        return None
    return (
        f"Object {name!r}: the {scene.view_settings.view_transform} view transform cannot show "
        f"{unreached.mean():.0%} of its colour map's colours (up to {off.max() * 255:.0f}/255 off, Exact "
        f"Colour Maps); Faithful Colours > Whole Scene (Standard) shows them all"
    )
