#!/usr/bin/env bash
# Runs the whole benchmark from a fresh machine and regenerates docs/BENCHMARKS.md, its
# charts and bench/results.json (docs/BENCHMARKS.md says what is measured and how):
#   tools/bench.sh                      # full: about half an hour on 2 cores
#   tools/bench.sh --quick              # a few minutes
#   tools/bench.sh --quick --out-dir D  # results, report and charts into D instead
# Other options go to python -m bench.run_all (see its --help).
set -euo pipefail
cd "$(dirname "$0")/.."

tools/setup.sh
VTK_DEFAULT_OPENGL_WINDOW=$(tools/setup_bench.sh)
export VTK_DEFAULT_OPENGL_WINDOW
echo "bench: VTK renders off-screen through $VTK_DEFAULT_OPENGL_WINDOW"
exec .venv/bin/python -m bench.run_all --command "tools/bench.sh $*" "$@"
