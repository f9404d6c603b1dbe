#!/usr/bin/env bash
# Build the Dockerfile's base images from Debian's own packages, for a machine where no
# image registry answers (python:3.11-slim-bookworm cannot be pulled):
#   twokpi-base:bookworm        Python 3.11 and venv: the runtime stage's base
#   twokpi-base:bookworm-build  the same plus the C/C++ toolchain, CMake and Python's
#                               headers: the builder stage's base (the interface build)
# Each is `mmdebstrap --variant=minbase` into a tarball, made an image by `docker import`.
# An image whose recipe label matches this file is kept: nothing is rebuilt.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/docker-common.sh

usage() {
  cat <<'USAGE'
usage: scripts/docker-base.sh [--force]
Build twokpi-base:bookworm and twokpi-base:bookworm-build with mmdebstrap (Debian 12
packages through the host's apt sources) and docker import, unless images built from
this same script exist. --force rebuilds them. Needs mmdebstrap and a Docker engine.
USAGE
}
force=0
case "${1:-}" in
  -h|--help) usage; exit 0 ;;
  --force) force=1 ;;
  "") ;;
  *) usage >&2; exit 2 ;;
esac

# Versions of Debian 12's point release that CI builds on. The versions of python3,
# python3-venv and python3-dev come from the python3-defaults source (3.11.2-1+b1 for
# the whole of bookworm); build-essential and cmake are those of the Dockerfile's
# registry path.
RUNTIME=(python3=3.11.2-1+b1 python3-venv=3.11.2-1+b1 passwd)
BUILD=("${RUNTIME[@]}" python3-dev=3.11.2-1+b1 build-essential=12.9 cmake=3.25.1-1)
RECIPE=$(sha256sum "$0" | cut -c1-16)
LABEL=org.twokpi.base.recipe

docker=$(docker_cli)
command -v mmdebstrap >/dev/null || die "mmdebstrap is missing (apt-get install mmdebstrap)"
ensure_engine

current() { [ "$("$docker" image inspect -f "{{index .Config.Labels \"$LABEL\"}}" "$1" 2>/dev/null)" = "$RECIPE" ]; }

build() {
  local tag=$1; shift
  if [ $force = 0 ] && current "$tag"; then
    say "$tag is up to date"
    return
  fi
  local tar
  tar=$(mktemp --suffix=.tar)
  say "mmdebstrap bookworm: $*"
  # No docs, man pages or locales (a container reads none); apt's lists are cleaned.
  if ! mmdebstrap --quiet --variant=minbase --include="$(IFS=,; echo "$*")" \
      --aptopt='APT::Install-Recommends "false"' \
      --dpkgopt='path-exclude=/usr/share/doc/*' --dpkgopt='path-exclude=/usr/share/man/*' \
      --dpkgopt='path-exclude=/usr/share/locale/*' \
      bookworm "$tar" > "$tar.log" 2>&1; then
    tail -n 5 "$tar.log" >&2
    rm -f "$tar" "$tar.log"
    die "mmdebstrap failed for $tag (above: the end of its log)"
  fi
  "$docker" import --change "LABEL $LABEL=$RECIPE" --change 'CMD ["python3"]' \
    --change 'ENV LANG=C.UTF-8' "$tar" "$tag" > /dev/null
  rm -f "$tar" "$tar.log"
  say "$tag: $("$docker" image inspect -f '{{.Size}}' "$tag" | numfmt --to=si --round=nearest)B"
}

build twokpi-base:bookworm "${RUNTIME[@]}"
build twokpi-base:bookworm-build "${BUILD[@]}"
