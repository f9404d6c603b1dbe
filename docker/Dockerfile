# syntax=docker/dockerfile:1
# The 2kπ node graph image: the workspace installed by scripts/bootstrap.sh, the README's
# one bootstrap (pinned, hash-checked requirements/requirements.lock, the same versions CI
# tests), one node per container (see docker/compose.yaml).
#
# Build context: the repository root (compose does this: build.context is ..):
#   docker build -f docker/Dockerfile -t twokpi:local .
# The ignore file is docker/Dockerfile.dockerignore (BuildKit reads <Dockerfile>.dockerignore).
#
# Two stages on the same base: the builder has cmake and the C/C++ toolchain for the
# interface packages; the runtime stage gets only the venv and the source tree. Both live
# at /opt/twokpi in both stages: the venv's scripts carry its absolute path in their
# shebangs and the editable installs point at /opt/twokpi/ros2_ws/src.
#
# Python 3.11: pybullet 3.2.7 has binary wheels for cp310/cp311 only (bootstrap checks).

FROM python:3.11-slim-bookworm AS builder

# The Debian packages and versions of the machines CI builds on (Debian 12 bookworm main).
RUN apt-get update \
    && apt-get install -y --no-install-recommends \
        build-essential=12.9 \
        cmake=3.25.1-1 \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /opt/twokpi
# Only what bootstrap.sh reads: the lock, the script, the workspace sources.
COPY requirements/requirements.lock requirements/requirements.lock
COPY scripts/bootstrap.sh scripts/bootstrap.sh
COPY ros2_ws ros2_ws
# The same command as `make setup`: venv + pinned deps + interface build + editable installs.
# pip's download cache lives in a BuildKit cache mount, so it is in no layer.
RUN --mount=type=cache,target=/root/.cache/pip \
    PYTHON=/usr/local/bin/python3.11 bash scripts/bootstrap.sh \
    && .venv/bin/python -m compileall -q ros2_ws/src


FROM python:3.11-slim-bookworm AS runtime

# The user the nodes run as. UID 1000 is the usual first user of a Linux desktop, so the
# recorder can write to the host's bags/ (compose can override it: TWOKPI_UID/TWOKPI_GID).
RUN groupadd --gid 1000 twokpi \
    && useradd --uid 1000 --gid 1000 --create-home --shell /usr/sbin/nologin twokpi

WORKDIR /opt/twokpi
COPY --from=builder /opt/twokpi/.venv /opt/twokpi/.venv
COPY --from=builder /opt/twokpi/ros2_ws /opt/twokpi/ros2_ws
COPY docker/healthcheck.py /opt/twokpi/docker/healthcheck.py
RUN install -d -o twokpi -g twokpi /opt/twokpi/bags

# PATH: the console scripts (twokpi-sim, ...) are called by name. ROS logs go to /tmp (any
# UID can write there; compose may run a service with the host's UID). Only Fast DDS is
# installed. ROS_AUTOMATIC_DISCOVERY_RANGE is deliberately NOT set here: unset, every
# twokpi entry point falls back to LOCALHOST (one container = one host, nothing leaves
# it); docker/compose.yaml sets SUBNET for its own private bridge network.
ENV PATH=/opt/twokpi/.venv/bin:$PATH \
    VIRTUAL_ENV=/opt/twokpi/.venv \
    PYTHONUNBUFFERED=1 \
    ROS_LOG_DIR=/tmp/ros_log \
    RMW_IMPLEMENTATION=rmw_fastrtps_cpp

USER twokpi

# Fail the build, not the first run, if the runtime stage lacks a shared library: load
# every twokpi console script's entry point (imports rclpy, pybullet, the interfaces).
RUN python -c "import importlib.metadata as m; \
    [e.load() for e in m.entry_points(group='console_scripts') if e.name.startswith('twokpi-')]"

# Alive = a process running a twokpi-* console script exists and is neither a zombie nor
# stopped. Cheap on purpose (a /proc scan by the base image's python, tens of ms, no DDS
# traffic); a ROS-level probe would start a DDS participant in six containers every
# interval, on a 2-core machine. docker/healthcheck.py explains the details.
HEALTHCHECK --interval=30s --timeout=5s --start-period=20s --retries=3 \
    CMD ["/usr/local/bin/python3", "/opt/twokpi/docker/healthcheck.py"]

# Without a command: the whole graph in this one container, on loopback.
CMD ["twokpi-graph"]
