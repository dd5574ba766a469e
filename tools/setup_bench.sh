#!/usr/bin/env bash
# Sets up what the benchmark needs beyond the core (run tools/setup.sh first): VTK into
# .venv (tools/requirements-bench.txt) and an off-screen OpenGL for VTK's mappers, EGL or
# else OSMesa, installing libosmesa6 where it may. Prints the VTK window class that works,
# for VTK_DEFAULT_OPENGL_WINDOW; messages go to stderr. Fails when VTK cannot render.
set -euo pipefail
cd "$(dirname "$0")/.."

if ! cmp -s tools/requirements-bench.txt .venv/.bench-requirements-installed 2>/dev/null; then
    echo "bench setup: installing tools/requirements-bench.txt (VTK) into .venv" >&2
    .venv/bin/python -m pip install --quiet -r tools/requirements-bench.txt >&2
    cp tools/requirements-bench.txt .venv/.bench-requirements-installed
fi

# A bare machine may have neither EGL nor OSMesa; OSMesa is one package away where we may
# install packages.
window=$(.venv/bin/python -m bench.vtk_peer --probe || true)
if [ "$window" = none ] || [ -z "$window" ]; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
        echo "bench setup: no off-screen OpenGL for VTK; installing libosmesa6" >&2
        apt-get update -qq >&2 && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libosmesa6 >&2
        window=$(.venv/bin/python -m bench.vtk_peer --probe || true)
    fi
fi
if [ "$window" = none ] || [ -z "$window" ]; then
    echo "bench setup: VTK cannot render off-screen here. Install OSMesa (apt-get install libosmesa6)" \
         "or an EGL driver (libegl1 with Mesa), or name a working window class in" \
         "VTK_DEFAULT_OPENGL_WINDOW, then run again." >&2
    exit 1
fi
echo "$window"
