"""Fixtures of the Blender tests: the extension zip, sandboxed installs, Blender sessions.

Each Blender line runs in its own virtual environment with the `bpy` wheel (made by
tools/setup_blender.sh); a line whose environment is missing is skipped with a message
saying how to make it. A test hands `blender.run` one of its module's scenario functions
(code that runs inside Blender, beside the test that asserts on its result): it runs in a
new subprocess through session_runner.py, with the extension installed from its zip as a
user installs it.
"""

import inspect
import json
import os
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
RUNNER = Path(__file__).with_name("session_runner.py")
RESULT_MARKER = "CELLCAST_RESULT "
SESSION_TIMEOUT_S = 600

# Blender line -> its test environment. 4.2 LTS, the minimum the manifest claims, gets the
# smoke test only (install and one render).
ENVIRONMENTS = {"5.0": ".venv-bpy50", "5.1": ".venv-bpy51", "4.2": ".venv-bpy42"}
FULL_LINES = ["5.0", "5.1"]


def blender_python(line):
    python = REPO / ENVIRONMENTS[line] / "bin" / "python"
    if not python.exists():
        pytest.skip(f"no Blender {line} environment ({ENVIRONMENTS[line]}); run tools/setup_blender.sh")
    return python


@pytest.fixture(scope="session")
def extension_zip():
    """The Linux x64 zip (the last line build_extension.sh prints); the other platforms' zips,
    built by the same run, lie beside it in dist/."""
    if not (REPO / ".venv" / "bin" / "maturin").exists():
        pytest.skip("no .venv to build the core wheels with; run tools/setup.sh")
    built = subprocess.run(["bash", str(REPO / "tools" / "build_extension.sh")], cwd=REPO,
                           capture_output=True, text=True)
    assert built.returncode == 0, f"build_extension.sh failed:\n{built.stdout}\n{built.stderr}"
    return Path(built.stdout.strip().splitlines()[-1]).resolve()


class BlenderLine:
    """One Blender version with the extension installed in a sandboxed user directory."""

    def __init__(self, line, python, user_resources):
        self.line = line
        self.python = python
        self.user_resources = user_resources

    def session(self, scenario, *, install=False, **args):
        """The finished process of a new Blender session running scenario(**args), whatever
        its exit (as a render farm sees it)."""
        folder = Path(inspect.getfile(scenario)).parent
        env = dict(os.environ, BLENDER_USER_RESOURCES=str(self.user_resources), PYTHONNOUSERSITE="1",
                   PYTHONPATH=os.pathsep.join([str(folder), str(REPO)]))
        command = [str(self.python), str(RUNNER), *(["--install"] if install else []),
                   scenario.__module__, scenario.__name__, json.dumps(args)]
        return subprocess.run(command, env=env, capture_output=True, text=True, timeout=SESSION_TIMEOUT_S)

    def run(self, scenario, *, install=False, **args):
        """The JSON result of scenario(**args) run in a new Blender session; it must succeed."""
        done = self.session(scenario, install=install, **args)
        log = (f"Blender {self.line} {scenario.__name__} (exit {done.returncode}):\n"
               f"{done.stdout[-6000:]}\n{done.stderr[-6000:]}")
        results = [line for line in done.stdout.splitlines() if line.startswith(RESULT_MARKER)]
        assert done.returncode == 0 and results, log
        return json.loads(results[-1][len(RESULT_MARKER):])


def install_extension(zip_path):
    """(In Blender, the extension not enabled yet) Install the zip as a user does; what it registered."""
    import sys

    import bpy
    from scene_helpers import ADDON, engine_selectable, render_engines

    bpy.ops.extensions.package_install_files(filepath=zip_path, repo="user_default", enable_on_install=True)
    bpy.ops.wm.save_userpref()
    return {
        "enabled": ADDON in bpy.context.preferences.addons,
        "selectable": engine_selectable(),
        "engines": render_engines(),
        "module": sys.modules[ADDON].__file__,
    }


_installed = {}


def installed_line(line, extension_zip, tmp_path_factory):
    if line not in _installed:
        python = blender_python(line)
        sandbox = tmp_path_factory.mktemp(f"blender-{line}-user")
        blender = BlenderLine(line, python, sandbox)
        blender.install_result = blender.run(install_extension, install=True, zip_path=str(extension_zip))
        _installed[line] = blender
    return _installed[line]


@pytest.fixture(params=FULL_LINES, ids=lambda line: f"blender{line}")
def blender(request, extension_zip, tmp_path_factory):
    return installed_line(request.param, extension_zip, tmp_path_factory)


@pytest.fixture
def blender42(extension_zip, tmp_path_factory):
    return installed_line("4.2", extension_zip, tmp_path_factory)
