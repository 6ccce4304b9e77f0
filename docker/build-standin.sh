#!/usr/bin/env bash
# Build a local stand-in for python:3.11-slim-bookworm from Debian's archive, for machines that reach
# Debian's mirrors and PyPI but no container registry.
#
#   docker/build-standin.sh IMAGE_TAG        (as root; ENGINE=podman|docker, default podman)
#
# Debian bookworm's python3 is 3.11. A venv rooted at /usr/local gives the official image's layout:
# /usr/local/bin/python, and pip installing into /usr/local/lib/python3.11/site-packages (the ROS
# wheels look for their libraries under sys.prefix/lib; Debian's dist-packages layout breaks them).
# DEBIAN_MIRROR / DEBIAN_SECURITY_MIRROR override the mirrors this machine's apt uses. Labels record
# the build time and a hash of this script, so a cache can tell a stale stand-in.
set -euo pipefail

tag=${1:?usage: build-standin.sh IMAGE_TAG}
engine=${ENGINE:-podman}
suite=bookworm

# The Debian mirror apt is configured with here, whatever the sources format; deb.debian.org otherwise.
apt_repo_uri() {
  # shellcheck disable=SC2016  # $(...) here is apt's field syntax, not the shell's
  apt-get indextargets --format '$(REPO_URI) $(RELEASE)' 2>/dev/null | awk -v want="$1" '
    want == "security" && $2 ~ /-security$/ { print $1; exit }
    want == "main" && $2 !~ /-/ && $1 ~ /\/debian\/?$/ { print $1; exit }'
}
mirror=${DEBIAN_MIRROR:-$(apt_repo_uri main)}
mirror=${mirror:-http://deb.debian.org/debian}
security_mirror=${DEBIAN_SECURITY_MIRROR:-$(apt_repo_uri security)}
security_mirror=${security_mirror:-http://deb.debian.org/debian-security}

rootfs=$(mktemp -d /var/tmp/fivebfive-rootfs.XXXXXX)
trap 'rm -rf "$rootfs"' EXIT

debootstrap --variant=minbase --include=python3,python3-venv,ca-certificates \
  "$suite" "$rootfs" "${mirror%/}" >"$rootfs.log" 2>&1 || { tail -n 30 "$rootfs.log" >&2; exit 1; }
rm -f "$rootfs.log"
cat >"$rootfs/etc/apt/sources.list" <<EOF
deb ${mirror%/} $suite main
deb ${mirror%/} $suite-updates main
deb ${security_mirror%/} $suite-security main
EOF
chroot "$rootfs" python3 -m venv /usr/local
# Apt lists and caches are stale the moment the image exists; images fetch their own.
rm -rf "$rootfs"/var/lib/apt/lists/* "$rootfs"/var/cache/apt/*.bin "$rootfs"/var/cache/apt/archives/*.deb

tar --numeric-owner -C "$rootfs" -c . | "$engine" import \
  --change 'ENV PATH=/usr/local/bin:/usr/local/sbin:/usr/sbin:/usr/bin:/sbin:/bin' \
  --change 'ENV LANG=C.UTF-8' \
  --change 'CMD ["python3"]' \
  --change 'LABEL org.fivebfive.standin=python:3.11-slim-bookworm' \
  --change "LABEL org.fivebfive.standin.mirror=${mirror%/}" \
  --change "LABEL org.fivebfive.standin.recipe=$(sha256sum <"$0" | cut -c1-16)" \
  --change "LABEL org.fivebfive.standin.built=$(date +%s)" \
  --quiet - "$tag" >/dev/null
echo "built $tag from $suite at ${mirror%/}"
