"""
Named QoS profiles of the graph's topics (names in :mod:`exo_graph.contract`).

Every node, the in-process experiment (which writes the same topics into its bag with these
profiles) and the tools take the profiles from here. Importing this module needs rclpy's QoS
classes only (no ``rclpy.init``, no DDS).
"""

from __future__ import annotations

from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile,
                       ReliabilityPolicy)

from exo_description.model import ACTUATED_JOINTS
from exo_graph.contract import (CLOCK_TOPIC, CLOCK_TYPE, controller_state_topic,
                                CONTROLLER_STATE_TYPE, effort_command_topic, EFFORT_COMMAND_TYPE,
                                gain_changes_topic, GAIN_CHANGES_TYPE, JOINT_STATES_TOPIC,
                                JOINT_STATES_TYPE, MODE_TOPIC, MODE_TYPE, REFERENCE_TOPIC,
                                REFERENCE_TYPE, STEPPING_MODES, TRUE_JOINT_STATES_TOPIC,
                                TRUE_JOINT_STATES_TYPE, WEARER_TORQUE_TOPIC, WEARER_TORQUE_TYPE)

#: History depth of the per-step topics (1 s at 1 kHz).
STEP_HISTORY = 1000


def _reliable(depth: int, durability=DurabilityPolicy.VOLATILE) -> QoSProfile:
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE, durability=durability,
                      liveliness=LivelinessPolicy.AUTOMATIC)


# The per-step topics are reliable AND transient-local: a volatile reader that has not yet
# matched the writer when a sample is sent never gets it (DDS treats it as history), which at
# start-up could drop state 0 for a controller (the lockstep graph would stall) or command 0
# for the simulator, and the first samples for the recorder. Transient-local writers deliver
# that history on matching; they stay compatible with volatile readers (e.g. rclpy's time
# source, `ros2 topic echo`).
# Depth 1000 (1 s of steps): a reliable keep-last writer can re-send a sample only while it is
# in its history, so a reader starved for a moment (the recorder on a busy machine) still
# gets everything; depth 100 lost samples under load.
#: /clock: reliable (matches rclpy's best-effort time-source subscription and the recorder).
CLOCK_QOS = _reliable(STEP_HISTORY, DurabilityPolicy.TRANSIENT_LOCAL)
#: /joint_states: every 1 ms sample matters in lockstep.
JOINT_STATES_QOS = _reliable(STEP_HISTORY, DurabilityPolicy.TRANSIENT_LOCAL)
#: /<joint>/effort_command: the simulator waits for each step's command.
EFFORT_COMMAND_QOS = _reliable(STEP_HISTORY, DurabilityPolicy.TRANSIENT_LOCAL)
#: /<joint>/controller_state: for the recorder.
CONTROLLER_STATE_QOS = _reliable(STEP_HISTORY, DurabilityPolicy.TRANSIENT_LOCAL)
#: /gait/reference chunks: reliable and transient-local, so a late controller gets the chunks
#: that still cover the future.
REFERENCE_QOS = _reliable(8, DurabilityPolicy.TRANSIENT_LOCAL)
#: /gait/mode: latched (transient-local, last value).
MODE_QOS = _reliable(1, DurabilityPolicy.TRANSIENT_LOCAL)
#: /gait/intention: reliable, volatile (what `ros2 topic pub` offers by default).
INTENTION_QOS = _reliable(10)
#: /sim/status: the simulator's counters (realtime mode), latched.
SIM_STATUS_QOS = _reliable(1, DurabilityPolicy.TRANSIENT_LOCAL)
#: /sim/true_joint_states and /wearer/torque: per-step ground truth, for the recorder.
TRUE_JOINT_STATES_QOS = _reliable(STEP_HISTORY, DurabilityPolicy.TRANSIENT_LOCAL)
WEARER_TORQUE_QOS = _reliable(STEP_HISTORY, DurabilityPolicy.TRANSIENT_LOCAL)
#: /<joint>/gain_changes: rare, and each one matters to a replay: reliable, transient-local (a
#: recorder that subscribes late still gets them), as deep as the per-step topics (even one
#: change per step for a second is kept). The same profile in both stepping modes.
GAIN_CHANGES_QOS = _reliable(STEP_HISTORY, DurabilityPolicy.TRANSIENT_LOCAL)


# Realtime mode: the latest sample wins. A best-effort keep-last-1 writer and reader never
# queue, so an overloaded reader skips to the newest state (or command) instead of working
# through a backlog of stale ones (with the reliable depth-1000 profiles above, an overload
# became a constant backlog of about 1 s). Volatile: nothing is replayed to a late reader.
_LATEST = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                     reliability=ReliabilityPolicy.BEST_EFFORT,
                     durability=DurabilityPolicy.VOLATILE, liveliness=LivelinessPolicy.AUTOMATIC)
#: /joint_states in realtime mode: best effort, keep last 1.
JOINT_STATES_REALTIME_QOS = _LATEST
#: /<joint>/effort_command in realtime mode: best effort, keep last 1.
EFFORT_COMMAND_REALTIME_QOS = _LATEST
# The realtime *writers* of those topics keep a deeper history than their loop readers. A
# best-effort writer never resends, so its depth queues nothing for a reader (each reader's own
# keep-last 1 still makes the newest sample win); what the depth does is keep a sample's
# shared-memory buffer valid until that many newer ones are written. With depth 1 the buffer can
# be reused by the very next sample, before a reader whose receive thread comes to it late (a
# recorder, below the loop's SCHED_FIFO threads) has taken it. Measured on the AMD EPYC machine
# (8 s recorded realtime runs, the recorder at SCHED_FIFO 1), the evidence is weak: depth 1 lost
# 719 samples on the per-step topics in 1 run of 3, depth 100 lost 650-2700 in 2 runs of 13,
# each time in one burst on every topic at once (the recorder's receive thread late).
#: History depth of the realtime writers of /joint_states and the commands (steps).
REALTIME_WRITER_DEPTH = 100
_LATEST_WRITER = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=REALTIME_WRITER_DEPTH,
                            reliability=ReliabilityPolicy.BEST_EFFORT,
                            durability=DurabilityPolicy.VOLATILE,
                            liveliness=LivelinessPolicy.AUTOMATIC)
#: The simulator's /joint_states publisher in realtime mode.
JOINT_STATES_REALTIME_WRITER_QOS = _LATEST_WRITER
#: A controller's /<joint>/effort_command publisher in realtime mode.
EFFORT_COMMAND_REALTIME_WRITER_QOS = _LATEST_WRITER
# /<joint>/controller_state in realtime mode: best effort too. Only a recorder reads it, and a
# reliable writer answers a lagging reader's acknowledgements with repairs from the controller
# process's DDS threads, on the controllers' CPU and at their priority: a recorder that fell
# behind made the controllers resend and their commands late (on the AMD EPYC machine the
# controller process went from 0.55 to 0.8 cores in those runs, and the tracking to x7 of
# lockstep's). Best effort sends each state once; what the recorder's receive thread misses is
# counted lost in its table, and the loop never waits for it.
#: A controller's /<joint>/controller_state publisher in realtime mode.
CONTROLLER_STATE_REALTIME_QOS = _LATEST_WRITER
#: A /clock reader that needs only the newest time (the gait node): reliable, so the last
#: sample always arrives (a lockstep step may wait for what it triggers), keep last 1, so a
#: slow reader never works through a backlog of past times.
CLOCK_LATEST_QOS = _reliable(1)


def joint_states_qos(mode: str) -> QoSProfile:
    """Return the /joint_states profile of stepping ``mode`` (``lockstep`` | ``realtime``)."""
    return JOINT_STATES_REALTIME_QOS if _mode(mode) == 'realtime' else JOINT_STATES_QOS


def effort_command_qos(mode: str) -> QoSProfile:
    """Return the /<joint>/effort_command profile of stepping ``mode``."""
    return EFFORT_COMMAND_REALTIME_QOS if _mode(mode) == 'realtime' else EFFORT_COMMAND_QOS


def joint_states_writer_qos(mode: str) -> QoSProfile:
    """Return the /joint_states *publisher's* profile of stepping ``mode``."""
    return JOINT_STATES_REALTIME_WRITER_QOS if _mode(mode) == 'realtime' else JOINT_STATES_QOS


def effort_command_writer_qos(mode: str) -> QoSProfile:
    """Return the /<joint>/effort_command *publisher's* profile of stepping ``mode``."""
    return EFFORT_COMMAND_REALTIME_WRITER_QOS if _mode(mode) == 'realtime' \
        else EFFORT_COMMAND_QOS


def controller_state_qos(mode: str) -> QoSProfile:
    """Return the /<joint>/controller_state profile of stepping ``mode``."""
    return CONTROLLER_STATE_REALTIME_QOS if _mode(mode) == 'realtime' else CONTROLLER_STATE_QOS


def _mode(mode: str) -> str:
    if mode not in STEPPING_MODES:
        raise ValueError(f'parameter mode: {mode!r} is not one of {", ".join(STEPPING_MODES)}')
    return mode


#: Topic -> (type, QoS) of everything the graph publishes (lockstep profiles).
GRAPH_TOPICS = {
    CLOCK_TOPIC: (CLOCK_TYPE, CLOCK_QOS),
    JOINT_STATES_TOPIC: (JOINT_STATES_TYPE, JOINT_STATES_QOS),
    REFERENCE_TOPIC: (REFERENCE_TYPE, REFERENCE_QOS),
    MODE_TOPIC: (MODE_TYPE, MODE_QOS),
    TRUE_JOINT_STATES_TOPIC: (TRUE_JOINT_STATES_TYPE, TRUE_JOINT_STATES_QOS),
    WEARER_TORQUE_TOPIC: (WEARER_TORQUE_TYPE, WEARER_TORQUE_QOS),
    **{effort_command_topic(j): (EFFORT_COMMAND_TYPE, EFFORT_COMMAND_QOS)
       for j in ACTUATED_JOINTS},
    **{controller_state_topic(j): (CONTROLLER_STATE_TYPE, CONTROLLER_STATE_QOS)
       for j in ACTUATED_JOINTS},
    **{gain_changes_topic(j): (GAIN_CHANGES_TYPE, GAIN_CHANGES_QOS) for j in ACTUATED_JOINTS},
}
