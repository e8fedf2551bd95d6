#!/usr/bin/env bash
# One-command set-up, idempotent: `scripts/setup.sh venv` creates/updates .venv,
# `scripts/setup.sh build` builds ros_ws with colcon. The Makefile calls both and
# only when their inputs changed, so a second `make test` costs seconds.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
step="${1:-all}"

find_python() {
  # A system ROS 2 Jazzy (Ubuntu 24.04) brings its own interpreter; use that one.
  if system_ros; then command -v python3; return 0; fi
  for py in python3.11 python3; do
    if command -v "$py" >/dev/null && "$py" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))'; then
      command -v "$py"; return 0
    fi
  done
  echo "error: CPython 3.11 is required (the ROS 2 Jazzy wheels are cp311); found none on PATH" >&2
  return 1
}

system_ros() { [ -f /opt/ros/jazzy/setup.bash ]; }

offscreen_gl_works() {  # MuJoCo opens an offscreen context with the MUJOCO_GL scripts/env.sh will use
  MUJOCO_GL="${MUJOCO_GL:-egl}" .venv/bin/python -c \
    'import mujoco; c = mujoco.GLContext(16, 16); c.make_current(); c.free()' >/dev/null 2>&1
}

offscreen_gl() {
  # Offscreen rendering (./nermo video, make demo's GIF, env.render(), nermo_sim.render and their
  # tests) needs EGL and Mesa's software driver: a Debian-like machine has them or gets them here.
  # Only rendering needs them, so a failure to install is a warning, not the end of the set-up.
  offscreen_gl_works && return 0
  local pkgs="libegl1 libegl-mesa0 libgl1-mesa-dri" sudo="" why=""
  [ "$(id -u)" -eq 0 ] || sudo="sudo"
  if ! command -v apt-get >/dev/null; then
    why="there is no apt-get here"
  elif [ -n "$sudo" ] && ! command -v sudo >/dev/null; then
    why="installing needs root or sudo"
  else
    echo "[setup] MuJoCo cannot render offscreen yet: installing EGL and Mesa ($pkgs)"
    if ! $sudo apt-get update -qq; then
      why="apt-get update failed"
    elif ! $sudo env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $pkgs >/dev/null; then
      why="apt-get install failed"
    elif offscreen_gl_works; then
      return 0
    else
      why="they are installed, but MuJoCo still cannot open a context (MUJOCO_GL=${MUJOCO_GL:-egl})"
    fi
  fi
  echo "[setup] warning: MuJoCo cannot render offscreen ($why): install EGL and Mesa ($pkgs on" \
       "Debian/Ubuntu); ./nermo video, the demo's GIF and the rendering tests need them" >&2
}

IGNORED_LOCATION="is ignored: it is neither a file nor a directory"
pip_install() {  # pip install ARGS, without the warning pip prints for every package a configured
  # file:// index has no folder for (a machine's pip.conf; one line per package, hundreds): counted
  local log rc=0 n
  log="$(mktemp)"
  .venv/bin/python -m pip install --quiet "$@" 2>"$log" || rc=$?
  grep -v "$IGNORED_LOCATION" "$log" >&2 || true
  n="$(grep -c "$IGNORED_LOCATION" "$log" || true)"
  [ "${n:-0}" -eq 0 ] || echo "[setup] pip: $n packages have no folder in a file:// index of this machine's pip configuration (pip ignored those locations)"
  rm -f "$log"
  return "$rc"
}

do_venv() {
  local py; py="$(find_python)"
  if [ ! -x .venv/bin/python ]; then
    echo "[setup] creating .venv with $py"
    if system_ros; then "$py" -m venv --system-site-packages .venv; else "$py" -m venv .venv; fi
  fi
  pip_install --upgrade 'pip>=24'
  echo "[setup] installing pinned requirements (first time: about a minute)"
  if system_ros; then
    echo "[setup] using the system ROS 2 Jazzy in /opt/ros/jazzy"
    pip_install -r requirements/python.txt
  else
    pip_install -r requirements/python.txt -r requirements/ros-jazzy-wheels.txt
  fi
  offscreen_gl
  touch .venv/.nermo-installed
}

wheel_cmake_workaround() {
  # The ROS message wheels export CMake targets whose include dirs point at the wheel
  # builder's interpreter (/opt/python/cp311-cp311/...); CMake refuses missing include
  # dirs, so we make those two paths exist as links to this venv's equivalents.
  system_ros && return 0
  local inc numpy_inc
  inc="$(.venv/bin/python -c 'import sysconfig; print(sysconfig.get_paths()["include"])')"
  numpy_inc="$(.venv/bin/python -c 'import numpy; print(numpy.get_include())')"
  link_dir "$inc" /opt/python/cp311-cp311/include/python3.11
  link_dir "$numpy_inc" /opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include
}

link_dir() {  # link_dir TARGET LINK: create LINK -> TARGET unless LINK already is a directory
  local target="$1" link="$2"
  [ -d "$link" ] && return 0
  if mkdir -p "$(dirname "$link")" 2>/dev/null && ln -sfn "$target" "$link" 2>/dev/null; then return 0; fi
  if command -v sudo >/dev/null; then sudo mkdir -p "$(dirname "$link")" && sudo ln -sfn "$target" "$link"; return 0; fi
  echo "error: cannot create $link (needed by the ROS wheels' CMake files); run as root once or create it by hand" >&2
  return 1
}

do_build() {
  wheel_cmake_workaround
  set +u  # colcon's and ROS's setup scripts read unset variables
  # shellcheck disable=SC1091
  source scripts/env.sh
  set -u
  case ":${AMENT_PREFIX_PATH:-}:" in *":$VIRTUAL_ENV:"*)
    # The wheels' prefix (the venv) is on AMENT_PREFIX_PATH. Without local_setup.* files colcon
    # warns about it on every build; with them install/setup.* chain-sources them. env.sh sets
    # this prefix's paths, so they are no-ops.
    for sh in sh bash zsh; do
      [ -e "$VIRTUAL_ENV/local_setup.$sh" ] || \
        echo "# ROS 2 from PyPI wheels: scripts/env.sh sets this prefix's paths; nothing to source" \
          > "$VIRTUAL_ENV/local_setup.$sh"
    done ;;
  esac
  echo "[setup] colcon build of ros_ws"
  (cd ros_ws && colcon --log-base log build --symlink-install --event-handlers console_stderr- console_cohesion- summary- \
      --cmake-args -DBUILD_TESTING=OFF -DPython3_EXECUTABLE="$VIRTUAL_ENV/bin/python" >/dev/null) || {
    echo "error: colcon build failed; see ros_ws/log/latest_build" >&2; exit 1; }
  touch ros_ws/install/.nermo-built
}

case "$step" in
  venv) do_venv ;;
  build) do_build ;;
  all) do_venv; do_build ;;
  *) echo "usage: scripts/setup.sh [venv|build|all]" >&2; exit 2 ;;
esac
