#!/usr/bin/env bash
# Runs every test from a fresh machine: sets up the core and the Blender environments,
# runs the crate's own tests and a minute of fuzzing (tools/fuzz.sh), then one pytest run
# over the core, the readers and the Blender extension (each Blender line in its own
# subprocess, from the real zip).
set -euo pipefail
cd "$(dirname "$0")/.."

tools/setup.sh
# VTK and an off-screen OpenGL, for the benchmark's smoke test (tests/test_bench_quick.py).
VTK_DEFAULT_OPENGL_WINDOW=$(tools/setup_bench.sh)
export VTK_DEFAULT_OPENGL_WINDOW
tools/setup_blender.sh
echo "== cargo test (native/)"
cargo test --release --quiet --manifest-path native/Cargo.toml
tools/fuzz.sh 60
echo "== pytest: core, readers, Blender extension"
.venv/bin/python -m pytest -q tests
