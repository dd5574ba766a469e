#!/usr/bin/env bash
# Creates the virtual environments the Blender tests run in, one per Blender line, each with the
# `bpy` module wheel from PyPI plus what the tests use (numpy, pytest, OpenEXR, meshio):
#   .venv-bpy53  Python 3.13 + bpy 5.3.1  (the current release: full suite)
#   .venv-bpy52  Python 3.13 + bpy 5.2.6  (the newest LTS: full suite)
#   .venv-bpy45  Python 3.11 + bpy 4.5.18 (the previous LTS: smoke tests)
#   .venv-bpy42  Python 3.11 + bpy 4.2.23 (the minimum the manifest claims: smoke tests)
# Which tests run on which line: tests/blender/conftest.py (FULL_LINES) and docs/MANUAL.md (Supported versions).
# Idempotent: an environment whose bpy already has the wanted version is left alone.
# Usage: tools/setup_blender.sh [53|52|45|42 ...]   (default: all four)
set -euo pipefail
cd "$(dirname "$0")/.."

PY311=${PY311:-/root/.pyenv/versions/3.11.7/bin/python}
PY313=${PY313:-/root/.pyenv/versions/3.13.0/bin/python}
TEST_PACKAGES=(numpy pytest OpenEXR==3.5.3 meshio==5.3.5)

setup_venv() {  # dir python bpy_version
    local dir=$1 python=$2 bpy_version=$3
    if [ -x "$dir/bin/python" ] &&
       "$dir/bin/python" -c "import importlib.metadata as m, sys; sys.exit(m.version('bpy') != '$bpy_version')" 2>/dev/null &&
       "$dir/bin/python" -c "import numpy, pytest, OpenEXR, meshio" 2>/dev/null; then
        echo "$dir: bpy $bpy_version ready"
        return
    fi
    if ! command -v "$python" >/dev/null; then
        echo "$dir: $python not found, skipped (set PY311/PY313)" >&2
        return
    fi
    echo "$dir: installing bpy $bpy_version with $python"
    "$python" -m venv "$dir"
    "$dir/bin/python" -m pip install --quiet --upgrade pip
    # bpy pins the numpy it was built against; install it first so the test packages keep that numpy.
    "$dir/bin/python" -m pip install --quiet "bpy==$bpy_version"
    "$dir/bin/python" -m pip install --quiet "${TEST_PACKAGES[@]}" \
        "numpy==$("$dir/bin/python" -c 'import importlib.metadata as m; print(m.version("numpy"))')"
}

lines=("$@")
[ ${#lines[@]} -eq 0 ] && lines=(53 52 45 42)
for line in "${lines[@]}"; do
    case $line in
        53) setup_venv .venv-bpy53 "$PY313" 5.3.1 ;;
        52) setup_venv .venv-bpy52 "$PY313" 5.2.6 ;;
        45) setup_venv .venv-bpy45 "$PY311" 4.5.18 ;;
        42) setup_venv .venv-bpy42 "$PY311" 4.2.23 ;;
        *) echo "unknown Blender line $line (53, 52, 45 or 42)" >&2; exit 2 ;;
    esac
done
