# Source this file (bash) to get the project's environment: the venv, ROS 2 Jazzy
# (system install if present, else the PyPI wheels inside the venv) and the built
# workspace. `./nermo` and the Makefile source it; nobody needs to by hand.
NERMO_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export NERMO_ROOT
if [ -z "${ROS_DISTRO:-}" ] && [ -f /opt/ros/jazzy/setup.bash ]; then
  # shellcheck disable=SC1091
  source /opt/ros/jazzy/setup.bash
fi
export VIRTUAL_ENV="$NERMO_ROOT/.venv"
case ":$PATH:" in *":$VIRTUAL_ENV/bin:"*) ;; *) export PATH="$VIRTUAL_ENV/bin:$PATH" ;; esac
if [ -z "${ROS_DISTRO:-}" ]; then
  # ROS 2 from PyPI wheels: the venv prefix is the ROS install prefix.
  case ":${AMENT_PREFIX_PATH:-}:" in *":$VIRTUAL_ENV:"*) ;; *) export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}" ;; esac
  case ":${CMAKE_PREFIX_PATH:-}:" in *":$VIRTUAL_ENV:"*) ;; *) export CMAKE_PREFIX_PATH="$VIRTUAL_ENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}" ;; esac
fi
if [ -f "$NERMO_ROOT/ros_ws/install/local_setup.bash" ]; then
  # shellcheck disable=SC1091
  COLCON_CURRENT_PREFIX="$NERMO_ROOT/ros_ws/install" source "$NERMO_ROOT/ros_ws/install/local_setup.bash"
fi
# DDS stays on this machine unless the user says otherwise.
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
case ":${PYTHONPATH:-}:" in *":$NERMO_ROOT/tools:"*) ;; *) export PYTHONPATH="$NERMO_ROOT/tools${PYTHONPATH:+:$PYTHONPATH}" ;; esac
export MUJOCO_GL="${MUJOCO_GL:-egl}"
