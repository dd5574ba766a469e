"""Cellcast's operators: importing volumes, the demo volume, transfer function edits,
Composite over Surfaces, packing for a render farm.

The operator modules are imported when the add-on registers (they need bpy), not with
this package.
"""


def _operators():
    from . import demo_volume, import_volume, render_farm, surface_composite, transfer_function

    classes = (
        import_volume.CELLCAST_OT_import_volume,
        import_volume.CELLCAST_OT_reload_fields,
        import_volume.CELLCAST_OT_load_volume,
        demo_volume.CELLCAST_OT_add_demo_volume,
        transfer_function.CELLCAST_OT_transfer_function_preset,
        transfer_function.CELLCAST_OT_transfer_function_invert,
        transfer_function.CELLCAST_OT_opacity_preset,
        transfer_function.CELLCAST_OT_opacity_curve_separate,
        transfer_function.CELLCAST_OT_transfer_function_new,
        transfer_function.CELLCAST_OT_faithful_colours,
        surface_composite.CELLCAST_OT_composite_surfaces,
        surface_composite.CELLCAST_OT_composite_surfaces_remove,
        render_farm.CELLCAST_OT_pack_render_farm,
    )
    menus = (
        ("TOPBAR_MT_file_import", import_volume.menu_import),
        ("VIEW3D_MT_add", demo_volume.menu_add),
        ("TOPBAR_MT_file_external_data", render_farm.menu_external_data),
    )
    return classes, menus


def register():
    import bpy

    classes, menus = _operators()
    for cls in classes:
        bpy.utils.register_class(cls)
    for menu, draw in menus:
        getattr(bpy.types, menu).append(draw)


def unregister():
    import bpy

    classes, menus = _operators()
    for menu, draw in menus:
        getattr(bpy.types, menu).remove(draw)
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
