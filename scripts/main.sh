#!/usr/bin/env bash
# Set up if needed, then run the main job: the default (rehab) scenario (8 s, intention "fast" published
# on /gait/intention at sim time 4 s) on the lockstep ROS graph, and print the summary metrics.
# Extra arguments go to main_job (e.g. scripts/main.sh --controller mfc).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/scripts/setup.sh"
# shellcheck disable=SC1091
. "$root/env.sh"
cd "$root"
exec ros2 run exo_bringup main_job "$@"
