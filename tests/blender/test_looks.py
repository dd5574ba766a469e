"""Faithful colours: the import sets the Standard view transform for a volume alone (an
option, Automatic by default), the Cellcast panel warns while the view transform or look
changes the colour map and has buttons that fix it, and a PNG then holds the colour map's
own colours; with surfaces (Composite over Surfaces) the import gives the volumes the
colours the scene's AgX or Filmic view transform shows as the colour map's (Exact Colour
Maps), and the surfaces keep the view transform."""

import types

import numpy as np

from fixtures.volume_files import write_cube

VIRIDIS_TOP = (253, 231, 37)  # #fde725


def _linear(c):
    c /= 255.0
    return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4


def _encoded(c):
    """The sRGB encoding (0 to 1) of the linear value c."""
    return 12.92 * c if c <= 0.0031308 else 1.055 * c ** (1 / 2.4) - 0.055


def colours_in_png(cube_path, out_dir, faithful_colours):
    """(In Blender) An opaque viridis-top cube rendered to PNG after an import with the
    faithful_colours option as given, then again after the panel's Whole Scene button."""
    import bpy
    from scene_helpers import ENGINE, add_camera, constant_transfer_function, empty_scene
    from test_install import CheckingLayout

    scene = empty_scene(16, 12)
    scene.render.dither_intensity = 0.0
    found = {"before": [scene.view_settings.view_transform, scene.view_settings.look]}
    add_camera(scene, location=(0.0, 0.0, 10.0), ortho_scale=4.0)
    bpy.ops.cellcast.import_volume(filepath=cube_path, faithful_colours=faithful_colours)
    obj = bpy.context.object
    constant_transfer_function(obj, 1.0, 50.0, color=tuple(_linear(c) for c in VIRIDIS_TOP))
    scene.render.image_settings.file_format = "PNG"
    context = types.SimpleNamespace(
        object=obj,
        scene=scene,
        view_layer=scene.view_layers[0],
        engine=ENGINE,
        region=None,
        preferences=bpy.context.preferences,
    )

    def state(name):
        drawn = []
        bpy.types.CELLCAST_PT_render.draw(types.SimpleNamespace(layout=CheckingLayout(bpy, drawn)), context)
        scene.render.filepath = f"{out_dir}/{name}"
        bpy.ops.render.render(write_still=True)
        return {
            "view": [scene.view_settings.view_transform, scene.view_settings.look],
            "warned": any(text.startswith("Colours are not the colour map's") for text in drawn),
            "button": "cellcast.faithful_colours" in drawn,
            "png": scene.render.filepath + ".png",
        }

    found["imported"] = state("imported")
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "High Contrast"
    found["look"] = state("look")
    bpy.ops.cellcast.faithful_colours(scope="SCENE")
    found["fixed"] = state("fixed")
    return found


def centre(png):
    from PIL import Image  # the test's side only: Blender's Python has no Pillow

    return tuple(int(c) for c in np.asarray(Image.open(png).convert("RGBA"))[6, 8])


def test_import_sets_faithful_colours(blender, tmp_path):
    found = blender.run(
        colours_in_png,
        cube_path=write_cube(tmp_path / "cube.vtu"),
        out_dir=str(tmp_path),
        faithful_colours="AUTOMATIC",
    )
    assert found["before"][0] == "AgX", "Blender's default, which the import changes for a volume alone"
    imported = found["imported"]
    assert imported["view"] == ["Standard", "None"] and not imported["warned"] and not imported["button"]
    assert np.abs(np.array(centre(imported["png"])) - (*VIRIDIS_TOP, 255)).max() <= 1, centre(imported["png"])
    assert found["look"]["warned"] and found["look"]["button"], "a look changes the colours"
    assert found["fixed"]["view"] == ["Standard", "None"] and not found["fixed"]["warned"]


def test_without_the_option_the_panel_warns_and_its_button_fixes(blender, tmp_path):
    found = blender.run(
        colours_in_png, cube_path=write_cube(tmp_path / "cube.vtu"), out_dir=str(tmp_path), faithful_colours="NONE"
    )
    imported = found["imported"]
    assert imported["view"][0] == "AgX" and imported["warned"] and imported["button"]
    shifted = np.array(centre(imported["png"])[:3])
    assert np.abs(shifted - VIRIDIS_TOP).max() > 20, f"AgX shifts the colour map: {shifted}"
    fixed = found["fixed"]
    assert fixed["view"] == ["Standard", "None"] and not fixed["warned"]
    assert np.abs(np.array(centre(fixed["png"])) - (*VIRIDIS_TOP, 255)).max() <= 1, centre(fixed["png"])


# A colour of viridis (#3b528b, at 0.25) that AgX and Filmic can show: the scenario checks it
# (the inverse's reach there); viridis' bright yellows are out of AgX's reach (the warning).
REACHABLE = (59, 82, 139)
SURFACE = (0.9, 0.45, 0.2)  # the emitting plane behind the volume, scene linear
# The volume's pixel against the colour map's 8-bit sRGB colour: 0.5/255 of the PNG's 8-bit
# rounding, plus the inverse's error at this colour (its grid's interpolation and the solve's
# residual: measured 0.09/255 under AgX, 0.06/255 under Filmic + Medium High Contrast), plus the
# opaque cube's own (density 50 over a chord of 2: a transmittance of e^-100), rounded up to
# whole 8-bit steps with room for other Blender lines' colour management: 2/255.
EXACT_TOLERANCE = 2
VOLUME_PIXEL, SURFACE_PIXEL = (16, 24), (2, 2)  # (row, column) of the 48 x 32 PNG


def exact_colour_maps(cube_path, out_dir):
    """(In Blender) The cube of one opaque colour in front of an emitting plane, imported
    with the defaults (Composite over Surfaces, Faithful Colours Automatic), rendered to PNG
    under AgX and under Filmic with a look, with Exact Colour Maps and without."""
    import bpy
    from scene_helpers import add_camera, addon_module, constant_transfer_function, empty_scene, scene_snapshot
    from test_scene import add_emissive_box

    scene = empty_scene(48, 32)
    scene.render.dither_intensity = 0.0
    scene.render.image_settings.file_format = "PNG"
    add_camera(scene, location=(0.0, 0.0, 10.0), ortho_scale=6.0)
    add_emissive_box("Backdrop", (-5.0, -5.0, -1.7), (5.0, 5.0, -1.5), SURFACE)
    bpy.ops.cellcast.import_volume(filepath=cube_path, frame_camera=False)
    obj = bpy.context.object
    obj.cellcast.show_legend = False
    constant_transfer_function(obj, 1.0, 50.0, color=tuple(_linear(c) for c in REACHABLE))
    found = {
        "imported": [scene.view_settings.view_transform, scene.cellcast.exact_colour_maps],
        "composited": scene.cellcast.surface_scene is not None,
    }
    colour_management = addon_module("volume_object.colour_management")
    for name, transform, look in (("agx", "AgX", "None"), ("filmic", "Filmic", "Medium High Contrast")):
        scene.view_settings.view_transform, scene.view_settings.look = transform, look
        renders = {}
        for exact in (True, False):
            scene.cellcast.exact_colour_maps = exact
            scene.render.filepath = f"{out_dir}/{name}_{exact}"
            bpy.ops.render.render(write_still=True)
            renders[exact] = scene.render.filepath + ".png"
        scene.cellcast.exact_colour_maps = True
        inverse = colour_management.volume_colour_inverse(scene)
        reach = float(inverse.reach(np.array([_linear(c) for c in REACHABLE]))) * 255
        obj.cellcast.color_ramp.elements[0].color = (*(_linear(c) for c in VIRIDIS_TOP), 1.0)
        obj.cellcast.color_ramp.elements[-1].color = (*(_linear(c) for c in VIRIDIS_TOP), 1.0)
        warned = [w for v in scene_snapshot().volumes for w in v.warnings]
        constant_transfer_function(obj, 1.0, 50.0, color=tuple(_linear(c) for c in REACHABLE))
        found[name] = {"exact": renders[True], "plain": renders[False], "reach": reach, "top_warned": warned}
    # New view settings: a thread that is not Blender's main one (F12's in a window) does not
    # measure them (that adds and removes a scratch scene), and the render says so; the main
    # thread's next depsgraph update does.
    import threading

    scene.view_settings.look = "High Contrast"
    from_thread = []
    thread = threading.Thread(target=lambda: from_thread.append(colour_management.volume_colour_inverse(scene)))
    thread.start()
    thread.join()
    found["thread"] = {"inverse": from_thread[0] is not None, "warning": colour_management.unmeasured_warning(scene)}
    bpy.context.view_layer.update()  # depsgraph_update_post: measure_on_change
    found["after_update"] = colour_management.unmeasured_warning(scene)
    return found


def pixel(png, where):
    from PIL import Image  # the test's side only

    return np.asarray(Image.open(png).convert("RGBA"))[where].astype(int)


def test_exact_colour_maps_keep_the_surfaces_view_transform(blender, tmp_path):
    found = blender.run(exact_colour_maps, cube_path=write_cube(tmp_path / "cube.vtu"), out_dir=str(tmp_path))
    assert found["composited"] and found["imported"] == ["AgX", True], "surfaces: Volumes Only, AgX kept"
    standard_surface = np.round(255 * np.array([_encoded(c) for c in SURFACE]))
    for name in ("agx", "filmic"):
        case = found[name]
        assert case["reach"] < 0.5, f"{name}: the test's colour is within the view's reach ({case['reach']:.2f}/255)"
        volume = pixel(case["exact"], VOLUME_PIXEL)
        assert np.abs(volume - (*REACHABLE, 255)).max() <= EXACT_TOLERANCE, f"{name}: {volume}"
        shifted = pixel(case["plain"], VOLUME_PIXEL)
        assert np.abs(shifted[:3] - REACHABLE).max() > 2 * EXACT_TOLERANCE, f"{name} without the option: {shifted}"
        surface, plain_surface = pixel(case["exact"], SURFACE_PIXEL), pixel(case["plain"], SURFACE_PIXEL)
        assert np.abs(surface - plain_surface).max() <= 1, f"{name}: the surface keeps the view transform"
        assert np.abs(surface[:3] - standard_surface).max() > 10, f"{name}: {surface} is not Standard's"
        # Viridis' top #fde725: AgX shows it at best some 45/255 off (docs/MANUAL.md), Filmic within reach.
        warned = any("view transform cannot show" in w and "Whole Scene" in w for w in case["top_warned"])
        assert warned == (name == "agx"), case["top_warned"]
    assert not found["thread"]["inverse"], "a thread other than the main one measured the view transform"
    assert "not measured yet" in found["thread"]["warning"], found["thread"]
    assert found["after_update"] is None, "the depsgraph update on the main thread measures the new settings"
