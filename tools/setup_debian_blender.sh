#!/usr/bin/env bash
# Makes Debian's own Blender builds (the binaries distribution users run, on the system's Python,
# without a bundled numpy) available to the tests, one chroot per Debian suite:
#   trixie  Blender 4.3.2 on Python 3.13
#   sid     Blender 5.2.2 LTS on Python 3.14
# Each root is made once per machine with debootstrap, outside the clone (CELLCAST_DEBIAN_ROOTS,
# default /var/cache/cellcast: debian-<suite>/), from the archive the machine's own apt sources
# name, with blender, python3-numpy (Debian packages it apart from Blender) and what the window
# tests drive Blender's GUI with (Xvfb, Mesa, ImageMagick, xdotool). About 1-2 minutes and 1.4 GB
# per root. A root is written under a temporary name and renamed when complete, so a failed
# build leaves nothing half made; a complete one is left alone (given the packages added here since).
# Needs root (debootstrap, chroot); installs debootstrap with apt-get when missing.
# Run a root's Blender with tools/debian_chroot.sh SUITE blender ARGS...
#
# Usage: tools/setup_debian_blender.sh [trixie|sid ...]   (default: both)
set -euo pipefail
cd "$(dirname "$0")/.."

# python3-pytest: the tests' scenario modules, which Blender imports, import pytest.
PACKAGES=(blender python3-numpy python3-pytest xvfb xauth libgl1-mesa-dri imagemagick xdotool x11-utils)
# sid's Release file is past its Valid-Until date on the archive these machines reach.
APT_OPTIONS=(-o Acquire::Check-Valid-Until=false -o APT::Install-Recommends=false -y -q)

fail() { echo "setup_debian_blender: $*" >&2; exit 1; }

[ "$(id -u)" -eq 0 ] || fail "needs root (debootstrap and chroot); Debian's Blender tests are skipped without it"
if ! command -v debootstrap >/dev/null; then
    echo "setup_debian_blender: installing debootstrap" >&2
    apt-get -q update >&2 && apt-get -q install -y debootstrap >&2 || fail "cannot install debootstrap with apt-get"
fi
# The first deb archive of the machine's apt sources (one-line or deb822 format).
mirror=$(cat /etc/apt/sources.list /etc/apt/sources.list.d/*.list /etc/apt/sources.list.d/*.sources 2>/dev/null |
         grep -oE '(https?://[^ ]+/debian)/?( |$)' | grep -v security | head -n 1 | tr -d ' ' || true)
mirror=${mirror:-http://deb.debian.org/debian}

ROOTS=$(dirname "$(tools/debian_chroot.sh --where trixie)")
mkdir -p "$ROOTS"
exec 9>"$ROOTS/.setup.lock"
flock 9  # one build at a time on this machine

blender_version() { tools/debian_chroot.sh "$1" blender --version 2>/dev/null | grep -m 1 '^Blender'; }

install_packages() {  # root
    tools/debian_chroot.sh "$1" apt-get "${APT_OPTIONS[@]}" update &&
        tools/debian_chroot.sh "$1" apt-get "${APT_OPTIONS[@]}" install "${PACKAGES[@]}" &&
        tools/debian_chroot.sh "$1" apt-get clean
}

build_root() {  # suite
    local suite=$1 root=$ROOTS/debian-$1 partial=$ROOTS/.debian-$1.partial log=$ROOTS/debian-$1.log
    if [ -f "$root/.cellcast-packages" ]; then
        if [ "$(cat "$root/.cellcast-packages")" != "${PACKAGES[*]}" ]; then
            echo "setup_debian_blender: $root: apt-get install ${PACKAGES[*]}" >&2
            install_packages "$root" >>"$log" 2>&1 || fail "apt-get install in the $suite root failed (log: $log)"
            echo "${PACKAGES[*]}" > "$root/.cellcast-packages"
        fi
        echo "setup_debian_blender: $root ready ($(blender_version "$suite"))" >&2
        return
    fi
    echo "setup_debian_blender: debootstrap $suite from $mirror into $root" >&2
    local start=$SECONDS
    rm -rf "$partial" "$root"
    debootstrap --variant=minbase "$suite" "$partial" "$mirror" >"$log" 2>&1 ||
        fail "debootstrap $suite failed (log: $log)"
    install_packages "$partial" >>"$log" 2>&1 || fail "apt-get install in the $suite root failed (log: $log)"
    echo "${PACKAGES[*]}" > "$partial/.cellcast-packages"
    mv "$partial" "$root"
    echo "setup_debian_blender: $root made in $((SECONDS - start)) s: $(blender_version "$suite")" >&2
}

suites=("$@")
[ ${#suites[@]} -gt 0 ] || suites=(trixie sid)
for suite in "${suites[@]}"; do
    case $suite in
        trixie|sid) build_root "$suite" ;;
        *) fail "unknown suite $suite (trixie or sid)" ;;
    esac
done
