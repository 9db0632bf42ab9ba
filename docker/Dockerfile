# HIMoS on a real ROS 2 Jazzy install (Ubuntu 24.04, Python 3.12).  Multi-arch: the official
# ros:jazzy images exist for amd64 and arm64, so this builds on a Jetson-class computer, where
# the PyPI ROS wheels used by scripts/setup.sh do not exist.
#
#   docker build -f docker/Dockerfile -t himos .
#   docker run --rm -it himos himos mission --planner himos --map ... # any `himos` command
#   docker run --rm -it himos ros2 run himos_planning ...             # or a node by entry point
FROM ros:jazzy-ros-base

ENV DEBIAN_FRONTEND=noninteractive \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST

RUN apt-get update && apt-get install -y --no-install-recommends \
        python3-pip python3-venv python3-numpy python3-colcon-common-extensions \
        ros-jazzy-common-interfaces ros-jazzy-rosbag2-storage-mcap \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /opt/himos
COPY requirements/ requirements/
COPY docker/constraints-jazzy.txt docker/
# The pinned versions of docker/constraints-jazzy.txt (requirements/constraints.txt, less what
# Jazzy's numpy 1.26 ABI forbids; a test keeps the two files in step), in a venv that also sees
# the distribution's ROS packages.  colcon runs from that venv, so the console scripts it
# installs start the venv's python.
RUN python3 -m venv --system-site-packages /opt/himos/venv \
    && /opt/himos/venv/bin/pip install -r requirements/core.txt -c docker/constraints-jazzy.txt
ENV PATH=/opt/himos/venv/bin:$PATH

COPY ros2_ws/src ros2_ws/src
RUN . /opt/ros/jazzy/setup.sh \
    && cd ros2_ws \
    && python3 -m colcon build --cmake-args -DBUILD_TESTING=OFF \
    && rm -rf build log

COPY docker/entrypoint.sh /entrypoint.sh
ENTRYPOINT ["/entrypoint.sh"]
CMD ["himos", "doctor"]
