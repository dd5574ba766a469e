"""One real Blender window session per Debian Blender (tools/setup_debian_blender.sh's roots,
under Xvfb): viewport_window.py runs the colour cases, the cage and window_checks.py's checks
in it, and leaves its screenshots and measurements in a folder; the tests judge them. The
sessions overlap where neither measures the UI's timing (Session)."""

import json
import os
import subprocess
import time
import zipfile
from pathlib import Path

import pytest

from fixtures.volume_files import write_bad_cells, write_gradient_cube

REPO = Path(__file__).resolve().parents[2]
CHROOT = REPO / "tools" / "debian_chroot.sh"
# {Debian suite: (its Blender, its Python's wheel tag, the X display its Xvfb gets)}
SUITES = {"trixie": ("4.3.2", "cp313", 93), "sid": ("5.2.2", "cp314", 94)}
# The suite whose session also runs check 5 (errors: the reason the add-on's Python reports, and
# the preview it stops drawing, the same code on both versions) and takes docs/viewport_rendered.png
# (a picture, judged by no test); every other check runs on both (Blender's own drawing, colour
# management, event loop and threads differ between versions). About 20 s less in the other's session.
ONE_LINE = "sid"
SCREEN = (1280, 800)
CASES = [
    {"name": "standard", "view_transform": "Standard"},
    {"name": "filmic_look", "view_transform": "Filmic", "look": "Medium High Contrast"},
    {"name": "agx_punchy", "view_transform": "AgX", "look": "AgX - Punchy"},
    {"name": "orange_world", "view_transform": "AgX", "world": [0.8, 0.3, 0.05], "strength": 1.5},
    {"name": "exposure_gamma", "view_transform": "Standard", "exposure": 0.7, "gamma": 1.3},
]
SESSION_TIMEOUT_S = 400
# Files in a session's folder: its viewport_window.py writes ROBUST_PHASE when it reaches check 6;
# a gated session waits for GO before check 1 (Session).
ROBUST_PHASE, GO = "robust_phase", "go"


def debian_root(suite):
    if os.geteuid() != 0:
        pytest.skip("window tests need root (chroot into the Debian root)")
    if not CHROOT.exists():
        pytest.skip("no tools/debian_chroot.sh (it comes with tools/setup_debian_blender.sh)")
    root = Path(subprocess.run([str(CHROOT), "--where", suite], capture_output=True, text=True).stdout.strip())
    if not (root / ".cellcast-packages").exists():
        pytest.skip(f"no Debian {suite} root in {root}; run tools/setup_debian_blender.sh {suite}")
    # lexists: `import` is a link through /etc/alternatives, absolute inside the root.
    missing = [tool for tool in ("Xvfb", "xdotool", "import") if not os.path.lexists(root / "usr" / "bin" / tool)]
    if missing:
        pytest.skip(
            f"the Debian {suite} root in {root} lacks {', '.join(missing)}; run tools/setup_debian_blender.sh {suite}"
        )
    return root


class Session:
    """The window session of `suite`'s Blender, started into `out`. With `gated`, it runs
    Blender's start, the install and the colour cases (which wait for their images however long
    they take) at once, and checks 1-6 (the UI's timing among them) only once go() is called,
    after the session before it has ended; the session before starts it when it reaches check 6
    (viewport_window.py's ROBUST_PHASE file), whose measurements are its own process's CPU
    time and threads, which a second Blender beside it does not change."""

    def __init__(self, suite, out, gated=False):
        self.suite, self.out = suite, out
        version, python_tag, display = SUITES[suite]
        debian_root(suite)
        built = subprocess.run(
            ["bash", str(REPO / "tools" / "build_extension.sh")], cwd=REPO, capture_output=True, text=True
        )
        assert built.returncode == 0, f"build_extension.sh failed:\n{built.stdout}\n{built.stderr}"
        zip_path = Path(built.stdout.strip().splitlines()[-1]).resolve()
        h5py = [n for n in zipfile.ZipFile(zip_path).namelist() if "/h5py-" in n]
        if h5py and not any(f"-{python_tag}-" in n for n in h5py):
            # Blender refuses an extension whose wheels leave out its Python.
            pytest.skip(f"the zip has no h5py wheel for Blender {version}'s Python ({python_tag})")
        work = out / "zip"
        work.mkdir()
        (work / zip_path.name).write_bytes(zip_path.read_bytes())
        vtu = write_gradient_cube(out / "cube.vtu", 1.0, n=6)
        write_bad_cells(out / "bad_cells.vtu")  # window_checks.py's BAD_MESH
        go = out / GO if gated else "-"
        script = (
            f"Xvfb :{display} -screen 0 {SCREEN[0]}x{SCREEN[1]}x24 >/dev/null 2>&1 & xvfb=$!; sleep 2; "
            f"timeout {SESSION_TIMEOUT_S - 60} blender -p 0 0 {SCREEN[0]} {SCREEN[1]} --factory-startup "
            f"--python {Path(__file__).parent / 'viewport_window.py'} -- "
            f"{work / zip_path.name} {out} '{json.dumps(CASES)}' {vtu} {int(suite == ONE_LINE)} {go} {out / ROBUST_PHASE} "
            f"> {out / 'blender.log'} 2>&1; rc=$?; kill $xvfb; exit $rc"
        )
        self.started = time.monotonic()
        command = [str(CHROOT), "--bind", str(out), "--bind", str(Path(__file__).parent)]
        command += ["--env", f"DISPLAY=:{display}", "--env", f"BLENDER_USER_RESOURCES={out / 'user'}"]
        self.process = subprocess.Popen(
            [*command, suite, "bash", "-c", script], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
        )

    def until_robust_phase(self):
        """Until the session reaches check 6 (or ends)."""
        while not (self.out / ROBUST_PHASE).exists() and self.process.poll() is None:
            time.sleep(0.5)

    def go(self):
        (self.out / GO).touch()

    def kill(self):
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait()

    def result(self):
        """(frames.json, checks.json, seconds) once the session has ended."""
        try:
            returncode = self.process.wait(timeout=SESSION_TIMEOUT_S - (time.monotonic() - self.started))
        except subprocess.TimeoutExpired:
            self.kill()
            raise
        seconds = time.monotonic() - self.started
        error = self.out / "error.txt"
        log = self.out / "blender.log"
        assert not error.exists(), error.read_text() + "\n" + log.read_text()[-3000:]
        assert returncode == 0, f"Blender failed:\n{log.read_text()[-3000:]}"
        frames, checks = (json.loads((self.out / name).read_text()) for name in ("frames.json", "checks.json"))
        return frames, checks, seconds
