#!/usr/bin/env bash
# Renders the demo from a fresh machine: builds the core and the extension zip, sets up
# Blender 5.3 (the bpy module from PyPI), installs the extension into a sandboxed user
# directory and renders the generated demo volume to demo-out/cellcast_demo.exr (multilayer,
# with Depth and Cells passes) and demo-out/cellcast_demo.png; and, where ../shared/data has
# the room fire, demo-out/cellcast_scene.png (the fire in its room, composited over Cycles).
set -euo pipefail
cd "$(dirname "$0")/.."

tools/setup.sh
tools/setup_blender.sh 53
zip=$(tools/build_extension.sh | tail -n 1)
rm -rf demo-out/blender-user
mkdir -p demo-out/blender-user
BLENDER_USER_RESOURCES="$PWD/demo-out/blender-user" PYTHONNOUSERSITE=1 \
    .venv-bpy53/bin/python tools/demo.py "$zip" demo-out
