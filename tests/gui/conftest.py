"""The window session each tests/gui test judges: one per Debian Blender, shared by the
colour and check tests (gui_session.py runs it). The next Debian Blender's session is started
while this one runs check 6, to run its own checks once this one has ended (gui_session.Session)."""

from pathlib import Path

import pytest

from gui_session import SUITES, Session

_gated = {}  # suite: its Session, started by the session before it


@pytest.fixture(scope="session", params=sorted(SUITES), ids=lambda suite: f"blender{SUITES[suite][0]}")
def window_run(request, tmp_path_factory):
    """(the session's folder, frames.json, checks.json) of one Debian Blender's window session."""
    suite = request.param
    session = _gated.pop(suite, None) or Session(suite, Path(tmp_path_factory.mktemp(f"window-{suite}")))
    later = sorted(SUITES)[sorted(SUITES).index(suite) + 1 :]
    wanted = {item.callspec.params.get("window_run") for item in request.session.items if hasattr(item, "callspec")}
    following = None
    if later and later[0] in wanted:
        session.until_robust_phase()
        try:
            following = Session(later[0], Path(tmp_path_factory.mktemp(f"window-{later[0]}")), gated=True)
        except pytest.skip.Exception:
            pass  # its own fixture skips, saying why
        else:
            _gated[later[0]] = following
            request.config.add_cleanup(following.kill)  # a run stopped before it is judged
    try:
        frames, checks, seconds = session.result()
    finally:
        if following is not None:
            following.go()
    print(f"\n{suite}: window session {seconds:.0f} s")
    return session.out, frames, checks
