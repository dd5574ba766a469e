#!/usr/bin/env bash
# Fuzzes the core's mesh construction and rendering (native/fuzz, cargo-fuzz with
# libFuzzer) for a fixed time: tools/fuzz.sh [seconds, default 60]. A finding (a panic, a
# hang over 30 s, an out-of-bounds read under the address sanitizer) fails the script and
# leaves the input in native/fuzz/artifacts/mesh_render/. The corpus it grows is kept in
# native/fuzz/corpus/ (ignored by git), so each run goes on from the last. The inputs of
# past findings (native/fuzz/seeds/, committed) are replayed first, on their own: mixed
# into the corpus, a slow one draws the fuzzer's mutations and starves the search.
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
mkdir -p corpus/mesh_render
echo "== fuzz: replaying the inputs of past findings"
cargo +nightly fuzz run mesh_render seeds/mesh_render/* -- -timeout=30 -rss_limit_mb=2048
echo "== fuzz: mesh_render for ${seconds} s"
cargo +nightly fuzz run mesh_render corpus/mesh_render -- \
    -max_total_time="$seconds" -timeout=30 -rss_limit_mb=2048 -max_len=4096 -print_final_stats=1
