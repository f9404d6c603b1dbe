#!/usr/bin/env bash
# Set up everything the project needs, from nothing, idempotently:
#   1. .venv with python3 (3.11: pybullet has binary wheels for it),
#   2. every Python dependency from requirements/requirements.lock (pinned, hash-checked),
#   3. the interface packages (tf2_msgs, twokpi_interfaces) built with CMake into .venv,
#   4. the workspace's ament_python packages installed editable into .venv,
#   5. examples/my_controller (a user's law of their own, docs/extending.md) likewise, so
#      that `make test` runs its tests and the path it shows stays working.
# Each step records a stamp of its inputs and is skipped when they have not changed, so a
# second run with nothing changed takes about a second.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
venv=$root/.venv
py=$venv/bin/python
export ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}

say() { printf '[bootstrap] %s\n' "$*"; }
# pip prints hundreds of "Location 'file:///...' is ignored" lines on these machines.
# pip's own exit status is kept: grep's (1 when every line was filtered) must not replace it.
quiet_pip() {
  local out rc=0
  out=$("$venv/bin/pip" "$@" 2>&1) || rc=$?
  grep -v -e 'is ignored' -e '^Looking in' <<<"$out" || true
  return "$rc"
}
stamp_of() { cat "$@" | sha256sum | cut -d' ' -f1; }
fresh() { [ -f "$venv/.stamp-$1" ] && [ "$(cat "$venv/.stamp-$1")" = "$2" ]; }
mark() { echo "$2" > "$venv/.stamp-$1"; }

python_bin=${PYTHON:-python3}
if ! "$python_bin" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' 2>/dev/null; then
  echo "bootstrap: need Python 3.11 as '$python_bin' (pybullet 3.2.7 has no binary wheel for other versions);" \
       "found: $("$python_bin" --version 2>&1). Set PYTHON=/path/to/python3.11." >&2
  exit 1
fi

if [ ! -x "$py" ]; then
  say "creating .venv with $("$python_bin" --version)"
  "$python_bin" -m venv "$venv"
fi

lock=requirements/requirements.lock
s=$(stamp_of "$lock")
if ! fresh deps "$s"; then
  say "installing pinned dependencies from $lock (first time: about a minute)"
  quiet_pip install --quiet pip==24.3.1
  quiet_pip install --quiet --require-hashes --no-deps -r "$lock"
  mark deps "$s"
fi

build_interfaces() {
  local pkg=$1 src=ros2_ws/src/$1
  local s
  s=$(stamp_of "$src"/package.xml "$src"/CMakeLists.txt ros2_ws/cmake/*.cmake "$src"/msg/* $(ls "$src"/srv/* 2>/dev/null) <(echo "$venv"))
  fresh "$pkg" "$s" && return 0
  say "building $pkg into .venv"
  local build=$root/build/$pkg log=$root/build/$pkg.log
  mkdir -p "$build"
  if ! (export AMENT_PREFIX_PATH=$venv CMAKE_PREFIX_PATH=$venv PATH=$venv/bin:$PATH
        cmake -S "$src" -B "$build" -DCMAKE_INSTALL_PREFIX="$venv" -DPython3_EXECUTABLE="$py" \
              -DBUILD_TESTING=OFF -DCMAKE_BUILD_TYPE=Release
        cmake --build "$build" -j"$(nproc)"
        cmake --install "$build") > "$log" 2>&1; then
    echo "bootstrap: building $pkg failed; the last lines of $log:" >&2
    tail -n 30 "$log" >&2
    exit 1
  fi
  mark "$pkg" "$s"
}
build_interfaces tf2_msgs
build_interfaces twokpi_interfaces

pkgs=(ros2_ws/src/twokpi_description ros2_ws/src/twokpi ros2_ws/src/twokpi_bringup)
s=$(stamp_of "${pkgs[@]/%//setup.py}" "${pkgs[@]/%//setup.cfg}" "${pkgs[@]/%//package.xml}")
if ! fresh python-packages "$s"; then
  say "installing the workspace's Python packages (editable)"
  args=()
  for p in "${pkgs[@]}"; do args+=(-e "$p"); done
  # compat mode: a .pth with each source folder, so new modules need no reinstall.
  quiet_pip install --quiet --no-deps --no-build-isolation \
    --config-settings editable_mode=compat "${args[@]}"
  mark python-packages "$s"
fi
# Not in the Docker image's build (it copies ros2_ws only: the graph, not its tests).
example=examples/my_controller
if [ -f "$example/pyproject.toml" ]; then
  s=$(stamp_of "$example/pyproject.toml" <(echo "$venv"))
  if ! fresh example "$s"; then
    say "installing $example (editable): a law of its own, as a user's package"
    quiet_pip install --quiet --no-deps --no-build-isolation -e "$example"
    mark example "$s"
  fi
fi
say "ready: $venv"
