#!/usr/bin/env bash
# Runs a command in a Debian root made by tools/setup_debian_blender.sh (Debian's own Blender:
# `tools/debian_chroot.sh sid blender --version`), in a private mount namespace where the host's
# /proc and /dev are bound into the root, and each --bind DIR at the same path, so files outside
# keep their names inside; the mounts vanish with the command, nothing is left mounted. The
# command gets a clean environment (the host's PATH, PYTHON* and LD_* mean nothing in the root)
# plus each --env NAME=VALUE.
# The roots lie in CELLCAST_DEBIAN_ROOTS (default /var/cache/cellcast), debian-<suite>/.
# Needs root. Exit status: the command's; 2 when the suite's root is not made.
#
# Usage: tools/debian_chroot.sh [--bind DIR | --env NAME=VALUE]... SUITE|ROOT_DIR COMMAND [ARGS...]
#        tools/debian_chroot.sh --where SUITE     (prints the root's path)
set -euo pipefail

ROOTS=${CELLCAST_DEBIAN_ROOTS:-/var/cache/cellcast}
if [ "${1:-}" = --where ]; then
    echo "$ROOTS/debian-$2"
    exit 0
fi
binds=() envs=(PATH=/usr/sbin:/usr/bin:/sbin:/bin HOME=/root LANG=C.UTF-8 DEBIAN_FRONTEND=noninteractive)
while :; do
    case ${1:-} in
        --bind) binds+=("$(realpath "$2")"); shift 2 ;;
        --env) envs+=("$2"); shift 2 ;;
        *) break ;;
    esac
done
target=$1; shift
case $target in
    */*) root=$target ;;
    *) root=$ROOTS/debian-$target
       [ -f "$root/.cellcast-packages" ] || { echo "debian_chroot: no Debian $target root in $root; run tools/setup_debian_blender.sh $target" >&2; exit 2; } ;;
esac

# In the new namespace: bind, then chroot; the arguments pass through as "$@", the binds and the
# environment before their `--` markers.
exec unshare --mount --propagation private --fork bash -c '
    root=$1; shift
    mount --bind /proc "$root/proc" && mount --bind /dev "$root/dev" || exit 1
    while [ "$1" != -- ]; do mkdir -p "$root$1" && mount --bind "$1" "$root$1" || exit 1; shift; done
    shift
    envs=()
    while [ "$1" != -- ]; do envs+=("$1"); shift; done
    shift
    exec env -i "${envs[@]}" chroot "$root" "$@"
' debian_chroot "$root" "${binds[@]}" -- "${envs[@]}" -- "$@"
