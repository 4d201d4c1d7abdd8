# Source this file (`. env.sh`) to use the project: the venv, the workspace overlay and
# DDS kept on this machine. Every process this project starts inherits these settings.
_exo_root="$(cd "$(dirname "${BASH_SOURCE[0]:-$0}")" && pwd)"
if [ ! -f "$_exo_root/.venv/bin/activate" ] || [ ! -f "$_exo_root/ros2_ws/install/local_setup.sh" ]; then
  echo "env.sh: not set up yet: run scripts/setup.sh first" >&2
  return 1 2>/dev/null || exit 1
fi
# The activate and colcon scripts read unset variables: allow that even under `set -u`.
case $- in *u*) _exo_nounset=1; set +u ;; *) _exo_nounset= ;; esac
# shellcheck disable=SC1091
. "$_exo_root/.venv/bin/activate"
# shellcheck disable=SC1091
COLCON_CURRENT_PREFIX="$_exo_root/ros2_ws/install" . "$_exo_root/ros2_ws/install/local_setup.sh"
# The ROS packages from PyPI live in the venv's share/: make the ament index see them too.
case ":${AMENT_PREFIX_PATH:-}:" in *":$_exo_root/.venv:"*) ;; *)
  export AMENT_PREFIX_PATH="${AMENT_PREFIX_PATH:+$AMENT_PREFIX_PATH:}$_exo_root/.venv" ;; esac
# DDS stays on this machine: localhost-only discovery (Jazzy), the legacy switch unset, and
# the project's Fast DDS profile, which binds every DDS socket that listens to 127.0.0.1
# (docs/security.md). EXO_DDS_SCOPE=subnet, set before sourcing this file, widens both on
# purpose (a graph across machines): discovery over the subnet, Fast DDS's own transports.
_exo_profile="$_exo_root/ros2_ws/install/exo_graph/share/exo_graph/config/fastdds_loopback.xml"
case "${EXO_DDS_SCOPE:-loopback}" in
  loopback)
    export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
    export FASTRTPS_DEFAULT_PROFILES_FILE="$_exo_profile" ;;
  subnet)
    export ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET
    [ "${FASTRTPS_DEFAULT_PROFILES_FILE:-}" = "$_exo_profile" ] && unset FASTRTPS_DEFAULT_PROFILES_FILE ;;
  *)
    echo "env.sh: EXO_DDS_SCOPE=$EXO_DDS_SCOPE: expected loopback (the default) or subnet" >&2
    unset _exo_root _exo_profile
    [ -n "$_exo_nounset" ] && set -u
    return 2 2>/dev/null || exit 2 ;;
esac
unset _exo_profile
unset ROS_LOCALHOST_ONLY
unset ROS_STATIC_PEERS
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-42}"
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
# Numerics: the same BLAS kernels on every x86-64 CPU with AVX2 + FMA. OpenBLAS otherwise picks
# them by CPU (SkylakeX with AVX-512, Zen or Haswell without), and their last digits differ:
# enough to change a tune's trials after its first run near instability. Read once, when numpy
# loads (exo_graph/numerics.py reports what a process got).
if [ -z "${OPENBLAS_CORETYPE:-}" ] && [ "$(uname -m)" = x86_64 ] \
    && grep -qw avx2 /proc/cpuinfo 2>/dev/null && grep -qw fma /proc/cpuinfo 2>/dev/null; then
  export OPENBLAS_CORETYPE=Haswell
fi
export PYTHONUNBUFFERED=1
export MPLBACKEND=Agg
export EXO_ROOT="$_exo_root"
unset _exo_root
[ -n "$_exo_nounset" ] && set -u
unset _exo_nounset
