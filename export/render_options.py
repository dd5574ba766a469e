"""The scene's Cellcast render settings as keyword arguments of `cellcast_core.render`:
one translation, shared by final renders and the viewport preview so the two match."""

import cellcast_core


def render_threads(render):
    """The core's thread count from Blender's own setting (Render > Performance > Threads).

    `blender -t N` shows here too: while it is given, Blender reports threads_mode 'FIXED'
    and threads N whatever the scene says. 'AUTO' is 0, the core's every core."""
    return render.threads if render.threads_mode == 'FIXED' else 0


def render_options(scene):
    """Keyword arguments of cellcast_core.render (besides mesh, camera, tf and progress).

    The settings' enum items are the core's names in capitals (ui/properties.py)."""
    settings = scene.cellcast
    method, interpolation = settings.method.lower(), settings.interpolation.lower()
    return {
        "method": method,
        "threads": render_threads(scene.render),
        "opacity_threshold": settings.opacity_threshold,
        "integration": settings.integration.lower(),
        # An interpolation the method does not take (the baselines interpolate between faces
        # only): None, the method's own default.
        "interpolation": interpolation if interpolation in cellcast_core.METHOD_CAPABILITIES[method]["interpolations"] else None,
    }
