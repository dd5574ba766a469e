"""The scene's Cellcast render settings as keyword arguments of `cellcast_core.render`:
one translation, shared by final renders and the viewport preview so the two match."""



def render_options(settings):
    """Keyword arguments of cellcast_core.render (besides mesh, camera, tf and progress).

    The settings' enum items are the core's names in capitals (ui/properties.py)."""
    return {
        "method": settings.method.lower(),
        "threads": settings.threads,
        "opacity_threshold": settings.opacity_threshold,
        "integration": settings.integration.lower(),
        # The baselines interpolate between faces only.
        "interpolation": settings.interpolation.lower() if settings.method in {'EME', 'ME'} else "faces",
    }
