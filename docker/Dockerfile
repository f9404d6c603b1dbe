# The 2kπ node graph image: the workspace installed by scripts/bootstrap.sh, the README's
# one bootstrap (pinned, hash-checked requirements/requirements.lock, the same versions CI
# tests), one node per container (see docker/compose.yaml).
#
# Build it with scripts/docker-build.sh, which first makes the wheelhouse this file
# installs from (build/wheelhouse, `pip download` of the lock on the host, hashes
# checked) and, without a registry, the Debian bases (scripts/docker-base.sh). By hand,
# from the repository root, with Debian's docker CLI (BuildKit, for RUN --mount):
#   scripts/docker-wheelhouse.sh
#   DOCKER_BUILDKIT=1 docker build --network host -f docker/Dockerfile -t twokpi:local .
# The ignore file is docker/Dockerfile.dockerignore (BuildKit reads <Dockerfile>.dockerignore).
#
# Two stages: the builder has cmake and the C/C++ toolchain for the interface packages;
# the runtime stage gets only the venv and the source tree. Both live at /opt/twokpi in
# both stages: the venv's scripts carry its absolute path in their shebangs and the
# editable installs point at /opt/twokpi/ros2_ws/src. The two bases must have Python at
# the same path (the venv links to it): the official image's /usr/local/bin or Debian's
# /usr/bin, never one of each.
#
# Python 3.11: pybullet 3.2.7 has binary wheels for cp310/cp311 only (bootstrap checks).

# The official image, where a registry answers. Without one: scripts/docker-base.sh and
#   --build-arg BASE_IMAGE=twokpi-base:bookworm --build-arg BUILD_BASE_IMAGE=twokpi-base:bookworm-build
ARG BASE_IMAGE=python:3.11-slim-bookworm
ARG BUILD_BASE_IMAGE=${BASE_IMAGE}

FROM ${BUILD_BASE_IMAGE} AS builder

# The Debian packages and versions of the machines CI builds on (Debian 12 bookworm
# main), installed only if the base lacks them: docker-base.sh's build base has them
# already (apt in a build may have no mirror to reach).
RUN if ! command -v cmake > /dev/null || ! command -v g++ > /dev/null; then \
        apt-get update \
        && apt-get install -y --no-install-recommends build-essential=12.9 cmake=3.25.1-1 \
        && rm -rf /var/lib/apt/lists/*; \
    fi

WORKDIR /opt/twokpi
# Only what bootstrap.sh reads: the lock, the script, the workspace sources.
COPY requirements/requirements.lock requirements/requirements.lock
COPY scripts/bootstrap.sh scripts/bootstrap.sh
COPY ros2_ws ros2_ws
# The same command as `make setup`: venv + pinned deps + interface build + editable
# installs, with pip reading only the wheelhouse (no index: pip in a build may not reach
# or trust a registry). The wheelhouse is mounted, so it is in no layer.
RUN --mount=type=bind,source=build/wheelhouse,target=/wheelhouse \
    PIP_NO_INDEX=1 PIP_FIND_LINKS=/wheelhouse bash scripts/bootstrap.sh \
    && .venv/bin/python -m compileall -q ros2_ws/src


FROM ${BASE_IMAGE} AS runtime

# The user the nodes run as. UID 1000 is the usual first user of a Linux desktop, so the
# recorder can write to the host's bags/ (compose can override it: TWOKPI_UID/TWOKPI_GID).
RUN groupadd --gid 1000 twokpi \
    && useradd --uid 1000 --gid 1000 --create-home --shell /usr/sbin/nologin twokpi

WORKDIR /opt/twokpi
COPY --from=builder /opt/twokpi/.venv /opt/twokpi/.venv
COPY --from=builder /opt/twokpi/ros2_ws /opt/twokpi/ros2_ws
COPY docker/healthcheck.py docker/chain.py /opt/twokpi/docker/
RUN install -d -o twokpi -g twokpi /opt/twokpi/bags

# PATH: the console scripts (twokpi-sim, ...) are called by name. ROS logs go to /tmp (any
# UID can write there; compose may run a service with the host's UID). Only Fast DDS is
# installed. ROS_AUTOMATIC_DISCOVERY_RANGE is deliberately NOT set here: unset, every
# twokpi entry point falls back to LOCALHOST; docker/compose.yaml sets it too.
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
# stopped. Cheap on purpose (a /proc scan, python -S: no site-packages, tens of ms, no
# DDS traffic); a ROS-level probe would start a DDS participant in six containers every
# interval, on a 2-core machine. docker/healthcheck.py explains the details.
HEALTHCHECK --interval=30s --timeout=5s --start-period=20s --retries=3 \
    CMD ["python3", "-S", "/opt/twokpi/docker/healthcheck.py"]

# Without a command: the whole graph in this one container, on loopback.
CMD ["twokpi-graph"]
