#!/usr/bin/env bash
# Fuzzes the core (native/fuzz, cargo-fuzz with libFuzzer) for a fixed time, shared by its
# targets: mesh construction and rendering (mesh_render) and the VTK file reader
# (vtk_files): tools/fuzz.sh [seconds, default 60]. A finding (a panic, a hang over 30 s,
# an out-of-bounds read under the address sanitizer) fails the script and leaves the input
# in native/fuzz/artifacts/<target>/. The corpus each grows is kept in native/fuzz/corpus/
# (ignored by git), so each run goes on from the last. The inputs in native/fuzz/seeds/
# (committed: past findings, and files VTK's writers wrote) are replayed first, on their
# own: mixed into the corpus, a slow one draws the fuzzer's mutations and starves the search.
set -euo pipefail
cd "$(dirname "$0")/../native/fuzz"
seconds="${1:-60}"
if ! rustup run nightly rustc --version >/dev/null 2>&1; then
    echo "fuzz: installing the nightly Rust toolchain (cargo-fuzz needs it)"
    rustup toolchain install nightly --profile minimal
fi
if ! cargo fuzz --version >/dev/null 2>&1; then
    echo "fuzz: installing cargo-fuzz"
    cargo install cargo-fuzz --locked --version 0.13.2
fi
targets=(mesh_render vtk_files)
share=$(( seconds / ${#targets[@]} ))
for target in "${targets[@]}"; do
    mkdir -p "corpus/$target"
    echo "== fuzz: replaying the seeds of $target"
    cargo +nightly fuzz run "$target" "seeds/$target"/* -- -timeout=30 -rss_limit_mb=2048
    echo "== fuzz: $target for ${share} s"
    cargo +nightly fuzz run "$target" "corpus/$target" -- \
        -max_total_time="$share" -timeout=30 -rss_limit_mb=2048 -max_len=4096 -print_final_stats=1
done
