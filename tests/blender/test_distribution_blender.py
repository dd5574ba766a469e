"""Linux distributions' own Blender builds, on their system's Python and its numpy: Debian's
4.3.2 (trixie, Python 3.13) and 5.2.2 LTS (sid, Python 3.14), each the real binary in a Debian
root made by tools/setup_debian_blender.sh and run through tools/debian_chroot.sh. Smoke tests:
the zip from tools/build_extension.sh installs with Blender's own command line, the add-on
loads its bundled wheels for that Python, and F12 in the background matches the closed form."""

import math
import os
import subprocess

import numpy as np
import pytest

from conftest import DISTRIBUTION_BLENDERS, REPO, RUNNER, BlenderLine
from exr_files import read_channels
from fixtures.volume_files import write_cube
from test_render import DENSITY, OPACITY, render_cube

CHROOT = REPO / "tools" / "debian_chroot.sh"


class DebianBlender(BlenderLine):
    """Debian's Blender binary in its root, the extension installed in a sandboxed user
    directory; the repository and pytest's temporary folders (the sandbox, each test's
    tmp_path) are bound into the root at their paths."""

    def __init__(self, suite, user_resources, temporary):
        super().__init__(f"debian-{suite}", None, user_resources)
        self.suite = suite
        self.binds = [REPO, temporary]

    def chroot(self, *command, env=()):
        flags = [flag for path in self.binds for flag in ("--bind", str(path))]
        flags += [flag for pair in env for flag in ("--env", pair)]
        return [str(CHROOT), *flags, self.suite, *command]

    def command(self, runner_args, env):
        blender = [
            "blender",
            "-b",
            "--python-use-system-env",
            "--python-exit-code",
            "1",
            "--python",
            str(RUNNER),
            "--",
            *runner_args,
        ]
        return self.chroot(*blender, env=[f"{name}={value}" for name, value in env.items()]), dict(os.environ)

    def extension_command(self, *args):
        """`blender --command extension ARGS` (Blender's extension command line); its output."""
        done = subprocess.run(
            self.chroot(
                "blender", "--command", "extension", *args, env=[f"BLENDER_USER_RESOURCES={self.user_resources}"]
            ),
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert done.returncode == 0, f"{self.line}: extension {args[0]} failed:\n{done.stdout}\n{done.stderr}"
        return done.stdout + done.stderr


def skip_unless_made(suite):
    if os.geteuid() != 0:
        pytest.skip(f"Debian's Blender ({suite}) runs in a chroot: needs root")
    done = subprocess.run([str(CHROOT), suite, "true"], capture_output=True, text=True)
    if done.returncode == 2:  # the root is not made: the script says where and how
        pytest.skip(
            f"Blender {DISTRIBUTION_BLENDERS[suite][0]}: {done.stderr.strip()} (it needs root, debootstrap "
            f"and Debian's archive within reach)"
        )
    assert done.returncode == 0, done.stderr


@pytest.fixture(scope="module", params=DISTRIBUTION_BLENDERS, ids=lambda suite: f"debian-{suite}")
def debian_blender(request, extension_zip, tmp_path_factory):
    skip_unless_made(request.param)
    blender = DebianBlender(
        request.param, tmp_path_factory.mktemp(f"debian-{request.param}-user"), tmp_path_factory.getbasetemp()
    )
    # As the manual (docs/MANUAL.md) tells users.
    blender.install_output = blender.extension_command("install-file", "-r", "user_default", "-e", str(extension_zip))
    return blender


def versions():
    """(In Blender) Blender's version, its Python, and where numpy comes from."""
    import sys

    import bpy
    import numpy

    return {
        "version": bpy.app.version_string,
        "python": f"{sys.version_info.major}.{sys.version_info.minor}",
        "numpy": numpy.__file__,
    }


def test_installs_on_the_systems_python_and_numpy(debian_blender, extension_zip):
    assert 'Installed "cellcast"' in debian_blender.install_output, debian_blender.install_output
    assert "Success" in debian_blender.extension_command("validate", str(extension_zip)), "Blender's own validator"
    found = debian_blender.run(versions)
    version, python = DISTRIBUTION_BLENDERS[debian_blender.suite]
    assert found["version"].startswith(version) and found["python"] == python, found
    assert found["numpy"].startswith("/usr/lib/python3/"), f"the distribution's python3-numpy: {found['numpy']}"


def hdf5_round_trip(path):
    """(In Blender) The bundled h5py writes and reads back a small file; where it came from, or its error."""
    import h5py
    import numpy

    with h5py.File(path, "w") as f:
        f["x"] = numpy.arange(5.0)
    with h5py.File(path) as f:
        return {"h5py": h5py.__file__, "hdf5": h5py.version.hdf5_version, "x": f["x"][:].tolist()}


# Debian's 4.3.2 links the system's libhdf5 (1.14.5, through its OpenVDB/Alembic libraries); the
# bundled h5py's modules then bind to its symbols instead of those of the HDF5 (2.0.0) in their
# wheel and fail at import ("Not a datatype"). Known, not fixed yet: a strict xfail, so a fix shows.
HDF5_CLASH = {"trixie"}


def suites_marking_the_clash():
    return [
        pytest.param(
            suite,
            marks=[pytest.mark.xfail(strict=True, reason="the system's libhdf5 is loaded")]
            if suite in HDF5_CLASH
            else [],
        )
        for suite in DISTRIBUTION_BLENDERS
    ]


@pytest.mark.parametrize(
    "debian_blender", suites_marking_the_clash(), indirect=True, ids=lambda suite: f"debian-{suite}"
)
def test_bundled_h5py_for_its_python(debian_blender, tmp_path):
    found = debian_blender.run(hdf5_round_trip, path=str(tmp_path / "x.h5"))
    assert "/extensions/" in found["h5py"], f"the zip's h5py: {found['h5py']}"
    assert found["x"] == [0.0, 1.0, 2.0, 3.0, 4.0]


def import_volume(path):
    """(In Blender) File > Import of a volume file: the fields it found, or Blender's error report."""
    import bpy

    try:
        bpy.ops.cellcast.import_volume(filepath=path)
    except RuntimeError as error:
        return {"error": str(error).strip()}
    return {"fields": sorted(f.name for f in bpy.context.object.cellcast.fields)}


@pytest.mark.parametrize(
    "kind, fields",
    [
        ("CGNS", ["f"]),
        ("MED", ["pressure", "temperature", "velocity_magnitude", "velocity_x", "velocity_y", "velocity_z"]),
    ],
)
def test_hdf5_formats_import_or_say_why_they_cannot(debian_blender, tmp_path, kind, fields):
    """Where the bundled h5py loads, CGNS (our reader) and MED (meshio's) files import; where it
    cannot (HDF5_CLASH), the import is an error naming the file and the reason, not a traceback
    nor a file called corrupt."""
    # Imported here: Blender imports this module too, and h5py fails there in HDF5_CLASH.
    from fixtures.cgns_files import write_tets_and_hexes
    from fixtures.volume_files import write_tets

    path = tmp_path / f"volume.{kind.lower()}"
    if kind == "CGNS":
        write_tets_and_hexes(path)
    else:
        write_tets(path)
    found = debian_blender.run(import_volume, path=str(path))
    if debian_blender.suite in HDF5_CLASH:
        assert found["error"].endswith(
            f"{path}: reading {kind} needs the Python module h5py, which fails to load in "
            f"this Blender (ValueError: Not a datatype (not a datatype)); this Blender has "
            f"another HDF5 library loaded, which the bundled h5py cannot work with"
        ), found
    else:
        assert found == {"fields": fields}


def test_f12_matches_the_closed_form(debian_blender, tmp_path):
    # test_render.py's constant cube, [-1, 1]^3 under an orthographic camera looking down -Z:
    # a chord of 2, so alpha = 1 - exp(-opacity * density * 2) = 1 - exp(-0.8) = 0.5507, and
    # the colour (premultiplied white) equals it.
    done = debian_blender.run(
        render_cube,
        cube_path=write_cube(tmp_path / "cube.vtu"),
        out_path=str(tmp_path / "cube"),
        scale=[1.0, 1.0, 1.0],
        location=[0.0, 0.0, 0.0],
        opacity=OPACITY,
        density=DENSITY,
    )
    channels = read_channels(done["exr"])
    layer = done["view_layer"]
    expected = 1.0 - math.exp(-OPACITY * DENSITY * 2.0)
    for channel in ("A", "R"):
        inside = channels[f"{layer}.Combined.{channel}"][14:34, 18:46]
        assert np.abs(inside - expected).max() <= 1.0 / 255.0, (channel, inside.min(), inside.max(), expected)
    assert np.all(channels[f"{layer}.Combined.A"][:, :12] == 0.0), "nothing outside the cube"
