#!/usr/bin/env bash
# Sets up everything the core needs, from a fresh machine: the Python 3.11 virtual
# environment `.venv` with the build and test tools, and the core's abi3 wheels, built with
# maturin and zig (tools/build_wheels.sh: a real manylinux_2_28 tag on Linux, cross-built for
# Windows and macOS) into wheels/; the Linux x64 one is installed into .venv.
# Idempotent; rebuilds a wheel only when native/ changed.
set -euo pipefail
cd "$(dirname "$0")/.."

PY311=${PY311:-}
if [ -z "$PY311" ]; then
    for candidate in /root/.pyenv/versions/3.11*/bin/python3 "$(command -v python3.11 || true)"; do
        [ -x "$candidate" ] && PY311=$candidate && break
    done
fi
[ -n "$PY311" ] || { echo "setup: Python 3.11 not found (set PY311=/path/to/python3.11)" >&2; exit 1; }
command -v cargo >/dev/null || { echo "setup: cargo not found; install Rust (rustup) first" >&2; exit 1; }
# The test command's formatter and linter (a minimal rustup profile leaves them out).
if command -v rustup >/dev/null && ! { cargo fmt --version && cargo clippy --version; } >/dev/null 2>&1; then
    rustup component add rustfmt clippy
fi

if [ ! -x .venv/bin/python ]; then
    echo "setup: creating .venv with $PY311"
    "$PY311" -m venv .venv
fi
if ! cmp -s tools/requirements-dev.txt .venv/.requirements-installed 2>/dev/null; then
    .venv/bin/python -m pip install --quiet --upgrade pip
    .venv/bin/python -m pip install --quiet -r tools/requirements-dev.txt
    cp tools/requirements-dev.txt .venv/.requirements-installed
fi

# The core's wheel for every platform (cross-built; only linux-x64 is installed and run here)
# and the readers' wheels, rebuilt only when native/ changed. CELLCAST_PLATFORMS="linux-x64"
# limits it to the one this machine runs (the Blender tests' zip needs no other).
# shellcheck disable=SC2086
tools/build_wheels.sh ${CELLCAST_PLATFORMS:-}
wheel=$(ls wheels/cellcast_core-*-cp311-abi3-manylinux_2_28_x86_64.whl | head -n 1)
if ! .venv/bin/python -c "import cellcast_core" 2>/dev/null || [ "$wheel" -nt .venv/.core-installed ]; then
    .venv/bin/python -m pip install --quiet --force-reinstall --no-deps "$wheel"
    touch .venv/.core-installed
fi
echo "setup: core ready ($wheel)"
