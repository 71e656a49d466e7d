#!/usr/bin/env bash
# Run gelswell's test suite on Debian 13 ("trixie", dolfinx 0.9) in a chroot, from a Debian host.
#
#   bash scripts/debian13.sh                 (or: make test-debian13): make check (the test suite) on Debian 13
#   bash scripts/debian13.sh CMD [ARG...]    make setup, then CMD in the project's copy, e.g.
#        bash scripts/debian13.sh .venv/bin/gelswell run --preset free --quiet --out /work/out/free
#        (/work/out inside is $GELSWELL_DEBIAN13_ROOT/work/out outside; it is kept between runs)
#
# The chroot is cached outside the project, in $GELSWELL_DEBIAN13_ROOT (default
# /var/cache/gelswell/debian13-chroot). It is built with debootstrap on the first run, and
# rebuilt when it is missing, half-built (no stamp: the stamp is written only after a complete
# install that imports dolfinx) or broken (python3 or dolfinx no longer start in it).
# Each run copies the project afresh into /work/gelswell inside the chroot (the files git
# knows, tracked or untracked-but-not-ignored; no .venv, no results) and runs `make check`
# there: `make setup` makes .venv from the chroot's /usr/bin/python3 with
# --system-site-packages, then come the serial pytest and the MPI pytest under mpirun -n 2.
# /proc, /sys, /dev, /dev/pts and /dev/shm are mounted inside while it runs and unmounted
# on every way out. Needs root (debootstrap, chroot, mount). The first build takes about
# 2 minutes (debootstrap and some 470 packages); later runs reuse the chroot and its JIT cache.
#
# Environment:
#   GELSWELL_DEBIAN13_ROOT    chroot directory (default /var/cache/gelswell/debian13-chroot)
#   GELSWELL_DEBIAN13_MIRROR  Debian mirror (default http://deb.debian.org/debian)
#   GELSWELL_DEBIAN13_REBUILD=1  throw the cached chroot away and build it again
set -euo pipefail

ROOT=${GELSWELL_DEBIAN13_ROOT:-/var/cache/gelswell/debian13-chroot}
MIRROR=${GELSWELL_DEBIAN13_MIRROR:-http://deb.debian.org/debian}
SUITE=trixie
# Debian packages of the chroot: the Makefile's DEBS, make, and what dolfinx's JIT compiles with
# (the Makefile's `make setup` inside also installs any DEBS entry missing here).
# The list goes into the stamp: a changed list rebuilds the chroot.
PACKAGES="python3-dolfinx-real python3-scipy python3-matplotlib python3-meshio python3-pytest"
PACKAGES+=" python3-tqdm python3-venv python3-pip python3-setuptools make gcc g++ python3-dev"
STAMP_NAME=.gelswell-debian13-stamp   # written last: the chroot is complete
MARK_NAME=.gelswell-debian13-chroot    # written first: this directory is ours to delete
PROJECT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
INNER=/work/gelswell                # the project's copy inside the chroot

say() { echo "debian13.sh: $*" >&2; }
die() { say "$*"; exit 1; }

[ "$(id -u)" = 0 ] || die "needs root (debootstrap, chroot and mount)"
case "$ROOT" in
  /*) ;;
  *) die "GELSWELL_DEBIAN13_ROOT must be an absolute path, not '$ROOT'" ;;
esac
ROOT=$(realpath -m "$ROOT")
[ "$ROOT" != / ] || die "GELSWELL_DEBIAN13_ROOT must not be /"
case "$ROOT/" in
  "$PROJECT"/*) die "the chroot ($ROOT) must lie outside the project ($PROJECT)" ;;
esac
STAMP=$ROOT/$STAMP_NAME
MARK=$ROOT/$MARK_NAME
LOG=$ROOT.build.log                 # the output of debootstrap and apt-get

# ------------------------------------------------------------------ mounts ----
# Every mount point at or below $ROOT, deepest first.
mounts_below_root() {
  awk -v r="$ROOT" '$2 == r || index($2, r "/") == 1 { print $2 }' /proc/self/mounts | sort -r
}

unmount_all() {
  local m
  for m in $(mounts_below_root); do
    umount "$m" 2>/dev/null || umount -l "$m" 2>/dev/null || say "could not unmount $m"
  done
}

# shellcheck disable=SC2317  # (run by the trap)
cleanup() {
  local rc=$?
  trap - EXIT INT TERM HUP
  unmount_all
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM
trap 'exit 129' HUP

mount_all() {
  local d
  for d in proc sys dev dev/pts dev/shm; do mkdir -p "$ROOT/$d"; done
  mount -t proc proc "$ROOT/proc"
  mount --bind /sys "$ROOT/sys"
  mount --bind /dev "$ROOT/dev"
  mount --bind /dev/pts "$ROOT/dev/pts"
  mount --bind /dev/shm "$ROOT/dev/shm"
}

# A clean environment inside: no host PATH (pyenv, venvs), no host PYTHON* variables.
in_chroot() {
  local -a envs=(HOME=/root USER=root LOGNAME=root LANG=C.UTF-8 LC_ALL=C.UTF-8
                 PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin
                 DEBIAN_FRONTEND=noninteractive
                 OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
                 PRTE_ALLOW_RUN_AS_ROOT=1 PRTE_ALLOW_RUN_AS_ROOT_CONFIRM=1)
  local v
  # the machine's settings for OpenBLAS and CI's flag go through unchanged
  for v in OPENBLAS_CORETYPE OPENBLAS_L2_SIZE CI TERM; do
    if [ -n "${!v:-}" ]; then envs+=("$v=${!v}"); fi
  done
  chroot "$ROOT" /usr/bin/env -i "${envs[@]}" "$@"
}

# --------------------------------------------------------------- the chroot ----
stamp_ok() {
  [ -f "$STAMP" ] && [ "$(cat "$STAMP")" = "$SUITE $PACKAGES" ] && [ -x "$ROOT/usr/bin/python3" ]
}

imports_ok() {  # with the mounts in place (importing dolfinx starts MPI)
  in_chroot /usr/bin/python3 -c "import dolfinx, dolfinx.fem.petsc, scipy, matplotlib, pytest"
}

wipe_root() {
  unmount_all
  [ -z "$(mounts_below_root)" ] || die "mounts remain below $ROOT; not deleting it"
  if [ -e "$ROOT" ]; then
    if [ ! -e "$MARK" ] && [ ! -e "$STAMP" ] && [ -n "$(ls -A "$ROOT")" ]; then
      die "$ROOT is not empty and was not made by this script: not deleting it"
    fi
    say "removing $ROOT"
    rm -rf --one-file-system "$ROOT"
  fi
}

# Run a build step with its output appended to $LOG; on failure show the log's end.
logged() {
  local rc=0
  "$@" >>"$LOG" 2>&1 || rc=$?
  if [ "$rc" != 0 ]; then
    tail -n 40 "$LOG" >&2
    die "failed (exit status $rc): $* (whole log: $LOG)"
  fi
}

# The host's resolver for apt inside (never written through a symlink of the chroot).
copy_resolv_conf() {
  rm -f "$ROOT/etc/resolv.conf"
  cp -L /etc/resolv.conf "$ROOT/etc/resolv.conf"
}

# Build the chroot from nothing; it ends with the mounts in place and the stamp written.
build_root() {
  local t0=$SECONDS
  wipe_root
  : > "$LOG"
  if ! command -v debootstrap >/dev/null 2>&1; then
    say "installing debootstrap on the host"
    logged env DEBIAN_FRONTEND=noninteractive apt-get update -q
    logged env DEBIAN_FRONTEND=noninteractive apt-get install -y -q debootstrap
  fi
  say "debootstrap --variant=minbase $SUITE $ROOT $MIRROR (log: $LOG)"
  mkdir -p "$ROOT"
  : > "$MARK"
  logged debootstrap --variant=minbase "$SUITE" "$ROOT" "$MIRROR"
  unmount_all                 # whatever debootstrap may have left mounted
  # no service starts inside
  printf '#!/bin/sh\nexit 101\n' > "$ROOT/usr/sbin/policy-rc.d"
  chmod 755 "$ROOT/usr/sbin/policy-rc.d"
  copy_resolv_conf
  mount_all
  say "installing: $PACKAGES"
  logged in_chroot apt-get update -q
  # shellcheck disable=SC2086
  logged in_chroot apt-get install -y -q --no-install-recommends $PACKAGES
  logged in_chroot apt-get clean
  logged imports_ok
  echo "$SUITE $PACKAGES" > "$STAMP"
  say "chroot built in $((SECONDS - t0)) s"
}

# ------------------------------------------------------------------- main ----
mkdir -p "$(dirname "$ROOT")"
exec 9>"$ROOT.lock"
flock -w 3600 9 || die "another run holds $ROOT.lock"

T0=$SECONDS
unmount_all                                   # left over from a killed run
if [ "${GELSWELL_DEBIAN13_REBUILD:-0}" = 1 ]; then
  build_root
elif ! stamp_ok; then
  if [ -e "$ROOT" ]; then say "the chroot at $ROOT is half-built or outdated: rebuilding"; fi
  build_root
else
  mount_all
  if imports_ok >/dev/null 2>&1; then
    say "reusing the chroot at $ROOT"
  else
    say "the chroot at $ROOT is broken (dolfinx does not import): rebuilding"
    build_root
  fi
fi
copy_resolv_conf                              # for make setup's apt-get, should it need one

# a fresh copy of the project
T1=$SECONDS
rm -rf --one-file-system "${ROOT:?}$INNER"
mkdir -p "$ROOT$INNER"
if git -C "$PROJECT" rev-parse --is-inside-work-tree >/dev/null 2>&1; then
  (cd "$PROJECT" && git ls-files -z --cached --others --exclude-standard \
     | while IFS= read -r -d '' f; do if [ -e "$f" ]; then printf '%s\0' "$f"; fi; done \
     | tar --null -T - -cf -) | tar -xf - -C "$ROOT$INNER"
else
  tar -C "$PROJECT" --exclude=./.venv --exclude=./results --exclude=.git \
      --exclude=__pycache__ --exclude='*.egg-info' -cf - . | tar -xf - -C "$ROOT$INNER"
fi

say "testing with $(in_chroot /usr/bin/python3 -c \
  'import sys, dolfinx; print("dolfinx", dolfinx.__version__, "on Python", sys.version.split()[0])') \
(Debian $(cat "$ROOT/etc/debian_version"))"
rc=0
if [ $# -eq 0 ]; then
  in_chroot /bin/sh -c "cd $INNER && make check" || rc=$?
else
  mkdir -p "$ROOT/work/out"
  # shellcheck disable=SC2016
  in_chroot /bin/sh -c 'cd "$0" && make -s setup >/dev/null && exec "$@"' "$INNER" "$@" || rc=$?
fi
say "chroot ready in $((T1 - T0)) s; copy, set-up and ${1:-make check} took $((SECONDS - T1)) s;" \
    "exit status $rc"
exit "$rc"
