"""One Blender session of a test: `<venv python> session_runner.py [--install] MODULE FUNCTION JSON_ARGS`
(in a Blender binary: `blender -b --python-use-system-env --python session_runner.py -- ARGS`).

bpy renders one scene setup per process reliably, so every scenario runs in a fresh
process (conftest.py starts it, with BLENDER_USER_RESOURCES pointing at the sandbox the
extension zip was installed in and PYTHONPATH holding the test's folder and the repository
root). This imports the scenario's test module, enables the extension as Blender does for a
user who installed it (except with --install: that scenario installs it), calls
FUNCTION(**JSON_ARGS) and prints its JSON result as one line after RESULT_MARKER.
"""

import importlib
import json
import os
import sys
import traceback

import bpy  # first: it puts Blender's own modules (addon_utils...) on the path

import addon_utils

RESULT_MARKER = "CELLCAST_RESULT "
ADDON = "bl_ext.user_default.cellcast"


def main(argv):
    installing = argv[:1] == ["--install"]
    module_name, function_name, args = argv[installing:]
    scenario = getattr(importlib.import_module(module_name), function_name)
    if not installing:
        addon_utils.enable(ADDON, default_set=True)
    try:
        result = scenario(**json.loads(args))
    except Exception:
        traceback.print_exc()
        sys.exit(1)
    finally:
        # Leave Blender as a quit would: everything the add-on registered taken out again.
        if ADDON in bpy.context.preferences.addons:
            addon_utils.disable(ADDON, default_set=True)
    print(RESULT_MARKER + json.dumps(result), flush=True)
    if bpy.app.version < (4, 3, 0):
        # The bpy 4.2 module segfaults in interpreter finalization once a PropertyGroup class
        # with Python functions (methods, update callbacks) was registered, even after
        # unregistering it; the session's work is done and reported, so skip finalization.
        sys.stderr.flush()
        os._exit(0)


if __name__ == "__main__":
    # A Blender binary passes its whole command line: the runner's arguments follow "--".
    main(sys.argv[sys.argv.index("--") + 1 :] if "--" in sys.argv else sys.argv[1:])
