#!/usr/bin/env bash
# Builds the Blender extension: one zip per platform blender_manifest.toml lists
# (dist/cellcast-<version>-<platform>.zip, Blender's --split-platforms build, each zip holding its
# platform's core wheel only and a manifest naming its platform), each validated by Blender's own
# validator. Prints the Linux x64 zip's path last (the one the Blender tests install).
#
# wheels/ must hold every wheel blender_manifest.toml lists: tools/build_wheels.sh (run here; a
# no-op when nothing changed) builds the core for each platform and fetches the readers' wheels.
# Blender's extension CLI comes from the `bpy` wheel of a Blender test environment
# (tools/setup_blender.sh), so no Blender binary is needed.
#
# Usage: tools/build_extension.sh            (BLENDER_EXT_PYTHON picks the environment's python)
set -euo pipefail
cd "$(dirname "$0")/.."

python=${BLENDER_EXT_PYTHON:-}
if [ -z "$python" ]; then
    for venv in .venv-bpy53 .venv-bpy52 .venv-bpy45 .venv-bpy42; do
        if [ -x "$venv/bin/python" ]; then python=$venv/bin/python; break; fi
    done
fi
if [ -z "$python" ]; then
    echo "error: no Blender test environment; run tools/setup_blender.sh first" >&2
    exit 1
fi
# Found without importing bpy (slow, and it replaces its own module attributes).
cli=$("$python" -c 'import glob, importlib.util, os; bpy_dir = importlib.util.find_spec("bpy").submodule_search_locations[0]; print(glob.glob(os.path.join(bpy_dir, "*", "scripts", "addons_core", "bl_pkg", "cli", "blender_ext.py"))[0])' 2>/dev/null) || {
    echo "error: $python has no bpy module with Blender's extension CLI; run tools/setup_blender.sh" >&2
    exit 1
}

mkdir -p dist
tools/build_wheels.sh >&2

# The manifest names each wheel: a rebuilt core with another version or tag must be listed there too.
missing=$("$python" - <<'PY'
import os, tomllib
with open("blender_manifest.toml", "rb") as f:
    print(" ".join(w for w in tomllib.load(f)["wheels"] if not os.path.isfile(w)))
PY
)
if [ -n "$missing" ]; then
    echo "error: blender_manifest.toml lists wheels that are not in wheels/: $missing" >&2
    echo "       (present: $(cd wheels && echo *.whl)); update the manifest's wheels list" >&2
    exit 1
fi

"$python" "$cli" validate . >&2
"$python" "$cli" build --source-dir . --output-dir dist --split-platforms >&2
read -r version platforms < <("$python" -c 'import tomllib; m = tomllib.load(open("blender_manifest.toml", "rb")); print(m["version"], " ".join(m["platforms"]))')
for platform in $platforms; do
    [ "$platform" = linux-x64 ] && continue
    "$python" "$cli" validate "dist/cellcast-$version-${platform//-/_}.zip" >&2
done
zip=dist/cellcast-$version-linux_x64.zip
"$python" "$cli" validate "$zip" >&2
echo "$zip"
