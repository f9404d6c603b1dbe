# The 2kπ node graph as containers, one per node: the same graph as `twokpi-graph`
# (twokpi_bringup/graph.py), with its commands (one difference: see `sim`) and its
# parameters file. tests/unit/test_docker.py checks both, and runs it (make test-docker).
#
#   scripts/docker-build.sh                                  # the image (no build: here)
#   ROS_DOMAIN_ID=17 docker-compose -f docker/compose.yaml up      # the graph, recording
#   ROS_DOMAIN_ID=17 docker-compose -f docker/compose.yaml run --rm swing   # swing up
#   ... --profile view up                                    # also serve it to Foxglove
# (`docker compose` with Compose v2: the same file and commands.)
#
# Variables, all optional:
#   ROS_DOMAIN_ID         DDS domain of every container (default 0)
#   TWOKPI_BAG_NAME       bag folder under bags/ (default compose; must not exist yet)
#   TWOKPI_SIM_MODE       lockstep (default) or realtime
#   TWOKPI_FIFO           the control chain's SCHED_FIFO priority, as twokpi-graph --fifo
#                         (default: 10 in realtime mode where allowed, else 0)
#   TWOKPI_CPU_RT_RUNTIME real-time budget (µs per second) of each chain container, on a
#                         kernel with RT group scheduling (docker/README.md; default 0)
#   TWOKPI_UID/GID        who every node runs as, the recorder writing bags/ (default
#                         1000:1000, the image's user twokpi)
#   TWOKPI_BAGS           the host folder of the bags (default the repository's bags/)
#   TWOKPI_TAG            image tag (default local)
#
# Network: every container is on the host's network (no bridge, no private range), so
# the graph is on the host's loopback as twokpi-graph is, and DDS discovery stays there
# (LOCALHOST). Peers on one network are one host to Fast DDS, which then carries data
# over shared memory (rmw_fastrtps adds that transport for LOCALHOST, whatever
# FASTDDS_BUILTIN_TRANSPORTS says): so the graph's containers share one IPC namespace
# and /dev/shm, the recorder's, and run as one user (a segment is writable by its
# creator only). ROS 2 processes of the host see the graph's topics but get no data.

# The graph's parameters file, at its path inside the image (the image holds the source
# tree at /opt/twokpi, laid out as the repository).
x-params: &params /opt/twokpi/ros2_ws/src/twokpi_bringup/config/twokpi.yaml

x-environment: &environment
  ROS_DOMAIN_ID: ${ROS_DOMAIN_ID:-0}
  ROS_AUTOMATIC_DISCOVERY_RANGE: LOCALHOST
  RMW_IMPLEMENTATION: rmw_fastrtps_cpp

x-twokpi: &twokpi
  image: twokpi:${TWOKPI_TAG:-local}
  # Built by scripts/docker-build.sh, never pulled (Compose v2; v1 ignores this and
  # tries the registry when the image is missing, so build first).
  pull_policy: never
  init: true                  # PID 1 forwards SIGTERM to the node and reaps children
  network_mode: host
  ipc: service:recorder
  user: "${TWOKPI_UID:-1000}:${TWOKPI_GID:-1000}"
  environment: *environment
  # The image's check (a /proc scan), more often than its 30 s: `healthy` is what
  # `ps` shows and make test-docker waits for, and a check costs tens of ms.
  healthcheck:
    test: ["CMD", "python3", "-S", "/opt/twokpi/docker/healthcheck.py"]
    interval: 5s
    timeout: 5s
    start_period: 30s
    retries: 3
  restart: "no"

# A node of the graph: started after the recorder and stopped before it (compose stops in
# reverse dependency order), as twokpi-graph does, so the bag ends with the nodes' last
# messages.
x-node: &node
  <<: *twokpi
  depends_on: [recorder]

# A node of the control chain (graph.REALTIME_CHAIN): docker/chain.py gives it
# twokpi-graph's real-time priority where the system allows it. It starts as root only
# to hand CAP_SYS_NICE to the node, which it runs as TWOKPI_UID:TWOKPI_GID.
x-chain: &chain
  <<: *node
  entrypoint: [python3, /opt/twokpi/docker/chain.py]
  user: "0"
  cap_add: [SYS_NICE]
  cpu_rt_runtime: ${TWOKPI_CPU_RT_RUNTIME:-0}us
  environment:
    <<: *environment
    TWOKPI_SIM_MODE: ${TWOKPI_SIM_MODE:-lockstep}
    TWOKPI_FIFO: ${TWOKPI_FIFO:-}
    TWOKPI_UID: ${TWOKPI_UID:-1000}
    TWOKPI_GID: ${TWOKPI_GID:-1000}

services:
  recorder:
    <<: *twokpi
    # As twokpi-graph runs it: every topic of the graph, stamped in sim time, with a
    # queue as deep as the publishers' history. The recorder's options are its own
    # (--name, --root), not parameters from the graph's YAML.
    command: [twokpi-record, --name, "${TWOKPI_BAG_NAME:-compose}", --root, /opt/twokpi/bags,
              --use-sim-time, --ros-args, -p, "queue_depth:=1000"]
    ipc: shareable            # the graph's IPC namespace (above)
    volumes:
      - ${TWOKPI_BAGS:-../bags}:/opt/twokpi/bags
    stop_grace_period: 30s    # time to finish the bag after SIGTERM

  # twokpi-graph starts the simulator paused and calls /sim/start once every link is
  # matched; nothing here does that, so physics starts as soon as the control chain is
  # connected (wait_for_controller), the recorder having been started first.
  sim:
    <<: *chain
    command: [twokpi-sim, --params-file, *params, --ros-args,
              -p, "mode:=${TWOKPI_SIM_MODE:-lockstep}", -p, "start_paused:=false"]

  derivator:
    <<: *chain
    command: [twokpi-derivator, --params-file, *params]

  pendulum_controller:
    <<: *chain
    command: [twokpi-pendulum-controller, --params-file, *params]

  joint_controller:
    <<: *chain
    # its deadlines follow the simulator's timing, as twokpi-graph --mode sets them
    command: [twokpi-joint-controller, --params-file, *params, --ros-args,
              -p, "mode:=${TWOKPI_SIM_MODE:-lockstep}"]

  planner:
    <<: *node
    command: [twokpi-planner, --params-file, *params]

  # One-shot: `docker-compose -f docker/compose.yaml run --rm swing`. It waits up to
  # 30 s for the planner's /plan service, follows the manoeuvre and exits 0 if the
  # pendulum was held upright and brought back down.
  swing:
    <<: *twokpi
    profiles: [swing]
    command: [twokpi-swing, up_hold_down]

  # Optional (`--profile view`): twokpi-view serves the graph to Foxglove on the host's
  # loopback only (its default host): ws://127.0.0.1:8765.
  view:
    <<: *node
    profiles: [view]
    command: [twokpi-view]
