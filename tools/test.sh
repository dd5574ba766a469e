#!/usr/bin/env bash
# Runs every test from a fresh machine: sets up the core and the Blender environments,
# runs the crate's own tests and a minute of fuzzing (tools/fuzz.sh), then one pytest run
# over the core, the readers and the Blender extension (each Blender line in its own
# subprocess, from the real zip; the lines and their tests: docs/MANUAL.md, Supported versions).
set -euo pipefail
cd "$(dirname "$0")/.."

tools/setup.sh
# VTK and an off-screen OpenGL, for the benchmark's smoke test (tests/test_bench_quick.py).
VTK_DEFAULT_OPENGL_WINDOW=$(tools/setup_bench.sh)
export VTK_DEFAULT_OPENGL_WINDOW
tools/setup_blender.sh
# Debian's own Blender builds (4.3.2 on Python 3.13, 5.2.2 on 3.14) in chroots made once per machine
# (about 3 minutes the first time for both, then a no-op); where they cannot be made (no root, no Debian
# archive), tests/blender/test_distribution_blender.py skips, saying why.
tools/setup_debian_blender.sh || echo "== Debian's Blender roots not made: their tests will skip"
echo "== rustfmt --check (native/, native/fuzz/)"
cargo fmt --check --manifest-path native/Cargo.toml
cargo fmt --check --manifest-path native/fuzz/Cargo.toml
echo "== cargo test (native/)"
cargo test --release --quiet --manifest-path native/Cargo.toml
tools/fuzz.sh 60
echo "== pytest: core, readers, Blender extension"
.venv/bin/python -m pytest -q --durations=15 tests --ignore=tests/gui
# The manual's viewport checks in real windows (docs/MANUAL.md): one session per Debian Blender (about 2 minutes
# each); skipped, saying why, without root or the Debian roots.
echo "== pytest: real Blender windows (tests/gui)"
.venv/bin/python -m pytest -q -rs --durations=15 tests/gui
