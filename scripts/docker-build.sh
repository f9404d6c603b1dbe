#!/usr/bin/env bash
# Build the twokpi image (docker/Dockerfile): the wheelhouse from the lock, then the
# image on the Debian bases made by scripts/docker-base.sh (no registry needed), or on
# the official python:3.11-slim-bookworm with --registry.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/docker-common.sh

usage() {
  cat <<'USAGE'
usage: scripts/docker-build.sh [--registry] [--tag TAG]
Build twokpi:TAG (default: $TWOKPI_TAG, else local) from docker/Dockerfile with BuildKit
and the host's network. The base: twokpi-base:bookworm(-build), built by
scripts/docker-base.sh if missing; --registry: the official python:3.11-slim-bookworm,
pulled from your registry. The Python packages: build/wheelhouse, made from
requirements/requirements.lock by scripts/docker-wheelhouse.sh.
USAGE
}
registry=0
tag=${TWOKPI_TAG:-local}
while [ $# -gt 0 ]; do
  case "$1" in
    -h|--help) usage; exit 0 ;;
    --registry) registry=1 ;;
    --tag) [ $# -ge 2 ] || die "--tag needs a value"; tag=$2; shift ;;
    *) usage >&2; exit 2 ;;
  esac
  shift
done

docker=$(docker_cli)
ensure_engine
scripts/docker-wheelhouse.sh
args=()
if [ $registry = 0 ]; then
  scripts/docker-base.sh
  args=(--build-arg BASE_IMAGE=twokpi-base:bookworm --build-arg BUILD_BASE_IMAGE=twokpi-base:bookworm-build)
fi
say "building twokpi:$tag"
start=$SECONDS
# --network host: the daemon has no bridge network (docker-common.sh), and nothing in
# the build needs one beyond the registry path's apt-get.
log=build/docker-build.log
if ! DOCKER_BUILDKIT=1 "$docker" build --progress=plain --network host -f docker/Dockerfile \
    "${args[@]}" -t "twokpi:$tag" . > "$log" 2>&1; then
  tail -n 25 "$log" >&2
  die "docker build failed (above: the end of $log)"
fi
say "twokpi:$tag built in $((SECONDS - start)) s: $("$docker" image inspect -f '{{.Size}}' "twokpi:$tag" | numfmt --to=si --round=nearest)B"
