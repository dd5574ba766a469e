#!/usr/bin/env bash
# Runs every test from a fresh machine: sets up the core and the Blender environments,
# runs the crate's own tests and a minute of fuzzing (tools/fuzz.sh), then one pytest run (a worker per core)
# over the core, the readers and the Blender extension (each Blender line in its own
# subprocess, from the real zip; the lines and their tests: docs/MANUAL.md, Supported versions).
set -euo pipefail
cd "$(dirname "$0")/.."

tools/setup.sh
# VTK and an off-screen OpenGL, for the benchmark's smoke test (tests/test_bench_quick.py).
VTK_DEFAULT_OPENGL_WINDOW=$(tools/setup_bench.sh)
export VTK_DEFAULT_OPENGL_WINDOW
# Debian's own Blender builds (4.3.2 on Python 3.13, 5.2.2 on 3.14) in chroots made once per machine
# (about 3 minutes the first time for both, then a no-op), made in the background while the crate is
# tested (mostly downloading; started after setup_bench.sh, whose apt-get would meet its own on the
# host); where they cannot be made (no root, no Debian archive), tests/blender/test_distribution_blender.py
# and tests/gui skip, saying why.
debian_log=$(mktemp)
tools/setup_debian_blender.sh >"$debian_log" 2>&1 &
debian_setup=$!
tools/setup_blender.sh
echo "== rustfmt --check (native/, native/fuzz/)"
cargo fmt --check --manifest-path native/Cargo.toml
cargo fmt --check --manifest-path native/fuzz/Cargo.toml
echo "== ruff (Python: format and lint, ruff.toml)"
.venv/bin/ruff format --check --quiet .
.venv/bin/ruff check --quiet .
echo "== clippy (native/)"
cargo clippy --release --quiet --all-targets --features python --manifest-path native/Cargo.toml -- -D warnings
echo "== cargo test (native/)"
cargo test --release --quiet --manifest-path native/Cargo.toml
tools/fuzz.sh 60
echo "== Debian's Blender roots (tools/setup_debian_blender.sh)"
wait "$debian_setup" || echo "== Debian's Blender roots not made: their tests will skip"
cat "$debian_log" && rm -f "$debian_log"
echo "== pytest: core, readers, Blender extension (a worker per core)"
.venv/bin/python -m pytest -q -n auto --durations=15 tests --ignore=tests/gui
# The manual's viewport checks in real windows (docs/MANUAL.md): one session per Debian Blender (about 2 minutes
# each); skipped, saying why, without root or the Debian roots.
echo "== pytest: real Blender windows (tests/gui)"
.venv/bin/python -m pytest -q -rs --durations=15 tests/gui
