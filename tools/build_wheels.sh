#!/usr/bin/env bash
# Fills wheels/ with every wheel the extension bundles, for every platform it claims:
#   - the core's abi3 wheel (one per platform, every Python from 3.11 on), built with maturin
#     and zig: natively for linux-x64, cross-compiled from this Linux machine for the others
#     (the Rust targets are added with rustup when missing). Rebuilt only when native/ changed.
#   - the readers' third-party wheels (meshio, and rich, which meshio imports; h5py, for the HDF5
#     formats: CGNS, netCDF-4 Exodus, and meshio's MED, XDMF, H5M), resolved with pip for each
#     platform and every Python line a supported Blender runs on; wheels/.resolved/ records the files each
#     (platform, Python) pair resolved to, for tests/test_platform_wheels.py.
# Needs .venv (maturin, zig): tools/setup.sh makes it and runs this script.
#
# Usage: tools/build_wheels.sh [PLATFORM...]    (default: all of them)
set -euo pipefail
cd "$(dirname "$0")/.."

# Blender platform -> Rust target, wheel platform tag.
declare -A TARGET=(
    [linux-x64]=x86_64-unknown-linux-gnu
    [linux-arm64]=aarch64-unknown-linux-gnu
    [windows-x64]=x86_64-pc-windows-gnu
    [macos-arm64]=aarch64-apple-darwin
    [macos-x64]=x86_64-apple-darwin
)
declare -A TAG=(
    [linux-x64]=manylinux_2_28_x86_64
    [linux-arm64]=manylinux_2_28_aarch64
    [windows-x64]=win_amd64
    [macos-arm64]=macosx_11_0_arm64
    [macos-x64]=macosx_10_12_x86_64
)
# Blender platform -> the platform pip resolves the readers' wheels for: the oldest system
# Blender 4.2 runs on (glibc 2.28, Windows 10, macOS 11.2; pip also accepts wheels for older
# ones): the core's tag, but on macos-x64, where h5py's Python 3.13 and 3.14 wheels ask for macOS 10.13, 10.15.
declare -A PIP_PLATFORM
for platform in "${!TAG[@]}"; do PIP_PLATFORM[$platform]=${TAG[$platform]}; done
PIP_PLATFORM[macos-x64]=macosx_11_0_x86_64
ALL_PLATFORMS=(linux-x64 linux-arm64 windows-x64 macos-arm64 macos-x64)
# Blender 4.2-5.0 run Python 3.11, 5.1+ 3.13, distributions' builds their system's (Debian's 5.2.2:
# 3.14). tests/blender/test_install.py fails when a tested Blender's Python is missing here.
PYTHON_LINES=(3.11 3.13 3.14)
# Not bundled, though rich's metadata asks for them: pygments, markdown-it-py, mdurl (rich loads
# them only for syntax highlighting and Markdown, which meshio never uses). numpy, h5py's only
# dependency: Blender ships it. h5py's wheels are per platform and Python line (compiled, with
# the HDF5 library inside); Blender installs the one matching its Python.
THIRD_PARTY=(meshio==5.3.5 rich==15.0.0 h5py==3.16.0)

platforms=("$@")
[ ${#platforms[@]} -gt 0 ] || platforms=("${ALL_PLATFORMS[@]}")
for platform in "${platforms[@]}"; do
    [ -n "${TARGET[$platform]:-}" ] || { echo "build_wheels: unknown platform $platform (${ALL_PLATFORMS[*]})" >&2; exit 1; }
done
[ -x .venv/bin/maturin ] || { echo "build_wheels: no .venv with maturin; run tools/setup.sh" >&2; exit 1; }
# maturin --zig finds the zig compiler of the ziglang package on PATH; -i python3.11 comes from .venv.
export PATH="$PWD/.venv/bin:$PATH"

mkdir -p wheels/.resolved
# One build at a time in this checkout (several people share it; cargo would wait anyway).
exec 9>wheels/.build.lock
flock 9

# Built wheels are kept outside the clone too, under a key of everything that goes into them
# (native/'s files, the Rust, maturin and zig versions): a fresh clone of the same sources on
# this machine copies them instead of building them again (about 5 minutes for all five).
WHEEL_CACHE=${CELLCAST_WHEEL_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/cellcast/wheels}
# The files a wheel is built of: native/ without its build outputs and the fuzz targets.
# Extra find tests (-newer FILE) narrow them.
native_sources() {
    find native -path native/target -prune -o -path native/fuzz -prune -o -type f "$@" -print
}
source_key() {
    {
        native_sources | LC_ALL=C sort | xargs sha256sum
        rustc -V
        maturin --version
        python -m ziglang version
    } | sha256sum | cut -c1-24
}

# Into the cache by a rename, so that a build stopped half way leaves nothing there; the
# ten newest sources' wheels are kept (about 15 MB each). A cache that cannot be written
# (a read-only home) costs only the next build.
keep_in_cache() {  # tag cached-dir
    local partial
    mkdir -p "$WHEEL_CACHE/$key" 2>/dev/null &&
        partial=$(mktemp -d "$WHEEL_CACHE/$key/.partial.XXXXXX" 2>/dev/null) &&
        cp wheels/cellcast_core-*-cp311-abi3-"$1".whl "$partial"/ &&
        rm -rf "$2" && mv "$partial" "$2" || return 1
    ls -1dt "$WHEEL_CACHE"/*/ | tail -n +11 | xargs -r rm -rf
}

installed_targets=$(rustup target list --installed)
key=
for platform in "${platforms[@]}"; do
    target=${TARGET[$platform]} tag=${TAG[$platform]}
    wheel=$(ls wheels/cellcast_core-*-cp311-abi3-"$tag".whl 2>/dev/null | head -n 1 || true)
    if [ -n "$wheel" ] && [ -z "$(native_sources -newer "$wheel" | head -n 1)" ]; then
        continue
    fi
    [ -n "$key" ] || key=$(source_key)
    cached=$WHEEL_CACHE/$key/$platform
    if ls "$cached"/cellcast_core-*-cp311-abi3-"$tag".whl >/dev/null 2>&1; then
        rm -f wheels/cellcast_core-*-"$tag".whl
        cp "$cached"/*.whl wheels/
        touch wheels/cellcast_core-*-cp311-abi3-"$tag".whl  # newer than native/: up to date
        echo "build_wheels: the cellcast_core wheel for $platform from $cached"
        continue
    fi
    if ! grep -qx "$target" <<<"$installed_targets"; then
        echo "build_wheels: rustup target add $target"
        rustup target add "$target"
    fi
    args=(--release --quiet --manifest-path native/Cargo.toml --zig --out wheels)
    case $platform in
        linux-x64) args+=(--compatibility manylinux_2_28) ;;  # the host: no -i needed
        linux-*) args+=(--compatibility manylinux_2_28 --target "$target" -i python3.11) ;;
        *) args+=(--target "$target" -i python3.11) ;;  # without -i maturin looks for python.exe
    esac
    echo "build_wheels: building the cellcast_core wheel for $platform ($target)"
    start=$SECONDS
    rm -f wheels/cellcast_core-*-"$tag".whl
    maturin build "${args[@]}"
    ls wheels/cellcast_core-*-cp311-abi3-"$tag".whl >/dev/null
    echo "build_wheels: $platform built in $((SECONDS - start)) s"
    keep_in_cache "$tag" "$cached" || echo "build_wheels: could not keep the wheel in $WHEEL_CACHE (built again next time)"
done

# Third-party wheels: what pip picks for each platform and Python line. The pure Python ones
# resolve to the same files for every pair; h5py's to one file per pair, which Blender's split
# build packs only into its platform's zip (every Python line's file in each).
specs="${THIRD_PARTY[*]}"
if [ "$(cat wheels/.resolved/specs 2>/dev/null)" != "$specs" ]; then
    rm -f wheels/.resolved/*.txt
    echo "$specs" > wheels/.resolved/specs
fi
for platform in "${platforms[@]}"; do
    for python in "${PYTHON_LINES[@]}"; do
        stamp=wheels/.resolved/$platform-py$python.txt
        [ -s "$stamp" ] && continue
        tmp=$(mktemp -d)
        .venv/bin/python -m pip download --quiet --no-deps --only-binary=:all: --platform "${PIP_PLATFORM[$platform]}" \
            --python-version "$python" --implementation cp --dest "$tmp" "${THIRD_PARTY[@]}"
        (cd "$tmp" && ls *.whl) > "$stamp.tmp"
        for file in "$tmp"/*.whl; do
            [ -f "wheels/$(basename "$file")" ] || cp "$file" wheels/
        done
        rm -rf "$tmp"
        mv "$stamp.tmp" "$stamp"
    done
done
echo "build_wheels: wheels ready for ${platforms[*]}"
