# rosdep keys for the HIMoS Python dependencies that have no system package key in rosdistro:
# they install from PyPI (versions pinned in requirements/constraints.txt).  To use them:
#   echo "yaml file://$PWD/rosdep/himos.yaml" | sudo tee /etc/ros/rosdep/sources.list.d/50-himos.list
#   rosdep update && rosdep install --from-paths ros2_ws/src --ignore-src -y
python3-casadi-pip:
  debian:
    pip:
      packages: [casadi]
  ubuntu:
    pip:
      packages: [casadi]
python3-mcap-pip:
  debian:
    pip:
      packages: [mcap]
  ubuntu:
    pip:
      packages: [mcap]
python3-rosbags-pip:
  debian:
    pip:
      packages: [rosbags]
  ubuntu:
    pip:
      packages: [rosbags]
python3-numba-pip:
  debian:
    pip:
      packages: [numba]
  ubuntu:
    pip:
      packages: [numba]
python3-ortools-pip:
  debian:
    pip:
      packages: [ortools]
  ubuntu:
    pip:
      packages: [ortools]
python3-dask-distributed-pip:
  debian:
    pip:
      packages: ["dask[distributed]"]
  ubuntu:
    pip:
      packages: ["dask[distributed]"]
python3-pyogrio-pip:
  debian:
    pip:
      packages: [pyogrio]
  ubuntu:
    pip:
      packages: [pyogrio]
python3-threadpoolctl-pip:
  debian:
    pip:
      packages: [threadpoolctl]
  ubuntu:
    pip:
      packages: [threadpoolctl]
