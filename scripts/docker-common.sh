# Sourced by scripts/docker-*.sh: the Docker CLI and Compose to use, and an engine.
#
# The CLI: Debian's (docker.io, /usr/bin/docker) before any other, because it carries
# BuildKit for `RUN --mount` without the buildx plugin a newer CLI would need.
# DOCKER=/path/to/docker chooses another.

die() { echo "$(basename "$0"): $*" >&2; exit 1; }
say() { echo "[$(basename "$0" .sh)] $*"; }

docker_cli() {
  if [ -n "${DOCKER:-}" ]; then echo "$DOCKER"
  elif [ -x /usr/bin/docker ]; then echo /usr/bin/docker
  elif command -v docker >/dev/null; then command -v docker
  else die "no docker CLI: install Debian's docker.io (apt-get install docker.io)"
  fi
}

# Compose v2 (the `docker compose` plugin) if present, else Compose v1 (docker-compose).
compose_cli() {
  if "$(docker_cli)" compose version >/dev/null 2>&1; then echo "$(docker_cli) compose"
  elif command -v docker-compose >/dev/null; then command -v docker-compose
  else die "no Docker Compose: install Debian's docker-compose (apt-get install docker-compose) or the compose plugin"
  fi
}

# dockerd as the tests need it: no bridge network (the default one would take a private
# range; containers and builds use the host's network), no iptables rules. Its RT
# budget (--cpu-rt-runtime) lets the control chain's containers run SCHED_FIFO on a
# kernel with RT group scheduling (docker/README.md, Real time).
DOCKERD_ARGS=(--bridge=none --iptables=false --ip-masq=false --cpu-rt-runtime=950000)
DOCKERD_LOG=${DOCKERD_LOG:-/var/log/twokpi-dockerd.log}

# An engine that answers: the running one, else dockerd started here (root only).
ensure_engine() {
  local docker
  docker=$(docker_cli)
  "$docker" info >/dev/null 2>&1 && return 0
  command -v dockerd >/dev/null || die "no Docker engine answers and dockerd is not installed (apt-get install docker.io)"
  [ "$(id -u)" = 0 ] || die "no Docker engine answers; start one (as root: dockerd ${DOCKERD_ARGS[*]})"
  pgrep -x dockerd >/dev/null && die "a dockerd runs but does not answer on its socket: see its log"
  say "starting dockerd ${DOCKERD_ARGS[*]} (log: $DOCKERD_LOG)"
  setsid dockerd "${DOCKERD_ARGS[@]}" >>"$DOCKERD_LOG" 2>&1 < /dev/null &
  local deadline=$((SECONDS + 60))
  until "$docker" info >/dev/null 2>&1; do
    kill -0 $! 2>/dev/null || die "dockerd exited at start; the end of $DOCKERD_LOG: $(tail -n 1 "$DOCKERD_LOG")"
    [ $SECONDS -lt $deadline ] || die "dockerd did not answer within 60 s; see $DOCKERD_LOG"
    sleep 0.5
  done
}
