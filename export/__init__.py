"""Scene to core: what a render shows, read from Blender into plain data once, for final
renders and the viewport preview alike (as BlendLuxCore's exporter).

snapshot.py gathers it; volume_meshes.py and mesh_cache.py turn volume objects into core
meshes, kept between renders; transfer_functions.py their colour ramps into core transfer
functions; views.py the scene camera and 3D viewports into views; render_options.py the
scene's settings into the core's options; surfaces.py the opaque surfaces that end the rays.
"""


def scene_error(text):
    """A SceneError (messages.py) saying `text`. Imported when one is raised, not at the top:
    tests and benchmarks import this package's bpy-free modules (views.py,
    transfer_functions.py) as the top-level package `export`, where a relative import beyond
    it fails."""
    from ..messages import SceneError

    return SceneError(text)
