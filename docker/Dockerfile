# The NeRmo stack on the official ROS 2 Jazzy image (Ubuntu 24.04, Python 3.12).
# NOT built on the development machines (they have no Docker engine); written for
# users with Docker. Build from the repo root:
#   docker build -f docker/Dockerfile -t nermo-stack .
FROM ros:jazzy-ros-base

ENV DEBIAN_FRONTEND=noninteractive \
    ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST \
    MUJOCO_GL=egl
RUN apt-get update && apt-get install -y --no-install-recommends \
        python3-venv python3-pip python3-colcon-common-extensions \
        libegl1 libgl1-mesa-dri libegl-mesa0 make \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /opt/nermo
# The CPU build of torch (PyPI's default torch is a multi-GB CUDA build) and the apt packages the
# package.xml files name (rosdep; -r: a key rosdep cannot resolve is reported, not fatal), both
# before the sources, so that editing code does not download them again.
RUN python3 -m venv --system-site-packages .venv \
    && .venv/bin/pip install --no-cache-dir torch==2.13.0 --index-url https://download.pytorch.org/whl/cpu
COPY ros_ws/src/nermo_msgs/package.xml /tmp/nermo_src/nermo_msgs/package.xml
COPY ros_ws/src/nermo_sim/package.xml /tmp/nermo_src/nermo_sim/package.xml
COPY ros_ws/src/nermo_perception/package.xml /tmp/nermo_src/nermo_perception/package.xml
COPY ros_ws/src/nermo_policy/package.xml /tmp/nermo_src/nermo_policy/package.xml
RUN apt-get update && rosdep update --rosdistro jazzy \
    && rosdep install --from-paths /tmp/nermo_src --ignore-src -y -r \
    && rm -rf /var/lib/apt/lists/* /tmp/nermo_src
# The project's own set-up, which sees /opt/ros/jazzy and uses it instead of the PyPI wheels.
COPY . /opt/nermo
RUN make setup

# `./nermo` sources the environment itself; on this image `ros2 run` works too after
# `source /opt/nermo/ros_ws/install/setup.bash`.
ENTRYPOINT ["/opt/nermo/nermo"]
CMD ["up", "--terrain", "ramp:slope_deg=10"]
