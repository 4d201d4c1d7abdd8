#!/usr/bin/env bash
# Idempotent set-up on a fresh machine: a Python 3.11 virtual environment in .venv with the
# pinned requirements, the project's `ros2` command (tools/ros2_lite), and the colcon-built
# workspace overlay in ros2_ws/install. Re-running it only redoes what changed.
#   bash scripts/setup.sh           what the project's commands need (scripts/main.sh runs this)
#   bash scripts/setup.sh --tests   also what only the tests need: requirements-test.txt and
#                                   Debian's headless Chromium (scripts/test.sh runs this)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
venv="$root/.venv"
tests=
case "${1:-}" in
  --tests) tests=1 ;;
  "") ;;
  *) echo "setup: unknown option '$1' (usage: scripts/setup.sh [--tests])" >&2; exit 2 ;;
esac
# one set-up at a time (parallel shells, CI): wait for the lock
exec 9>"$root/.setup.lock"
flock 9

log() { printf '[setup] %s\n' "$*" >&2; }

find_python() {
  for cand in "${EXO_PYTHON:-}" python3.11 /usr/bin/python3.11; do
    [ -n "$cand" ] || continue
    if command -v "$cand" >/dev/null 2>&1 && "$cand" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' 2>/dev/null; then
      command -v "$cand"; return 0
    fi
  done
  return 1
}

stamp_of() { cat requirements.txt tools/ros2_lite/pyproject.toml | sha256sum | cut -d' ' -f1; }

if [ ! -x "$venv/bin/python" ] || [ "$(cat "$venv/.exo-stamp" 2>/dev/null)" != "$(stamp_of)" ]; then
  if [ ! -x "$venv/bin/python" ]; then
    py="$(find_python)" || {
      if command -v apt-get >/dev/null 2>&1 && [ "$(id -u)" = 0 ]; then
        log "no Python 3.11 found: installing Debian's python3 + venv"
        apt-get update -qq && apt-get install -y -qq python3 python3-venv python3-dev >/dev/null
        py="$(find_python)" || { echo "setup: Python 3.11 is required (set EXO_PYTHON)" >&2; exit 2; }
      else
        echo "setup: Python 3.11 is required (set EXO_PYTHON to its path)" >&2; exit 2
      fi
    }
    log "creating $venv with $py"
    "$py" -m venv "$venv"
  fi
  log "installing pinned requirements (about a minute on a fresh machine)"
  "$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r requirements.txt \
    > "$venv/pip-install.log" 2>&1 || { grep -v "is ignored: it is neither" "$venv/pip-install.log" >&2; exit 1; }
  if command -v ros2 >/dev/null 2>&1 && [ "$(command -v ros2)" != "$venv/bin/ros2" ]; then
    log "a ros2 command is already on PATH ($(command -v ros2)): not installing the project's ros2 subset"
    "$venv/bin/python" -m pip install --quiet --disable-pip-version-check --no-deps -e tools/ros2_lite
    rm -f "$venv/bin/ros2"
  else
    "$venv/bin/python" -m pip install --quiet --disable-pip-version-check --no-deps -e tools/ros2_lite
  fi
  stamp_of > "$venv/.exo-stamp"
fi

if [ -n "$tests" ] && [ "$(cat "$venv/.exo-test-stamp" 2>/dev/null)" != "$(sha256sum < requirements-test.txt | cut -d' ' -f1)" ]; then
  log "installing the tests' pinned requirements (requirements-test.txt)"
  "$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r requirements-test.txt \
    > "$venv/pip-install-test.log" 2>&1 || { grep -v "is ignored: it is neither" "$venv/pip-install-test.log" >&2; exit 1; }
  sha256sum < requirements-test.txt | cut -d' ' -f1 > "$venv/.exo-test-stamp"
fi

# The live bridge's schema test decodes with Lichtblick's npm decoders (pinned in
# tests/tools/npm/lichtblick/package-lock.json): the tests' set-up only. Without Node.js and npm,
# Debian's are installed (apt-get, as for Chromium below).
if [ -n "$tests" ] && ! { command -v node >/dev/null 2>&1 && command -v npm >/dev/null 2>&1; }; then
  command -v apt-get >/dev/null 2>&1 || {
    echo "setup: node or npm is missing and there is no apt-get: install Node.js (>= 18) and npm" >&2; exit 1; }
  log "installing Debian's nodejs and npm (apt-get, log: $venv/apt-node.log)"
  { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
      --no-install-recommends nodejs npm; } > "$venv/apt-node.log" 2>&1 || {
    echo "setup: apt-get install nodejs npm failed (needs root; see $venv/apt-node.log)" >&2; exit 1; }
fi
if [ -n "$tests" ] && [ ! -d tests/tools/npm/lichtblick/node_modules ]; then
  log "installing Lichtblick's message decoders (npm ci)"
  npm ci --prefix tests/tools/npm/lichtblick --no-audit --no-fund > "$venv/npm-install.log" 2>&1 || {
    echo "setup: npm ci in tests/tools/npm/lichtblick failed (see $venv/npm-install.log)" >&2; exit 1; }
fi

# The report page test (tests/exo_bringup/test_report_browser.py) opens report.html in Debian's
# headless Chromium: the tests' set-up only.
if [ -n "$tests" ] && { [ ! -x /usr/bin/chromium ] || [ ! -x /usr/bin/chromedriver ]; }; then
  command -v apt-get >/dev/null 2>&1 || {
    echo "setup: /usr/bin/chromium or /usr/bin/chromedriver is missing and there is no apt-get: install Debian's chromium and chromium-driver" >&2; exit 1; }
  log "installing Debian's chromium and chromium-driver (apt-get, log: $venv/apt-install.log)"
  { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
      --no-install-recommends chromium chromium-driver; } > "$venv/apt-install.log" 2>&1 || {
    echo "setup: apt-get install chromium chromium-driver failed (needs root; see $venv/apt-install.log)" >&2; exit 1; }
fi

# Packaging defect of the ROS 2 Jazzy message wheels from PyPI: their
# export_<pkg>__rosidl_generator_pyExport.cmake files hard-code the build machine's Python and
# numpy include paths (/opt/python/cp311-cp311/...), so building exo_msgs' messages fails to
# configure. Repair them on every set-up (idempotent; a reinstalled wheel brings the defect back).
"$venv/bin/python" scripts/fix_rosidl_wheels.py

log "building the workspace (colcon build --symlink-install)"
(
  # shellcheck disable=SC1091
  . "$venv/bin/activate"
  # the ROS packages from PyPI (ament_cmake, rosidl generators, std_msgs) live in the venv's share/
  export AMENT_PREFIX_PATH="$venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
  cd ros2_ws
  colcon --log-level error build --symlink-install --event-handlers console_start_end- \
    > "$root/ros2_ws/colcon-build.log" 2>&1 || { cat "$root/ros2_ws/colcon-build.log" >&2; exit 1; }
)
log "ready: source env.sh"
