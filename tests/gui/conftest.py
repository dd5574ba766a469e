"""The window session each tests/gui test judges: one per Debian Blender, shared by the
colour and check tests (gui_session.py runs it)."""

from pathlib import Path

import pytest

from gui_session import SUITES, run_session


@pytest.fixture(scope="session", params=sorted(SUITES), ids=lambda suite: f"blender{SUITES[suite][0]}")
def window_run(request, tmp_path_factory):
    """(the session's folder, frames.json, checks.json) of one Debian Blender's window session."""
    out = Path(tmp_path_factory.mktemp(f"window-{request.param}"))
    frames, checks, seconds = run_session(request.param, out)
    print(f"\n{request.param}: window session {seconds:.0f} s")
    return out, frames, checks
