#!/usr/bin/env bash
# Runs every test from a fresh machine: sets up the core, then the crate's own tests,
# the core and reader tests (pytest), then the Blender extension's tests on each Blender
# line (real bpy wheels, the real extension zip).
set -euo pipefail
cd "$(dirname "$0")/.."

tools/setup.sh
echo "== cargo test (native/)"
cargo test --release --quiet --manifest-path native/Cargo.toml
echo "== pytest: core and readers"
.venv/bin/python -m pytest -q tests --ignore=tests/blender
echo "== Blender extension"
tools/setup_blender.sh
tools/build_extension.sh
for venv in .venv-bpy50 .venv-bpy51 .venv-bpy42; do
    echo "== pytest: tests/blender with $venv"
    "$venv/bin/python" -m pytest -q tests/blender
done
