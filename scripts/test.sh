#!/usr/bin/env bash
# Set up if needed, then run the whole test suite (unit + launch_testing-style integration).
# Extra arguments go to pytest (e.g. scripts/test.sh -k kinematics).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/scripts/setup.sh" --tests
# shellcheck disable=SC1091
. "$root/env.sh"
cd "$root"
# Shared-memory segments left by processes that were killed (SIGKILL in a test, a crash) make
# Fast DDS print port-lock errors in later runs; remove the zombies first (Fast DDS' own tool).
fastdds shm clean >/dev/null 2>&1 || true
exec python -m pytest tests "$@"
