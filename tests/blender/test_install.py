"""Packaging: the zips Blender's own CLI builds (one per platform) validate; the Linux one
installs offline and registers. The other platforms' zips are checked as files only."""

import re
import subprocess
import tomllib
import types
import zipfile

import meshio
import numpy as np
import pytest

from conftest import DISTRIBUTION_BLENDERS, ENVIRONMENTS, FULL_LINES, REPO, TESTED_PYTHON_LINES, blender_python, line_id
from fixtures.volume_files import grid_hexes, grid_points, write_cube, write_tets


def test_zip_holds_the_addon_and_its_wheels_only(extension_zip):
    names = zipfile.ZipFile(extension_zip).namelist()
    assert extension_zip.name == "cellcast-0.1.0-linux_x64.zip"
    assert "blender_manifest.toml" in names and "__init__.py" in names
    assert any(n.startswith("wheels/cellcast_core-") and "abi3" in n for n in names)
    assert any(n.startswith("wheels/meshio-") for n in names)
    assert not any(n.startswith("wheels/numpy") for n in names), "Blender bundles numpy"
    assert not any(n.split("/")[0] in ("native", "tests", "bench", "docs", "tools", "dist") for n in names)
    assert not any("__pycache__" in n for n in names)


MANIFEST = tomllib.loads((REPO / "blender_manifest.toml").read_text())
CORE_TAGS = {
    "linux-x64": "manylinux_2_28_x86_64",
    "linux-arm64": "manylinux_2_28_aarch64",
    "windows-x64": "win_amd64",
    "macos-arm64": "macosx_11_0_arm64",
    "macos-x64": "macosx_10_12_x86_64",
}
# The readers' wheels: meshio and rich, pure Python, in every zip (rich's pygments,
# markdown-it-py and mdurl are never loaded by the readers, tests/test_platform_wheels.py, and
# are left out); h5py, compiled, in each zip for its platform and each Python line
# (TESTED_PYTHON_LINES: those of the Blender lines and distribution builds the tests run).
THIRD_PARTY = ["wheels/meshio-5.3.5-py3-none-any.whl", "wheels/rich-15.0.0-py3-none-any.whl"]
# h5py's platform tag per Blender platform, the same for every Python line but on macOS Intel.
H5PY_TAGS = {
    "linux-x64": "manylinux_2_28_x86_64",
    "linux-arm64": "manylinux_2_28_aarch64",
    "windows-x64": "win_amd64",
    "macos-arm64": "macosx_11_0_arm64",
    "macos-x64": {"3.11": "macosx_10_9_x86_64", "3.13": "macosx_10_13_x86_64", "3.14": "macosx_10_15_x86_64"},
}


def h5py_wheel(platform, line):
    tag = H5PY_TAGS[platform] if isinstance(H5PY_TAGS[platform], str) else H5PY_TAGS[platform][line]
    cp = "cp" + line.replace(".", "")
    return f"wheels/h5py-3.16.0-{cp}-{cp}-{tag}.whl"


def h5py_wheels(platform):
    return [h5py_wheel(platform, line) for line in TESTED_PYTHON_LINES]


def test_compiled_wheels_cover_the_python_of_every_tested_blender():
    """Blender allows an extension only on the Python lines its wheels name (the core's abi3
    wheel: its line and every later one; h5py's: its own line only) and refuses it elsewhere, as
    Debian's 5.2.2 on Python 3.14 did when h5py came for 3.11 and 3.13 only. Every Python a
    tested Blender runs on (conftest.py's lines) needs each compiled wheel for each platform."""
    listed = {w.removeprefix("./") for w in MANIFEST["wheels"]}
    for platform, tag in CORE_TAGS.items():
        assert f"wheels/cellcast_core-0.1.0-cp311-abi3-{tag}.whl" in listed, platform  # 3.11 and later
        for line in TESTED_PYTHON_LINES:
            assert h5py_wheel(platform, line) in listed, f"no h5py for {platform}, Python {line} in the manifest"
    compiled = {w for w in listed if "-none-any" not in w}
    assert compiled == {f"wheels/cellcast_core-0.1.0-cp311-abi3-{tag}.whl" for tag in CORE_TAGS.values()} | {
        h5py_wheel(platform, line) for platform in CORE_TAGS for line in TESTED_PYTHON_LINES
    }, "no compiled wheel for a Python line no tested Blender runs"


def test_one_zip_per_platform_with_its_own_core_only(extension_zip):
    assert set(MANIFEST["platforms"]) == set(CORE_TAGS)
    for platform, tag in CORE_TAGS.items():
        path = extension_zip.with_name(f"cellcast-0.1.0-{platform.replace('-', '_')}.zip")
        assert path.is_file(), path
        assert abs(path.stat().st_mtime - extension_zip.stat().st_mtime) < 120, f"{path.name} is not from this build"
        with zipfile.ZipFile(path) as z:
            names = z.namelist()
            manifest = tomllib.loads(z.read("blender_manifest.toml").decode())
            wheels = sorted(n for n in names if n.startswith("wheels/"))
            core = f"wheels/cellcast_core-0.1.0-cp311-abi3-{tag}.whl"
            assert wheels == sorted([core, *THIRD_PARTY, *h5py_wheels(platform)]), (platform, wheels)
            # The very file whose binary tests/test_platform_wheels.py checks.
            assert z.read(core) == (REPO / core).read_bytes(), f"{platform}: {core} differs from wheels/"
        assert manifest["build"]["generated"]["platforms"] == [platform]
        assert sorted(w.removeprefix("./") for w in manifest["build"]["generated"]["wheels"]) == wheels
        assert {"__init__.py", "ids.py"} <= set(names)
        assert not any(
            n.split("/")[0] in ("native", "tests", "bench", "docs", "tools", "dist", "fixtures") for n in names
        ), platform
        assert not any("__pycache__" in n or n.endswith(".so") or n.endswith(".pyd") for n in names), platform


def test_manual_and_manifest_claim_the_lines_tested():
    """The manual's supported-versions table names each tested line with its Python and its
    tests (the full suite on FULL_LINES, smoke tests on the others), and its minimum is the
    manifest's blender_version_min, the oldest line tested."""
    readme = (REPO / "docs" / "MANUAL.md").read_text()
    table = readme[readme.index("**Supported versions**") :].split("\n\n")[1]
    rows = [[cell.strip() for cell in row.strip("|").split("|")] for row in table.splitlines()[2:]]
    lines = {}
    for blender, python, _tested_with, tests in rows:
        suite = re.search(r"\((\w+)\)$", blender) if blender.startswith("Debian's") else None
        key = suite.group(1) if suite else re.match(r"\d+\.\d+", blender).group()
        lines[key] = (blender, python.split()[0], tests)
    assert set(lines) == set(ENVIRONMENTS) | set(DISTRIBUTION_BLENDERS), sorted(lines)
    for line, (_venv, python) in ENVIRONMENTS.items():
        _blender, claimed_python, tests = lines[line]
        assert claimed_python == python, line
        assert tests.startswith("the full Blender suite" if line in FULL_LINES else "smoke tests"), (line, tests)
    for suite, (version, python) in DISTRIBUTION_BLENDERS.items():
        assert version in lines[suite][0] and lines[suite][1] == python, suite
    oldest = min(ENVIRONMENTS, key=lambda line: tuple(map(int, line.split("."))))
    assert MANIFEST["blender_version_min"] == f"{oldest}.0", "the manifest claims the oldest line tested"
    assert "`blender_version_min`" in lines[oldest][0]


@pytest.mark.parametrize("line", ENVIRONMENTS, ids=line_id)
def test_every_zip_passes_the_validator_of_each_blender_line(extension_zip, line):
    """Blender's own validator (its extension CLI, from the line's bpy wheel) accepts every
    platform's zip, the split manifests naming linux-arm64 and macOS included."""
    python = blender_python(line)
    cli = next(
        python.parent.parent.glob("lib/python3.*/site-packages/bpy/*/scripts/addons_core/bl_pkg/cli/blender_ext.py")
    )
    for platform in CORE_TAGS:
        path = extension_zip.with_name(f"cellcast-0.1.0-{platform.replace('-', '_')}.zip")
        done = subprocess.run(
            [str(python), str(cli), "validate", str(path)], capture_output=True, text=True, timeout=120
        )
        assert done.returncode == 0 and "Success" in done.stdout, (line, platform, done.stdout, done.stderr)


@pytest.mark.smoke
def test_installs_and_registers_the_engine(blender):
    assert blender.install_result["version"].startswith(blender.line + "."), blender.install_result["version"]
    assert blender.install_result["python"] == ENVIRONMENTS[blender.line][1], "the Python line conftest.py declares"
    assert blender.install_result["enabled"]
    assert "CELLCAST" in blender.install_result["engines"]
    assert blender.install_result["selectable"], "Cellcast is in the Render Engine list"
    assert "extensions" in blender.install_result["module"]


def read_hdf5_formats(paths):
    """(In Blender) The h5py the extension installed, and what File > Import makes of each
    HDF5-based file."""
    import bpy
    import h5py
    from scene_helpers import empty_scene

    found = {"h5py": h5py.__file__}
    for path in paths:
        empty_scene(8, 8)
        try:
            bpy.ops.cellcast.import_volume(filepath=path)
        except RuntimeError as error:
            found[path] = {"error": str(error)}
            continue
        found[path] = {"fields": sorted(f.name for f in bpy.context.object.cellcast.fields)}
    return found


@pytest.mark.smoke
def test_bundled_h5py_reads_the_hdf5_formats(blender, tmp_path):
    """Blender 4.2 and 4.5 (Python 3.11, numpy 1.x), 5.2 and 5.3 (Python 3.13) load the zip's h5py for their
    line and import CGNS, netCDF-4 Exodus and meshio's MED, XDMF and H5M files with it."""
    # Imported here: Blender imports this module too, before the extension brings h5py, and
    # never gets netCDF4.
    import netCDF4
    from fixtures.cgns_files import CUBE, write_tets_and_hexes

    cgns = tmp_path / "tets_and_hexes.cgns"
    write_tets_and_hexes(cgns)
    exodus = tmp_path / "hex.exo"
    with netCDF4.Dataset(exodus, "w", format="NETCDF4") as f:
        f.createDimension("num_nodes", 8)
        f.createDimension("num_el_in_blk1", 1)
        f.createDimension("num_nod_per_el1", 8)
        for axis, name in enumerate(("coordx", "coordy", "coordz")):
            f.createVariable(name, "f8", ("num_nodes",))[:] = CUBE[:, axis]
        connect = f.createVariable("connect1", "i4", ("num_el_in_blk1", "num_nod_per_el1"))
        connect.elem_type = "HEX8"
        connect[:] = np.arange(1, 9)[None, :]
    med, xdmf = write_tets(tmp_path / "tets.med"), write_tets(tmp_path / "tets.xdmf")
    h5m = tmp_path / "tets.h5m"  # meshio's H5M writer takes tetrahedra and point fields only
    corners = CUBE[[0, 1, 3, 4]]
    meshio.write(h5m, meshio.Mesh(corners, [("tetra", np.array([[0, 1, 2, 3]]))], point_data={"x": corners[:, 0]}))
    paths = [str(p) for p in (cgns, exodus, med, xdmf, h5m)]
    found = blender.run(read_hdf5_formats, paths=paths)
    assert "/extensions/" in found["h5py"], f"h5py is not the extension's: {found['h5py']}"
    assert found[str(cgns)] == {"fields": ["f"]}
    assert found[str(exodus)] == {"fields": []}
    assert (
        found[med]
        == found[xdmf]
        == {"fields": ["pressure", "temperature", "velocity_magnitude", "velocity_x", "velocity_y", "velocity_z"]}
    )
    assert found[str(h5m)]["fields"] == ["GLOBAL_ID", "x"], found[str(h5m)]


def enable_without_numpy():
    """(In Blender, the extension installed but not enabled) Enable it as the Preferences'
    checkbox does while `import numpy` fails, as in a distribution's Blender on a system Python
    without numpy: what Blender reports, and what got registered."""
    import importlib.abc
    import sys

    import bpy
    from scene_helpers import ADDON, render_engines

    class NoNumpy(importlib.abc.MetaPathFinder):
        def find_spec(self, name, path, target=None):
            if name.partition(".")[0] == "numpy":
                raise ModuleNotFoundError(f"No module named {name!r}", name=name)  # Python's own words

    for name in [name for name in sys.modules if name.partition(".")[0] == "numpy"]:
        del sys.modules[name]  # Blender's own modules may have imported it already
    sys.meta_path.insert(0, NoNumpy())
    try:
        bpy.ops.preferences.addon_enable(module=ADDON)
        report = None
    except RuntimeError as error:  # an operator's ERROR report, in background mode
        report = str(error)
    return {
        "report": report,
        "enabled": ADDON in bpy.context.preferences.addons,
        "engines": render_engines(),
        "types": [name for name in dir(bpy.types) if name.lower().startswith("cellcast")],
        "object_settings": hasattr(bpy.types.Object, "cellcast"),
        "scene_settings": hasattr(bpy.types.Scene, "cellcast"),
    }


@pytest.mark.smoke
def test_without_numpy_enabling_says_how_to_install_it(blender):
    done, console = blender.run_with_console(enable_without_numpy, install=True)
    report = done["report"]
    assert report is not None, "Blender reports the failure"
    for words in (
        "Cellcast needs numpy",
        "No module named 'numpy'",
        "Blender's official builds bring numpy",
        "Debian, Ubuntu: sudo apt install python3-numpy",
        "Fedora: sudo dnf install python3-numpy",
        "Arch: sudo pacman -S python-numpy",
    ):
        assert words in report, (words, report)
        assert words in console, (words, console[-3000:])
    assert f"Python {ENVIRONMENTS[blender.line][1]}" in report, "names the Python to install numpy for"
    assert not done["enabled"] and "CELLCAST" not in done["engines"], done
    assert done["types"] == [] and not done["object_settings"] and not done["scene_settings"], (
        "nothing registered half-way"
    )


def registration():
    """(In Blender) What registering put into Blender, and that unregistering takes it all out again."""
    import addon_utils
    import bpy
    from scene_helpers import ADDON, ENGINE, engine_selectable, render_engines

    lens_panel = bpy.types.DATA_PT_lens
    state = {
        "engines": render_engines(),
        "lens_panel": ENGINE in lens_panel.COMPAT_ENGINES,
        "freestyle_panel": ENGINE in bpy.types.RENDER_PT_freestyle.COMPAT_ENGINES,
        "import_operator": hasattr(bpy.ops.cellcast, "import_volume"),
        "object_settings": hasattr(bpy.types.Object, "cellcast"),
    }
    addon_utils.disable(ADDON, default_set=True)
    state["after_unregister"] = {
        "selectable": engine_selectable(),
        "lens_panel": ENGINE in lens_panel.COMPAT_ENGINES,
        "object_settings": hasattr(bpy.types.Object, "cellcast"),
    }
    return state


def test_unregister_restores_blender(blender):
    state = blender.run(registration)
    assert "CELLCAST" in state["engines"] and state["import_operator"] and state["object_settings"]
    assert state["lens_panel"], "Blender's camera lens panel shows with Cellcast"
    assert not state["freestyle_panel"], "Cellcast renders no Freestyle lines"
    after = state["after_unregister"]
    assert not after["selectable"]
    assert not after["lens_panel"] and not after["object_settings"]


class CheckingLayout:
    """(In Blender) Stands in for a panel's UILayout (none exists in background mode): every
    property a panel draws must exist, every operator and menu it names must be registered."""

    def __init__(self, bpy, drawn):
        self.bpy = bpy
        self.drawn = drawn

    def _sub_layout(self, *args, **kwargs):
        return self

    row = column = box = split = _sub_layout

    def prop(self, data, name, **kwargs):
        assert name in data.bl_rna.properties, f"{data} has no property {name!r}"
        self.drawn.append(name)

    def prop_search(self, data, name, search_data, search_name, **kwargs):
        self.prop(data, name)
        self.prop(search_data, search_name)

    def template_color_ramp(self, data, name, **kwargs):
        assert getattr(data, name) is not None
        self.drawn.append(name)

    def template_curve_mapping(self, data, name, **kwargs):
        assert getattr(data, name) is not None
        self.drawn.append(name)

    def operator(self, idname, **kwargs):
        module, name = idname.split(".")
        assert hasattr(getattr(self.bpy.ops, module), name), idname
        self.drawn.append(idname)

    def operator_enum(self, idname, property_name, **kwargs):
        self.operator(idname)
        module, name = idname.split(".")
        assert property_name in getattr(getattr(self.bpy.ops, module), name).get_rna_type().properties

    operator_menu_enum = operator_enum

    def menu(self, idname, **kwargs):
        assert hasattr(self.bpy.types, idname), idname
        self.drawn.append(idname)

    def label(self, **kwargs):
        self.drawn.append(kwargs.get("text", ""))


def panels_draw(cube_path):
    """(In Blender) Every Cellcast panel draws (as far as can be checked without a UI) for a volume object."""
    import bpy
    from scene_helpers import ENGINE, empty_scene, import_volume

    scene = empty_scene(8, 8)
    obj = import_volume(cube_path)
    context = types.SimpleNamespace(
        object=obj,
        scene=scene,
        view_layer=scene.view_layers[0],
        engine=ENGINE,
        region=None,
        preferences=bpy.context.preferences,
    )
    found = {}
    for panel in (
        bpy.types.CELLCAST_PT_render,
        bpy.types.CELLCAST_PT_film,
        bpy.types.CELLCAST_PT_passes,
        bpy.types.CELLCAST_PT_volume,
        bpy.types.CELLCAST_PT_field,
        bpy.types.CELLCAST_PT_density,
        bpy.types.CELLCAST_PT_transfer_function,
        bpy.types.CELLCAST_MT_transfer_function_presets,
    ):
        drawn = []
        assert not hasattr(panel, "poll") or panel.poll(context), panel.__name__
        panel.draw(types.SimpleNamespace(layout=CheckingLayout(bpy, drawn)), context)
        found[panel.__name__] = drawn
    return found


def test_panels_draw_existing_settings(blender, tmp_path):
    drawn = blender.run(panels_draw, cube_path=write_cube(tmp_path / "cube.vtu"))
    assert {"method", "opacity_threshold"} <= set(drawn["CELLCAST_PT_render"])
    assert "film_transparent" not in drawn["CELLCAST_PT_render"], "Transparent is in the Film panel"
    assert drawn["CELLCAST_PT_film"] == ["filter_size", "film_transparent"], "as Cycles' Film panel"
    assert {"use_pass_z", "use_pass_cells", "use_pass_failed"} <= set(drawn["CELLCAST_PT_passes"])
    assert "filepath" in drawn["CELLCAST_PT_volume"]
    assert {"field", "fields", "range_min"} <= set(drawn["CELLCAST_PT_field"])
    assert "density" in drawn["CELLCAST_PT_density"]
    assert {"color_ramp", "CELLCAST_MT_opacity_presets", "mapping"} <= set(drawn["CELLCAST_PT_transfer_function"])


def test_the_volume_panel_says_a_mesh_without_fields_is_a_uniform_medium(blender, tmp_path):
    path = tmp_path / "bare.vtu"
    meshio.write(str(path), meshio.Mesh(grid_points(2), [("hexahedron", grid_hexes(2))]))
    drawn = blender.run(panels_draw, cube_path=str(path))["CELLCAST_PT_field"]
    assert " ".join(drawn).startswith("No fields: rendered as a uniform medium") and "field" not in drawn, drawn


def generic_panels():
    """(In Blender) Blender's own panels that show for Cellcast, and those that show for
    Blender's built-in engines but not for Cellcast."""
    import bpy
    from scene_helpers import ENGINE

    def subclasses(cls):
        for sub in cls.__subclasses__():
            yield sub
            yield from subclasses(sub)

    panels = {p for p in subclasses(bpy.types.Panel) if not p.__name__.startswith("CELLCAST_")}
    engines = {p.__name__: getattr(p, "COMPAT_ENGINES", ()) for p in panels}
    return {
        "shown": sorted(name for name, compat in engines.items() if ENGINE in compat),
        "not_shown": sorted(
            name for name, compat in engines.items() if "BLENDER_RENDER" in compat and ENGINE not in compat
        ),
    }


def check_generic_panels(found):
    shown = set(found["shown"])
    # The lights' and the World's surface panels show: Composite over Surfaces renders them.
    for wanted in (
        "RENDER_PT_format",
        "RENDER_PT_frame_range",
        "RENDER_PT_output",
        "RENDER_PT_stamp",
        "RENDER_PT_post_processing",
        "RENDER_PT_color_management",
        "DATA_PT_lens",
        "DATA_PT_camera",
        "OBJECT_PT_visibility",
        "DATA_PT_context_mesh",
        "WORLD_PT_context_world",
        "DATA_PT_context_light",
        "DATA_PT_EEVEE_light",
        "DATA_PT_spot",
        "EEVEE_WORLD_PT_surface",
    ):
        assert wanted in shown, wanted
    # EEVEE's material panels are not made Cellcast's: its own copies leave volume objects out.
    for prefix in (
        "DATA_PT_volume_",
        "DATA_PT_context_volume",
        "DATA_PT_EEVEE_light_",
        "EEVEE_MATERIAL_PT_",
        "MATERIAL_PT_preview",
        "EEVEE_WORLD_PT_volume",
        "EEVEE_WORLD_PT_mist",
        "RENDER_PT_freestyle",
        "VIEWLAYER_PT_freestyle",
        "RENDER_PT_simplify",
        "RENDER_PT_stereoscopy",
        "RENDER_PT_output_views",
        "DATA_PT_camera_stereoscopy",
        "RENDER_PT_gpencil",
        "DATA_PT_texture_space",
        "PARTICLE_PT_render",
        "DATA_PT_preview",
        "OBJECT_PT_shading",
    ):
        assert not any(name.startswith(prefix) for name in shown), (prefix, sorted(shown))
    assert "DATA_PT_light" not in shown, "Workbench's light panel: EEVEE's shows the light"
    assert len(found["not_shown"]) >= 40, "the panels that do nothing for Cellcast stay hidden"


@pytest.mark.smoke
def test_only_panels_that_do_something_show_for_cellcast(blender):
    check_generic_panels(blender.run(generic_panels))
