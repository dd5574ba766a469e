"""Faithful colours: the import sets the Standard view transform (an option, on by
default), the Cellcast panel warns while the view transform or look changes the colour
map and has a button that fixes it, and a PNG then holds the colour map's own colours."""

import types

import numpy as np

from fixtures.volume_files import write_cube

VIRIDIS_TOP = (253, 231, 37)  # #fde725


def _linear(c):
    c /= 255.0
    return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4


def colours_in_png(cube_path, out_dir, faithful_colours):
    """(In Blender) An opaque viridis-top cube rendered to PNG after an import with the
    faithful_colours option as given, then again after the panel's button."""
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
    bpy.ops.cellcast.faithful_colours()
    found["fixed"] = state("fixed")
    return found


def centre(png):
    from PIL import Image  # the test's side only: Blender's Python has no Pillow

    return tuple(int(c) for c in np.asarray(Image.open(png).convert("RGBA"))[6, 8])


def test_import_sets_faithful_colours(blender, tmp_path):
    found = blender.run(
        colours_in_png, cube_path=write_cube(tmp_path / "cube.vtu"), out_dir=str(tmp_path), faithful_colours=True
    )
    assert found["before"][0] == "AgX", "Blender's default, which the import changes"
    imported = found["imported"]
    assert imported["view"] == ["Standard", "None"] and not imported["warned"] and not imported["button"]
    assert np.abs(np.array(centre(imported["png"])) - (*VIRIDIS_TOP, 255)).max() <= 1, centre(imported["png"])
    assert found["look"]["warned"] and found["look"]["button"], "a look changes the colours"
    assert found["fixed"]["view"] == ["Standard", "None"] and not found["fixed"]["warned"]


def test_without_the_option_the_panel_warns_and_its_button_fixes(blender, tmp_path):
    found = blender.run(
        colours_in_png, cube_path=write_cube(tmp_path / "cube.vtu"), out_dir=str(tmp_path), faithful_colours=False
    )
    imported = found["imported"]
    assert imported["view"][0] == "AgX" and imported["warned"] and imported["button"]
    shifted = np.array(centre(imported["png"])[:3])
    assert np.abs(shifted - VIRIDIS_TOP).max() > 20, f"AgX shifts the colour map: {shifted}"
    fixed = found["fixed"]
    assert fixed["view"] == ["Standard", "None"] and not fixed["warned"]
    assert np.abs(np.array(centre(fixed["png"])) - (*VIRIDIS_TOP, 255)).max() <= 1, centre(fixed["png"])
