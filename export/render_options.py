"""The scene's Cellcast render settings as keyword arguments of `cellcast_core.render`:
one translation, shared by final renders and the viewport preview so the two match."""

CORE_METHODS = {'EME': "eme", 'ME': "me", 'BUNYK': "bunyk", 'ZSWEEP': "zsweep"}


def render_options(settings):
    """Keyword arguments of cellcast_core.render (besides mesh, camera, tf and progress)."""
    return {
        "method": CORE_METHODS[settings.method],
        "threads": settings.threads,
        "opacity_threshold": settings.opacity_threshold,
        "integration": settings.integration.lower(),
        # The baselines interpolate between faces only.
        "interpolation": settings.interpolation.lower() if settings.method in {'EME', 'ME'} else "faces",
    }
