"""Fixtures of the Blender tests: the extension zip, sandboxed installs, Blender sessions.

Each Blender line runs in its own virtual environment with the `bpy` wheel (made by
tools/setup_blender.sh); a line whose environment is missing is skipped with a message
saying how to make it. A test hands `blender.run` one of its module's scenario functions
(code that runs inside Blender, beside the test that asserts on its result): it runs in a
new subprocess through session_runner.py, with the extension installed from its zip as a
user installs it. Which lines run which tests: ENVIRONMENTS, FULL_LINES and ONE_FULL_LINE below; Debian's own
Blender binaries: test_distribution_blender.py.
"""

import fcntl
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

# Blender line -> its test environment (tools/setup_blender.sh) and the Python it runs on. The
# full suite runs on the newest LTS and the current release; the older LTS lines (4.2, the
# minimum the manifest claims, and 4.5) run the tests marked `smoke` (install, import, F12
# against a closed form, batch, composite...). The manual's supported-versions table (docs/MANUAL.md) says the same.
ENVIRONMENTS = {
    "5.3": (".venv-bpy53", "3.13"),
    "5.2": (".venv-bpy52", "3.13"),
    "4.5": (".venv-bpy45", "3.11"),
    "4.2": (".venv-bpy42", "3.11"),
}
FULL_LINES = ["5.2", "5.3"]
# Where tests marked `one_full_line` run: cases that differ only in the file the add-on's Python
# reads (the same code on every line), beside a test of the same behaviour that runs on every full line.
ONE_FULL_LINE = FULL_LINES[0]
# Distribution builds on their system's Python, run by test_distribution_blender.py in the Debian
# roots of tools/setup_debian_blender.sh: suite -> (Blender version, Python line).
DISTRIBUTION_BLENDERS = {"trixie": ("4.3.2", "3.13"), "sid": ("5.2.2", "3.14")}
# Every Python a tested Blender runs on: the bundled compiled wheels must cover each (test_install.py).
TESTED_PYTHON_LINES = sorted(
    {python for _venv, python in ENVIRONMENTS.values()}
    | {python for _version, python in DISTRIBUTION_BLENDERS.values()}
)


def pytest_generate_tests(metafunc):
    """Tests taking `blender` run on FULL_LINES, those marked `smoke` on every line, those marked
    `one_full_line` on ONE_FULL_LINE; the id names the line (test_x[blender5.3])."""
    if "blender" in metafunc.fixturenames:
        if metafunc.definition.get_closest_marker("smoke"):
            lines = list(ENVIRONMENTS)
        elif metafunc.definition.get_closest_marker("one_full_line"):
            lines = [ONE_FULL_LINE]
        else:
            lines = FULL_LINES
        metafunc.parametrize("blender", lines, indirect=True, ids=line_id)


def line_id(line):
    return f"blender{line}"


def blender_python(line):
    venv = ENVIRONMENTS[line][0]
    python = REPO / venv / "bin" / "python"
    if not python.exists():
        pytest.skip(f"no Blender {line} environment ({venv}); run tools/setup_blender.sh")
    return python


@pytest.fixture(scope="session")
def extension_zip(tmp_path_factory):
    """The Linux x64 zip (the last line build_extension.sh prints); the other platforms' zips,
    built by the same run, lie beside it in dist/. Built once per test run: under pytest -n the
    workers share a lock and a note of the zip in the run's common temporary folder, so that no
    worker rebuilds dist/ while another one's Blender installs from it."""
    if not (REPO / ".venv" / "bin" / "maturin").exists():
        pytest.skip("no .venv to build the core wheels with; run tools/setup.sh")
    shared = tmp_path_factory.getbasetemp()  # the run's folder (under -n: each worker's, in the run's)
    if os.environ.get("PYTEST_XDIST_WORKER"):
        shared = shared.parent
    with open(shared / "extension_zip.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        note = shared / "extension_zip.txt"
        if not note.exists():
            built = subprocess.run(
                ["bash", str(REPO / "tools" / "build_extension.sh")], cwd=REPO, capture_output=True, text=True
            )
            assert built.returncode == 0, f"build_extension.sh failed:\n{built.stdout}\n{built.stderr}"
            note.write_text(str(Path(built.stdout.strip().splitlines()[-1]).resolve()))
        return Path(note.read_text())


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
        env = {
            "BLENDER_USER_RESOURCES": str(self.user_resources),
            "PYTHONNOUSERSITE": "1",
            "PYTHONPATH": os.pathsep.join([str(folder), str(REPO)]),
        }
        runner_args = [*(["--install"] if install else []), scenario.__module__, scenario.__name__, json.dumps(args)]
        command, env = self.command(runner_args, env)
        return subprocess.run(command, env=env, capture_output=True, text=True, timeout=SESSION_TIMEOUT_S)

    def command(self, runner_args, env):
        """The command line and environment that run session_runner.py with runner_args and env
        added: here the bpy module's Python (test_distribution_blender.py runs a Blender binary)."""
        return [str(self.python), str(RUNNER), *runner_args], dict(os.environ, **env)

    def run(self, scenario, *, install=False, **args):
        """The JSON result of scenario(**args) run in a new Blender session; it must succeed."""
        return self.run_with_console(scenario, install=install, **args)[0]

    def run_with_console(self, scenario, *, install=False, **args):
        """run's result, and what the session printed (stdout, then stderr), as a user's console shows it."""
        done = self.session(scenario, install=install, **args)
        log = (
            f"Blender {self.line} {scenario.__name__} (exit {done.returncode}):\n"
            f"{done.stdout[-6000:]}\n{done.stderr[-6000:]}"
        )
        results = [line for line in done.stdout.splitlines() if line.startswith(RESULT_MARKER)]
        assert done.returncode == 0 and results, log
        return json.loads(results[-1][len(RESULT_MARKER) :]), done.stdout + done.stderr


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
        "version": bpy.app.version_string,
        "python": f"{sys.version_info.major}.{sys.version_info.minor}",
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


@pytest.fixture
def blender(request, extension_zip, tmp_path_factory):
    """The Blender line of the test's id (pytest_generate_tests), with the extension installed."""
    return installed_line(request.param, extension_zip, tmp_path_factory)
