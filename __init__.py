"""Cellcast: render unstructured volume meshes (tetrahedra, hexahedra, wedges, pyramids) in
Blender with the ME-Raycast and EME-Raycast ray casters."""

# The modules are imported when Blender registers the add-on, not when this package is
# imported: pytest imports this file (the repository root is a package) while collecting
# any test of the repository, where there is no bpy.


def _modules():
    from . import engine, ops, ui
    from .volume_object import wireframe

    # Settings first: the operators and the engine use them.
    return (ui, wireframe, ops, engine)


def _handlers():
    """(handler list, function): an older .blend's volume paths moved into file holders on
    load, sequence holders kept naming a file on disk on save, the view transform measured
    for Exact Colour Maps on the main thread when its settings change or a file opens."""
    import bpy

    from .volume_object.colour_management import measure_on_change
    from .volume_object.volume_files import migrate_on_load, refresh_on_save

    handlers = bpy.app.handlers
    return (
        (handlers.load_post, migrate_on_load),
        (handlers.save_pre, refresh_on_save),
        (handlers.load_post, measure_on_change),
        (handlers.depsgraph_update_post, measure_on_change),
    )


def register():
    # Checked before any module is imported, so that nothing is registered half-way: Blender
    # shows the ImportError's message in its report and the console.
    from .dependencies import missing_numpy

    if message := missing_numpy():
        raise ImportError(message)
    for module in _modules():
        module.register()
    for handlers, function in _handlers():
        handlers.append(function)


def unregister():
    for handlers, function in _handlers():
        if function in handlers:
            handlers.remove(function)
    for module in reversed(_modules()):
        module.unregister()
