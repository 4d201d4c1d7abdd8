# The project on the official ROS 2 Jazzy image (Ubuntu 24.04, Python 3.12, apt rclpy, ros2cli,
# launch and colcon): the workspace built with colcon, the README's test command as the default
# command.
#
# UNTESTED HERE: no Docker engine runs on the machines this project is developed on, so this
# file has never been built. It is kept minimal; docker/README.md lists every way the image
# differs from `bash scripts/setup.sh` on a development machine.
#
#   docker build -f docker/Dockerfile -t exo .          # from the repository root
#   docker run --rm --shm-size=512m exo                  # runs: bash scripts/test.sh
FROM ros:jazzy

SHELL ["/bin/bash", "-o", "pipefail", "-c"]
ENV DEBIAN_FRONTEND=noninteractive \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    PIP_NO_CACHE_DIR=1

# python3-venv: the project's .venv; python3-numpy: the apt numpy the ROS message packages are
# built against (normally in the image already). build-essential + python3-dev: pybullet 3.2.7
# has no cp312 wheel, so pip builds it from source (several minutes).
RUN apt-get update \
 && apt-get install -y --no-install-recommends python3-venv python3-dev python3-pip \
      python3-numpy build-essential \
 && rm -rf /var/lib/apt/lists/*

WORKDIR /work/exo
COPY requirements.txt requirements-test.txt ./
COPY tools/ros2_lite tools/ros2_lite

# .venv on the image's python3 (3.12) with the system site packages, so that the image's apt
# rclpy and message packages (via /opt/ros/jazzy), numpy, setuptools and colcon are used.
# (scripts/setup.sh only creates a venv from Python 3.11, and EXO_PYTHON must be 3.11 too,
# hence the venv is made here.)
# From requirements.txt everything but what the image provides (the ros-jazzy-* wheels, the
# colcon-* and setuptools pins) is installed with the same pins; numpy is held at the image's
# version, because the apt message packages' C extensions are built against numpy 1.x.
# The project's ros2 subset is installed as a module (the tests run `python -m ros2_lite.cli`)
# but its `ros2` script is removed so that the image's real ros2 command stays on PATH (what
# setup.sh does when it finds a ros2 already on PATH).
# colcon is the image's, started by the venv's interpreter: colcon runs each setup.py with
# sys.executable, so the installed entry points get the venv's python in their shebang.
RUN python3 -m venv --system-site-packages .venv \
 && python3 -c 'import numpy; print("numpy==" + numpy.__version__)' > /tmp/constraints.txt \
 && cat requirements.txt requirements-test.txt \
    | grep -Ev '^[[:space:]]*(#|$)|^(ros-jazzy-|colcon-|setuptools==|numpy==)' \
      > /tmp/requirements-image.txt \
 && .venv/bin/python -m pip install -c /tmp/constraints.txt -r /tmp/requirements-image.txt \
 && .venv/bin/python -m pip install --no-deps -e tools/ros2_lite \
 && rm -f .venv/bin/ros2 \
 && printf '%s\n' '#!/work/exo/.venv/bin/python' 'import sys' \
      'from colcon_core.command import main' 'sys.exit(main())' > .venv/bin/colcon \
 && chmod +x .venv/bin/colcon

COPY . .

# Mark the venv as up to date for scripts/setup.sh (its stamps are the sha256 of requirements.txt
# and tools/ros2_lite/pyproject.toml, and of requirements-test.txt) so that it does not
# pip-install them over the image's ROS; setup.sh then only runs the colcon build of ros2_ws
# (--symlink-install). The tests' Chromium comes with the test command (setup.sh --tests).
RUN cat requirements.txt tools/ros2_lite/pyproject.toml | sha256sum | cut -d' ' -f1 \
      > .venv/.exo-stamp \
 && sha256sum < requirements-test.txt | cut -d' ' -f1 > .venv/.exo-test-stamp \
 && source /opt/ros/jazzy/setup.bash \
 && bash scripts/setup.sh

# The README's test command, with the Jazzy underlay sourced first (env.sh sources only the
# workspace overlay).
CMD ["bash", "-c", "source /opt/ros/jazzy/setup.bash && exec bash scripts/test.sh"]
