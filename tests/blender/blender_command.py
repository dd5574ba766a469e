"""A stand-in for the `blender` binary on a render farm's command lines (test_tiles.py runs the
OpenJD template through it): the bpy module has no command line of its own, so this does, in
their order, what Blender does with the arguments farm jobs use: `-b FILE`, `--factory-startup`
(nothing to do: the sandbox has no startup file), `--addons A,B`, `-E ENGINE`, `-o PATH`,
`-f FRAME` (the animation render of that one frame, as Blender's -f), `-a`,
`--python-exit-code N` and `--python-expr CODE`. What follows `--` is left to scripts in
sys.argv, as Blender leaves it. Run by the bpy environment's Python with the extension's
sandbox (conftest.BlenderLine's environment).
"""

import glob
import os
import sys
import traceback

import bpy  # first: it puts Blender's own modules (addon_utils...) on the path

import addon_utils


def _bundled_site_packages():
    """The site-packages of the Python a Blender binary bundles (OpenImageIO's bindings are
    there): a binary has it on sys.path, the bpy module does not."""
    found = glob.glob(os.path.join(bpy.utils.resource_path("LOCAL"), "python", "lib", "python*", "site-packages"))
    return found[:1]


def main(argv):
    sys.argv = [sys.argv[0], *argv]
    sys.path += _bundled_site_packages()
    ours = argv[: argv.index("--")] if "--" in argv else argv
    exit_code = 0
    i = 0
    while i < len(ours):
        arg, value = ours[i], ours[i + 1] if i + 1 < len(ours) else None
        i += 1
        if arg == "-b":
            if value is not None and not value.startswith("-"):
                bpy.ops.wm.open_mainfile(filepath=value)
                i += 1
        elif arg == "--factory-startup":
            pass
        elif arg == "--addons":
            for name in value.split(","):
                addon_utils.enable(name, default_set=True)
            i += 1
        elif arg == "-E":
            bpy.context.scene.render.engine = value
            i += 1
        elif arg == "-o":
            bpy.context.scene.render.filepath = value
            i += 1
        elif arg == "-f":
            scene = bpy.context.scene
            scene.frame_start = scene.frame_end = int(value)
            _render_animation()
            i += 1
        elif arg == "-a":
            _render_animation()
        elif arg == "--python-exit-code":
            exit_code = int(value)
            i += 1
        elif arg == "--python-expr":
            try:
                exec(compile(value, "<string>", "exec"), {"__name__": "__main__"})
            except SystemExit:
                raise
            except Exception:
                traceback.print_exc()
                sys.exit(exit_code)
            i += 1
        else:
            sys.exit(f"blender_command.py: unsupported argument {arg!r}")


def _render_animation():
    try:
        bpy.ops.render.render(animation=True)
    except RuntimeError as error:
        # Blender prints the error and exits non-zero; the frame's file is not written.
        print(error, file=sys.stderr)
        sys.exit(1)


if __name__ == "__main__":
    main(sys.argv[1:])
