#!/usr/bin/env bash
# Build (once) and cache a Debian root with a real Blender, Xvfb, xdotool and screenshot tools,
# outside the repository, for the real-Blender tests.  Needs root.  Prints the root's path.
#   tools/blender_root.sh [trixie|sid]      (default trixie)
#   PHOTOPOSE_ROOT_CACHE  where to keep the roots (default /var/cache/photo-pose)
#
#   trixie  Blender 4.3.2 (Debian stable): the required real binary.
#   sid     Blender 5.2.x (Debian unstable, numpy 2.x): optional.  sid moves every day; when its
#           pinned Blender no longer installs, this says so on stderr and exits 4, and the tests go
#           on with trixie alone.  The failure is remembered for a day (.photo-pose-failed) so a
#           broken sid does not cost a debootstrap on every run; PHOTOPOSE_RETRY_SID=1 retries now.
#
# Two stamps: .photo-pose-bootstrapped after debootstrap, .photo-pose-ready (holding the package
# list) after the pinned packages installed.  A changed pin re-runs apt in the same root.
set -euo pipefail
SUITE="${1:-trixie}"
CACHE="${PHOTOPOSE_ROOT_CACHE:-/var/cache/photo-pose}"
TOOLS="python3-numpy xvfb xauth x11-apps imagemagick xdotool"
case "$SUITE" in
  # Pinned: the exact Blender each suite installs (apt-cache policy blender inside the root).
  trixie) PACKAGES="blender=4.3.2+dfsg-2 $TOOLS" ;;
  # sid's blender 5.2.2+dfsg-1 imports cattrs and requests at startup (bl_pkg's remote asset
  # libraries) without depending on them: without these two every run prints a traceback.
  sid)    PACKAGES="blender=5.2.2+dfsg-1 python3-cattr python3-requests $TOOLS" ;;
  *) echo "blender_root.sh: unknown suite '$SUITE' (trixie or sid)" >&2; exit 2 ;;
esac
ROOTFS="$CACHE/$SUITE-root"
READY="$ROOTFS/.photo-pose-ready"
BOOTSTRAPPED="$ROOTFS/.photo-pose-bootstrapped"
FAILED="$CACHE/$SUITE-root.photo-pose-failed"

if [ "$(id -u)" != "0" ]; then
  echo "blender_root.sh: needs root (debootstrap and chroot)" >&2
  exit 3
fi
if [ -f "$READY" ] && [ "$(cat "$READY")" = "$PACKAGES" ]; then
  echo "$ROOTFS"
  exit 0
fi
if [ "$SUITE" = "sid" ] && [ -f "$FAILED" ] && [ "${PHOTOPOSE_RETRY_SID:-0}" != "1" ] \
   && [ -n "$(find "$FAILED" -mmin -1440)" ] && [ "$(head -n1 "$FAILED")" = "$PACKAGES" ]; then
  echo "blender_root.sh: Debian sid's Blender did not install in the last day (PHOTOPOSE_RETRY_SID=1 retries):" >&2
  tail -n +2 "$FAILED" >&2
  exit 4
fi

fail() {  # fail MESSAGE: trixie is required (exit 1); sid only reports (exit 4)
  echo "blender_root.sh: $SUITE: $1" >&2
  if [ "$SUITE" = "sid" ]; then
    mkdir -p "$CACHE"
    { echo "$PACKAGES"; echo "$1"; } > "$FAILED"
    exit 4
  fi
  exit 1
}

command -v debootstrap >/dev/null || {
  echo "installing debootstrap ..." >&2
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq debootstrap >&2
}
mkdir -p "$CACHE"
if [ ! -f "$BOOTSTRAPPED" ] && [ ! -f "$READY" ]; then
  rm -rf "$ROOTFS"
  echo "debootstrap $SUITE into $ROOTFS ..." >&2
  debootstrap --variant=minbase "$SUITE" "$ROOTFS" http://deb.debian.org/debian >&2 \
    || fail "debootstrap --variant=minbase $SUITE failed"
  touch "$BOOTSTRAPPED"
fi
mounted=()
cleanup() {
  for ((i = ${#mounted[@]} - 1; i >= 0; i--)); do umount "${mounted[i]}" 2>/dev/null || true; done
}
trap cleanup EXIT
mount -t proc proc "$ROOTFS/proc" && mounted+=("$ROOTFS/proc")
mount --bind /dev "$ROOTFS/dev" && mounted+=("$ROOTFS/dev")
echo "installing $PACKAGES into $SUITE ..." >&2
# The mirror may serve a Release file past its Valid-Until (sid's expires within days): accept it,
# as for snapshot mirrors; the packages are still verified against the archive key.
APT="apt-get -o Acquire::Check-Valid-Until=false"
chroot "$ROOTFS" sh -c "$APT update -qq" >&2 || fail "apt-get update failed"
if ! chroot "$ROOTFS" sh -c "DEBIAN_FRONTEND=noninteractive \
     $APT install -y -qq --no-install-recommends $PACKAGES" >&2; then
  policy="$(chroot "$ROOTFS" apt-cache policy blender 2>&1 | head -n 4 | tr '\n' ' ')"
  fail "apt-get install $PACKAGES failed; apt-cache policy blender: $policy"
fi
chroot "$ROOTFS" blender --version >/dev/null 2>&1 || fail "blender --version does not run in the root"
rm -f "$FAILED"
echo "$PACKAGES" > "$READY"
echo "$ROOTFS"
