#!/usr/bin/env bash
# make test-docker: the image built (its Debian bases first if missing), then
# tests/unit/test_docker.py with its live part: the compose graph started, the swing
# service's up_hold_down, the recorder's bag read with rosbags, everything removed
# (the images stay, cached). Starts dockerd if none answers and this is root.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/docker-common.sh

case "${1:-}" in
  -h|--help)
    echo "usage: scripts/docker-test.sh [PYTEST_ARGS...]   (make test-docker)"
    echo "Build twokpi:\${TWOKPI_TAG:-local} without a registry and run the compose graph's tests."
    echo "Needs Debian's docker.io, docker-compose (or the compose plugin) and mmdebstrap."
    exit 0 ;;
esac

[ -x .venv/bin/python ] || die "no .venv: run scripts/bootstrap.sh (make setup) first"
docker=$(docker_cli)
compose=$(compose_cli)
ensure_engine
scripts/docker-build.sh
say "the compose graph ($compose)"
TWOKPI_DOCKER=$docker TWOKPI_COMPOSE=$compose \
  exec .venv/bin/python -m pytest tests/unit/test_docker.py "$@"
