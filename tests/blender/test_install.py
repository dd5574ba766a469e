"""Packaging: the zip Blender's own CLI builds validates, installs offline and registers."""

import zipfile


def test_zip_holds_the_addon_and_its_wheels_only(extension_zip):
    names = zipfile.ZipFile(extension_zip).namelist()
    assert extension_zip.name == "cellcast-0.1.0-linux_x64.zip"
    assert "blender_manifest.toml" in names and "__init__.py" in names
    assert any(n.startswith("wheels/cellcast_core-") and "abi3" in n for n in names)
    assert any(n.startswith("wheels/meshio-") for n in names)
    assert not any(n.startswith("wheels/numpy") for n in names), "Blender bundles numpy"
    assert not any(n.split("/")[0] in ("native", "tests", "bench", "docs", "tools", "dist") for n in names)
    assert not any("__pycache__" in n for n in names)


def test_installs_and_registers_the_engine(blender):
    assert blender.install_result["enabled"]
    assert "CELLCAST" in blender.install_result["engines"]
    assert blender.install_result["selectable"], "Cellcast is in the Render Engine list"
    assert "extensions" in blender.install_result["module"]


def test_unregister_restores_blender(blender):
    state = blender.run("registration")
    assert "CELLCAST" in state["engines"] and state["import_operator"] and state["object_settings"]
    assert state["lens_panel"], "Blender's camera lens panel shows with Cellcast"
    assert not state["freestyle_panel"], "Cellcast renders no Freestyle lines"
    after = state["after_unregister"]
    assert not after["selectable"]
    assert not after["lens_panel"] and not after["object_settings"]


def test_panels_draw_existing_settings(blender, tmp_path):
    from fixtures.volume_files import write_cube

    drawn = blender.run("panels_draw", cube_path=write_cube(tmp_path / "cube.vtu"))
    assert {"method", "opacity_threshold", "threads", "film_transparent"} <= set(drawn["CELLCAST_PT_render"])
    assert {"use_pass_z", "use_pass_cells", "use_pass_failed"} <= set(drawn["CELLCAST_PT_passes"])
    assert {"filepath", "field", "fields", "density", "range_min"} <= set(drawn["CELLCAST_PT_volume"])
    assert "color_ramp" in drawn["CELLCAST_PT_transfer_function"]
