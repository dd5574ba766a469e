#!/usr/bin/env bash
# Builds the Blender extension zip, dist/cellcast-<version>-linux_x64.zip, and validates it.
#
# wheels/ must end up holding every wheel blender_manifest.toml lists: the core wheel that
# tools/setup.sh builds, plus the pure-Python readers' wheels (meshio and its dependencies, minus
# numpy, which Blender bundles), downloaded here once. Blender's extension CLI comes from the
# `bpy` wheel of a Blender test environment (tools/setup_blender.sh), so no Blender binary is needed.
#
# Usage: tools/build_extension.sh            (BLENDER_EXT_PYTHON picks the environment's python)
set -euo pipefail
cd "$(dirname "$0")/.."

READER_WHEELS=(meshio==5.3.5 rich==15.0.0 markdown-it-py==4.3.0 mdurl==0.1.2 pygments==2.21.0)

python=${BLENDER_EXT_PYTHON:-}
if [ -z "$python" ]; then
    for venv in .venv-bpy50 .venv-bpy51 .venv-bpy42; do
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

mkdir -p wheels dist
if ! ls wheels/cellcast_core-*.whl >/dev/null 2>&1; then
    echo "error: no core wheel in wheels/ (wheels/cellcast_core-*.whl); build it with tools/setup.sh" >&2
    exit 1
fi
for spec in "${READER_WHEELS[@]}"; do
    name=${spec%%==*}; version=${spec##*==}
    if ! ls "wheels/${name//-/_}-${version}-"*.whl >/dev/null 2>&1; then
        "$python" -m pip download --quiet --no-deps --only-binary=:all: --dest wheels "$spec"
    fi
done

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

"$python" "$cli" validate .
"$python" "$cli" build --source-dir . --output-dir dist --split-platforms
version=$("$python" -c 'import tomllib; print(tomllib.load(open("blender_manifest.toml", "rb"))["version"])')
zip=dist/cellcast-$version-linux_x64.zip
"$python" "$cli" validate "$zip"
echo "$zip"
